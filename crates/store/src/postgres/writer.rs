//! The writer of a PostgreSQL store: one task per instance on its own
//! connection (`synchronous_commit = on`), taking every job waiting (up to
//! 1024) into one transaction: the creates decided together under their
//! studies' advisory locks, the appends as one statement, the rest
//! pipelined; if one job fails, each runs again on its own.

use std::time::Duration;

use futures_util::future::join_all;
use kitchen::Condition;
use tokio::sync::mpsc;
use tokio_postgres::{Client, Statement, Transaction};

use super::decode::{Param, session_row, u32_of};
use super::schema::{connect, study_lock};
use crate::columns::SESSION_COLUMNS;
use crate::driver::{GroupWriter, Grouped, drive};
use crate::error::StoreError;
use crate::jobs::{Ask, Job};
use study::rows::{Append, Appended, Created, Durability, NewSession, SessionRow};

/// The writer's prepared statements (prepared once per connection).
struct Stmts {
    existing: Statement,
    touch: Statement,
    counts: Statement,
    insert: Statement,
    appends: Statement,
    answers: Statement,
    finish: Statement,
}

impl Stmts {
    async fn prepare(c: &Client) -> Result<Stmts, StoreError> {
        Ok(Stmts {
            existing: c
                .prepare(&format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE study = $1 AND participant_id = $2"))
                .await?,
            touch: c.prepare("UPDATE sessions SET last_seen_ms = $2 WHERE id = $1").await?,
            // Started and not abandoned, per condition: pilot sessions never
            // count, nor do sessions that posted no step since long.
            counts: c
                .prepare(
                    "SELECT condition, COUNT(*)::INTEGER FROM sessions WHERE study = $1 AND NOT pilot \
                     AND (finished_ms IS NOT NULL OR (outcome IS NULL AND last_seen_ms >= $2 \
                     AND (stored > 1 OR started_ms IS NOT NULL OR last_seen_ms >= $3))) \
                     GROUP BY condition",
                )
                .await?,
            insert: c
                .prepare(&format!(
                    "INSERT INTO sessions (session, study, participant_id, platform_study_id, platform_session_id, \
                     condition, seed, scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, pilot, \
                     language) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $12, $13, $14) \
                     RETURNING {SESSION_COLUMNS}"
                ))
                .await?,
            // Many sessions' appends as one statement (a group's): the same
            // rule per session, and each line goes in only with its own
            // batch's row update (matched on session and first line).
            appends: c
                .prepare(
                    "WITH i AS (SELECT * FROM unnest($1::BIGINT[], $2::TEXT[], $3::INTEGER[], $4::INTEGER[], \
                     $5::BOOLEAN[], $6::INTEGER[], $7::INTEGER[], $8::INTEGER[], $9::INTEGER[], $10::INTEGER[], \
                     $11::INTEGER[], $12::INTEGER[], $13::DOUBLE PRECISION[], $14::BIGINT[], $15::INTEGER[], \
                     $16::DOUBLE PRECISION[]) AS t(sid, session, from_n, to_n, ended, steps, violations, collisions, \
                     human_burgers, robot_burgers, advice_shown, advice_followed, duration_ms, now_ms, pauses, \
                     paused_ms)), \
                     u AS (UPDATE sessions s SET stored = i.to_n, ended = i.ended, steps = i.steps, \
                     violations = i.violations, collisions = i.collisions, human_burgers = i.human_burgers, \
                     robot_burgers = i.robot_burgers, advice_shown = i.advice_shown, \
                     advice_followed = i.advice_followed, duration_ms = i.duration_ms, last_seen_ms = i.now_ms, \
                     pauses = i.pauses, paused_ms = i.paused_ms, \
                     started_ms = COALESCE(s.started_ms, CASE WHEN i.from_n = 0 THEN i.now_ms END), \
                     ended_ms = CASE WHEN i.ended THEN COALESCE(s.ended_ms, i.now_ms) ELSE s.ended_ms END \
                     FROM i WHERE s.id = i.sid AND s.session = i.session AND s.stored = i.from_n \
                     RETURNING s.id, i.from_n), \
                     ins AS (INSERT INTO lines (sid, n, text) SELECT l.sid, l.n, l.text \
                     FROM unnest($17::BIGINT[], $18::INTEGER[], $19::INTEGER[], $20::TEXT[]) AS l(sid, from_n, n, text) \
                     WHERE (l.sid, l.from_n) IN (SELECT id, from_n FROM u) RETURNING sid), \
                     c AS (SELECT sid, COUNT(*) AS k FROM ins GROUP BY sid) \
                     SELECT i.sid, u.id IS NOT NULL, COALESCE(c.k, 0)::INTEGER, s.stored FROM i \
                     LEFT JOIN u ON u.id = i.sid LEFT JOIN c ON c.sid = i.sid \
                     LEFT JOIN sessions s ON s.id = i.sid AND s.session = i.session",
                )
                .await?,
            answers: c
                .prepare(
                    "UPDATE sessions SET answers = $2, answers_ms = $3, last_seen_ms = $3 \
                     WHERE session = $1 AND finished_ms IS NULL",
                )
                .await?,
            finish: c
                .prepare(
                    "UPDATE sessions SET finished_ms = $3, completion_code = $2, last_seen_ms = $3, outcome = $4, \
                     outcome_ms = CASE WHEN $4::TEXT IS NULL THEN NULL ELSE $3::BIGINT END \
                     WHERE session = $1 AND finished_ms IS NULL AND outcome IS NULL AND ended \
                     AND answers IS NOT NULL",
                )
                .await?,
        })
    }
}

async fn import(
    c: &impl tokio_postgres::GenericClient,
    row: &SessionRow,
    lines: &[String],
) -> Result<bool, StoreError> {
    let clash = c
        .query_one(
            "SELECT EXISTS (SELECT 1 FROM sessions WHERE session = $1 OR (study = $2 AND participant_id = $3))",
            &[&row.session, &row.study, &row.participant_id],
        )
        .await?
        .try_get::<_, bool>(0)?;
    if clash {
        return Ok(false);
    }
    let p = &row.progress;
    let outcome = row.outcome.map(|o| o.name());
    let check_tries = row.check.as_ref().map_or(0, |c| c.tries as i32);
    let check_passed = row.check.as_ref().and_then(|c| c.passed);
    let check_first_right = row.check.as_ref().map_or(0, |c| c.first_right as i32);
    let check_answers = row.check.as_ref().map(|c| c.answers.as_str());
    let language = row.language.code();
    let sound_tries = row.sound.as_ref().map_or(0, |c| c.tries as i32);
    let sound_heard = row.sound.as_ref().and_then(|c| c.heard);
    let sound_json = row.sound.as_ref().map(|c| c.tries_json.as_str());
    let params: [Param<'_>; 42] = [
        &row.session,
        &row.study,
        &row.participant_id,
        &row.platform_study_id,
        &row.platform_session_id,
        &row.condition.name(),
        &(row.seed as i64),
        &row.scenario,
        &row.tables_hash,
        &(row.duration_s as i32),
        &row.user_agent,
        &row.created_ms,
        &row.last_seen_ms,
        &(row.stored as i32),
        &row.ended,
        &(p.steps as i32),
        &(p.violations as i32),
        &(p.collisions as i32),
        &(p.human_burgers as i32),
        &(p.robot_burgers as i32),
        &(p.advice_shown as i32),
        &(p.advice_followed as i32),
        &p.duration_ms,
        &row.answers,
        &row.answers_ms,
        &row.finished_ms,
        &row.completion_code,
        &(p.pauses as i32),
        &p.paused_ms,
        &row.pilot,
        &row.started_ms,
        &row.ended_ms,
        &outcome,
        &row.outcome_ms,
        &check_tries,
        &check_passed,
        &check_first_right,
        &check_answers,
        &language,
        &sound_tries,
        &sound_heard,
        &sound_json,
    ];
    let placeholders: Vec<String> = (1..=42).map(|i| format!("${i}")).collect();
    let sid: i64 = c
        .query_one(
            &format!(
                "INSERT INTO sessions ({}) VALUES ({}) RETURNING id",
                &SESSION_COLUMNS["id, ".len()..],
                placeholders.join(", ")
            ),
            &params,
        )
        .await?
        .try_get(0)?;
    c.execute(
        "INSERT INTO lines (sid, n, text) SELECT $1, t.ord::INTEGER - 1, t.text \
         FROM unnest($2::TEXT[]) WITH ORDINALITY AS t(text, ord)",
        &[&sid, &lines],
    )
    .await?;
    Ok(true)
}

/// Run `job` in the transaction `tx`, setting its answer.
async fn exec(tx: &Transaction<'_>, st: &Stmts, job: &mut Job) -> Result<(), StoreError> {
    match job {
        Job::Create(a) => creates(tx, st, &mut [a]).await?,
        Job::Append(a) => appends(tx, st, &mut [a]).await?,
        Job::Answers(a) => {
            let r = &a.req;
            let n = tx.execute(&st.answers, &[&r.session, &r.json, &r.now_ms]).await?;
            a.set(n == 1);
        }
        Job::Finish(a) => {
            let r = &a.req;
            let outcome = r.outcome.map(|o| o.name());
            let n = tx.execute(&st.finish, &[&r.session, &r.code, &r.now_ms, &outcome]).await?;
            a.set(n == 1);
        }
        Job::Delete(a) => {
            let s = &a.req.session;
            // A room's seat keeps its place but no longer names the participant.
            tx.execute("UPDATE room_seats SET session = NULL, participant_id = 'withdrawn' WHERE session = $1", &[s])
                .await?;
            // The line count is read from the statement's snapshot, before the cascade.
            let r = tx
                .query_one(
                    "WITH d AS (DELETE FROM sessions WHERE session = $1 RETURNING id) \
                     SELECT (SELECT COUNT(*) FROM d)::INTEGER, \
                     (SELECT COUNT(*) FROM lines WHERE sid IN (SELECT id FROM d))::INTEGER",
                    &[s],
                )
                .await?;
            let (n, lines): (i32, i32) = (r.try_get(0)?, r.try_get(1)?);
            a.set((n > 0).then_some(u32_of(lines)));
        }
        Job::DeletePilot(a) => {
            let study = &a.req.study;
            // Pilot rooms (only pilots play in them) go with their logs.
            tx.execute("DELETE FROM rooms WHERE study = $1 AND pilot", &[study]).await?;
            let mut keys = tx
                .query("DELETE FROM sessions WHERE study = $1 AND pilot RETURNING session", &[study])
                .await?
                .iter()
                .map(|r| r.try_get(0))
                .collect::<Result<Vec<String>, _>>()?;
            keys.sort();
            a.set(keys);
        }
        Job::SetMeta(a) => {
            let r = &a.req;
            let sql = if r.replace {
                "INSERT INTO meta (key, value) VALUES ($1, $2) ON CONFLICT (key) DO UPDATE SET value = EXCLUDED.value"
            } else {
                "INSERT INTO meta (key, value) VALUES ($1, $2) ON CONFLICT (key) DO NOTHING"
            };
            let n = tx.execute(sql, &[&r.key, &r.value]).await?;
            a.set(n == 1);
        }
        Job::Import(a) => {
            let done = import(tx, &a.req.row, &a.req.lines).await?;
            a.set(done);
        }
        Job::ImportRoom(a) => {
            let done = super::rooms::import_room(tx, &a.req.row, &a.req.lines).await?;
            a.set(done);
        }
        Job::CreateRoom(a) => {
            let lock = study_lock(&format!("rooms:{}", a.req.study));
            let room = super::rooms::create_room(tx, &a.req, lock).await?;
            a.set(room);
        }
        Job::AppendRoom(a) => {
            let done = super::rooms::append_room(tx, &a.req).await?;
            a.set(done);
        }
        other => endings(tx, other).await?,
    }
    Ok(())
}

/// The jobs of how sessions end and of who was seen: a check's try, an
/// unfinished end, a failed room, the lobby's sightings, a declined consent.
async fn endings(tx: &Transaction<'_>, job: &mut Job) -> Result<(), StoreError> {
    match job {
        Job::Check(a) => {
            let r = &a.req;
            let failed = r.record.passed == Some(false);
            let n = tx
                .execute(
                    "UPDATE sessions SET check_tries = $2, check_passed = $3, check_first_right = $4, \
                     check_answers = $5, last_seen_ms = $6, \
                     outcome = CASE WHEN $7::BOOLEAN THEN 'failed-check' ELSE NULL END, \
                     outcome_ms = CASE WHEN $7::BOOLEAN THEN $6::BIGINT ELSE NULL END, \
                     completion_code = CASE WHEN $7::BOOLEAN THEN $8::TEXT ELSE NULL END \
                     WHERE session = $1 AND finished_ms IS NULL AND outcome IS NULL",
                    &[
                        &r.session,
                        &(r.record.tries as i32),
                        &r.record.passed,
                        &(r.record.first_right as i32),
                        &r.record.answers,
                        &r.now_ms,
                        &failed,
                        &r.code,
                    ],
                )
                .await?;
            a.set(n == 1);
        }
        Job::Sound(a) => {
            let r = &a.req;
            let failed = r.record.heard == Some(false);
            let n = tx
                .execute(
                    "UPDATE sessions SET sound_tries = $2, sound_heard = $3, sound_tries_json = $4, last_seen_ms = $5, \
                     outcome = CASE WHEN $6::BOOLEAN THEN 'cannot-take-part' ELSE NULL END, \
                     outcome_ms = CASE WHEN $6::BOOLEAN THEN $5::BIGINT ELSE NULL END, \
                     completion_code = CASE WHEN $6::BOOLEAN THEN $7::TEXT ELSE NULL END \
                     WHERE session = $1 AND finished_ms IS NULL AND outcome IS NULL",
                    &[
                        &r.session,
                        &(r.record.tries as i32),
                        &r.record.heard,
                        &r.record.tries_json,
                        &r.now_ms,
                        &failed,
                        &r.code,
                    ],
                )
                .await?;
            a.set(n == 1);
        }
        Job::EndAs(a) => {
            let r = &a.req;
            let n = tx
                .execute(
                    "UPDATE sessions SET outcome = $2, outcome_ms = $3, completion_code = $4, last_seen_ms = $3 \
                     WHERE session = $1 AND finished_ms IS NULL AND outcome IS NULL",
                    &[&r.session, &r.outcome.name(), &r.now_ms, &r.code],
                )
                .await?;
            a.set(n == 1);
        }
        Job::FailRoom(a) => {
            let r = &a.req;
            tx.execute("UPDATE rooms SET failed = $2 WHERE room = $1 AND failed IS NULL", &[&r.room, &r.reason])
                .await?;
            let n = tx
                .execute(
                    "UPDATE sessions SET outcome = 'room-failed', outcome_ms = $2, completion_code = $3, \
                     last_seen_ms = $2 WHERE session IN (SELECT s.session FROM room_seats s JOIN rooms r \
                     ON r.id = s.rid WHERE r.room = $1) AND finished_ms IS NULL AND outcome IS NULL",
                    &[&r.room, &r.now_ms, &r.code],
                )
                .await?;
            a.set(n as u32);
        }
        Job::Touch(a) => {
            let r = &a.req;
            let n = tx
                .execute(
                    "UPDATE sessions SET last_seen_ms = GREATEST(last_seen_ms, $2) \
                     WHERE session = ANY($1) AND finished_ms IS NULL",
                    &[&r.sessions, &r.now_ms],
                )
                .await?;
            a.set(n as u32);
        }
        Job::Version(a) => {
            let v = super::versions::record(tx, &a.req).await?;
            a.set(v);
        }
        Job::Decline(a) => {
            let r = &a.req;
            let id: i64 = tx
                .query_one(
                    "INSERT INTO declines (study, participant_id, platform_study_id, platform_session_id, \
                     user_agent, created_ms, pilot, completion_code) VALUES ($1, $2, $3, $4, $5, $6, $7, $8) \
                     RETURNING id",
                    &[
                        &r.study,
                        &r.participant_id,
                        &r.platform_study_id,
                        &r.platform_session_id,
                        &r.user_agent,
                        &r.created_ms,
                        &r.pilot,
                        &r.completion_code,
                    ],
                )
                .await?
                .try_get(0)?;
            a.set(id);
        }
        // The others are `exec`'s; one left unanswered would be reported
        // as a write without its answer.
        _ => {}
    }
    Ok(())
}

/// A group's jobs by kind, each part in the order it runs in: creates
/// first (they take the study's advisory lock), then the appends and the
/// rest by session row, so that two instances' transactions lock rows in
/// one order, then the rooms one after another (a create reads the counts
/// it inserts into).
struct Parts<'j> {
    creates: Vec<&'j mut CreateAsk>,
    appends: Vec<&'j mut AppendAsk>,
    rest: Vec<&'j mut Job>,
    rooms: Vec<&'j mut Job>,
}

type CreateAsk = Ask<NewSession, Created>;
type AppendAsk = Ask<Append, Appended>;

impl<'j> Parts<'j> {
    fn of(jobs: &'j mut [Job]) -> Parts<'j> {
        let mut p = Parts { creates: Vec::new(), appends: Vec::new(), rest: Vec::new(), rooms: Vec::new() };
        for j in jobs {
            match j {
                Job::Create(a) => p.creates.push(a),
                Job::Append(a) => p.appends.push(a),
                Job::CreateRoom(_) | Job::AppendRoom(_) => p.rooms.push(j),
                _ => p.rest.push(j),
            }
        }
        p.appends.sort_by_key(|a| a.req.sid);
        p.rooms.sort_by_key(|j| match j {
            Job::AppendRoom(a) => a.req.rid,
            _ => 0,
        });
        p
    }
}

/// The creates of a group, decided together: each study's lock is taken,
/// every participant looked up and each study's counts read (pipelined),
/// then the new sessions are assigned one after another as if created one
/// by one (each counts for the next), and inserted (pipelined).
async fn creates(tx: &Transaction<'_>, st: &Stmts, asks: &mut [&mut CreateAsk]) -> Result<(), StoreError> {
    let mut out: Vec<Option<Created>> = (0..asks.len()).map(|_| None).collect();
    let news: Vec<(usize, &NewSession)> = asks.iter().enumerate().map(|(i, a)| (i, &a.req)).collect();
    let mut studies: Vec<&str> = news.iter().map(|(_, n)| n.study.as_str()).collect();
    studies.sort_unstable();
    studies.dedup();
    for study in &studies {
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&study_lock(study)]).await?;
    }
    let found = join_all(
        news.iter().map(|(_, n)| async move { tx.query_opt(&st.existing, &[&n.study, &n.participant_id]).await }),
    )
    .await;
    // Counts per study, read once, with the parameters of the study's first create (the same request time).
    let firsts: Vec<&NewSession> =
        studies.iter().map(|s| news.iter().find(|(_, n)| n.study == *s).expect("a create of the study").1).collect();
    let counted = join_all(firsts.iter().map(|n| async move {
        tx.query(&st.counts, &[&n.study, &n.abandoned_before_ms, &n.unstarted_before_ms]).await
    }))
    .await;
    let mut counts: Vec<Vec<(String, u32)>> = Vec::with_capacity(studies.len());
    for rows in counted {
        counts.push(
            rows?
                .iter()
                .map(|r| Ok((r.try_get::<_, String>(0)?, u32_of(r.try_get(1)?))))
                .collect::<Result<_, StoreError>>()?,
        );
    }
    enum Step<'a> {
        Touch(i64, i64),
        Insert(&'a NewSession, Condition),
    }
    let mut steps: Vec<(usize, Step<'_>)> = Vec::new();
    let mut seen: Vec<(&str, &str)> = Vec::new();
    for ((i, n), f) in news.iter().zip(found) {
        if let Some(r) = f? {
            let row = session_row(&r)?;
            if row.finished_ms.is_some() {
                out[*i] = Some(Created::AlreadyParticipated);
            } else {
                steps.push((*i, Step::Touch(row.id, n.now_ms)));
                out[*i] = Some(Created::Resumed(SessionRow { last_seen_ms: n.now_ms, ..row }));
            }
            continue;
        }
        if seen.contains(&(n.study.as_str(), n.participant_id.as_str())) {
            // One participant twice in a group: decided one by one instead.
            return Err(StoreError::Corrupt("a participant twice in one group".into()));
        }
        seen.push((&n.study, &n.participant_id));
        let c = &mut counts[studies.iter().position(|s| *s == n.study).expect("locked")];
        match n.assign(c) {
            None => out[*i] = Some(Created::Full),
            Some(cond) => {
                if !n.pilot {
                    match c.iter_mut().find(|e| e.0 == cond.name()) {
                        Some(e) => e.1 += 1,
                        None => c.push((cond.name().to_string(), 1)),
                    }
                }
                steps.push((*i, Step::Insert(n, cond)));
            }
        }
    }
    let done = join_all(steps.iter().map(|(_, step)| async move {
        match step {
            Step::Touch(id, now) => tx.execute(&st.touch, &[id, now]).await.map(|_| None),
            Step::Insert(n, cond) => tx
                .query_one(
                    &st.insert,
                    &[
                        &n.session,
                        &n.study,
                        &n.participant_id,
                        &n.platform_study_id,
                        &n.platform_session_id,
                        &cond.name(),
                        &(n.seed as i64),
                        &n.scenario,
                        &n.tables_hash,
                        &(n.duration_s as i32),
                        &n.user_agent,
                        &n.now_ms,
                        &n.pilot,
                        &n.language.code(),
                    ],
                )
                .await
                .map(Some),
        }
    }))
    .await;
    for ((i, _), d) in steps.iter().zip(done) {
        if let Some(r) = d? {
            out[*i] = Some(Created::New(session_row(&r)?));
        }
    }
    for (a, created) in asks.iter_mut().zip(out) {
        a.set(created.ok_or_else(|| StoreError::Corrupt("a create without a result".into()))?);
    }
    Ok(())
}

/// Appends as one statement (`Stmts::appends`), each answer set. Only
/// for appends to distinct sessions.
async fn appends(tx: &Transaction<'_>, st: &Stmts, asks: &mut [&mut AppendAsk]) -> Result<(), StoreError> {
    let aps: Vec<&Append> = asks.iter().map(|a| &a.req).collect();
    let col = |f: fn(&Append) -> i32| aps.iter().map(|a| f(a)).collect::<Vec<i32>>();
    let sid: Vec<i64> = aps.iter().map(|a| a.sid).collect();
    let session: Vec<&str> = aps.iter().map(|a| a.session.as_str()).collect();
    let from = col(|a| a.from as i32);
    let to = col(|a| (a.from as usize + a.lines.len()) as i32);
    let ended: Vec<bool> = aps.iter().map(|a| a.ended).collect();
    let steps = col(|a| a.progress.steps as i32);
    let violations = col(|a| a.progress.violations as i32);
    let collisions = col(|a| a.progress.collisions as i32);
    let human = col(|a| a.progress.human_burgers as i32);
    let robot = col(|a| a.progress.robot_burgers as i32);
    let shown = col(|a| a.progress.advice_shown as i32);
    let followed = col(|a| a.progress.advice_followed as i32);
    let duration: Vec<Option<f64>> = aps.iter().map(|a| a.progress.duration_ms).collect();
    let now: Vec<i64> = aps.iter().map(|a| a.now_ms).collect();
    let pauses = col(|a| a.progress.pauses as i32);
    let paused: Vec<f64> = aps.iter().map(|a| a.progress.paused_ms).collect();
    let total: usize = aps.iter().map(|a| a.lines.len()).sum();
    let (mut l_sid, mut l_from, mut l_n, mut l_text) =
        (Vec::with_capacity(total), Vec::with_capacity(total), Vec::with_capacity(total), Vec::with_capacity(total));
    for a in &aps {
        for (k, text) in a.lines.iter().enumerate() {
            l_sid.push(a.sid);
            l_from.push(a.from as i32);
            l_n.push((a.from as usize + k) as i32);
            l_text.push(text.as_str());
        }
    }
    let params: [Param<'_>; 20] = [
        &sid,
        &session,
        &from,
        &to,
        &ended,
        &steps,
        &violations,
        &collisions,
        &human,
        &robot,
        &shown,
        &followed,
        &duration,
        &now,
        &pauses,
        &paused,
        &l_sid,
        &l_from,
        &l_n,
        &l_text,
    ];
    let rows = tx.query(&st.appends, &params).await?;
    let mut by_sid: std::collections::HashMap<i64, (bool, i32, Option<i32>)> = std::collections::HashMap::new();
    for r in &rows {
        by_sid.insert(r.try_get(0)?, (r.try_get(1)?, r.try_get(2)?, r.try_get(3)?));
    }
    let mut out = Vec::with_capacity(aps.len());
    for a in &aps {
        let (updated, inserted, stored) =
            *by_sid.get(&a.sid).ok_or_else(|| StoreError::Corrupt("an append without a result".into()))?;
        out.push(match (updated, stored) {
            (true, _) if inserted as usize == a.lines.len() => Appended::Stored,
            (true, _) => {
                return Err(StoreError::Corrupt(format!("an append wrote {inserted} of {} lines", a.lines.len())));
            }
            (false, None) => Appended::Gone,
            (false, Some(s)) => Appended::Moved { stored: u32_of(s) },
        });
    }
    for (a, done) in asks.iter_mut().zip(out) {
        a.set(done);
    }
    Ok(())
}

/// Run the parts of a group in `tx`: the creates together under their
/// studies' locks, the appends as one statement (when they are to distinct
/// sessions), everything else pipelined, the rooms one by one.
async fn run_parts(tx: &Transaction<'_>, st: &Stmts, p: Parts<'_>) -> Result<(), StoreError> {
    let Parts { mut creates, mut appends, rest, rooms } = p;
    if !creates.is_empty() {
        self::creates(tx, st, &mut creates).await?;
    }
    // Sorted by session row: neighbours suffice.
    let distinct = appends.windows(2).all(|w| w[0].req.sid != w[1].req.sid);
    if distinct && !appends.is_empty() {
        self::appends(tx, st, &mut appends).await?;
    } else {
        for a in appends {
            self::appends(tx, st, &mut [a]).await?;
        }
    }
    for r in join_all(rest.into_iter().map(|j| exec(tx, st, j))).await {
        r?;
    }
    for j in rooms {
        exec(tx, st, j).await?;
    }
    Ok(())
}

async fn writer_connection(config: &tokio_postgres::Config, sync: Durability) -> Result<(Client, Stmts), StoreError> {
    let client = connect(config).await?;
    // Equal to SQLite's FULL: a commit returns once it is flushed to disk
    // (and to synchronous standbys, where the lab has them).
    let level = if sync == Durability::Full { "on" } else { "off" };
    client.batch_execute(&format!("SET synchronous_commit = {level}")).await?;
    let st = Stmts::prepare(&client).await?;
    Ok((client, st))
}

/// The PostgreSQL writer: a connection of its own, made again when it is lost.
struct PgWriter {
    config: tokio_postgres::Config,
    sync: Durability,
    conn: Option<(Client, Stmts)>,
    backoff: Duration,
}

impl GroupWriter for PgWriter {
    async fn ready(&mut self) -> Result<(), StoreError> {
        if self.conn.as_ref().is_none_or(|(c, _)| c.is_closed()) {
            self.conn = Some(writer_connection(&self.config, self.sync).await?);
            self.backoff = Duration::from_millis(50);
        }
        Ok(())
    }

    async fn back_off(&mut self) {
        tokio::time::sleep(self.backoff).await;
        self.backoff = (self.backoff * 2).min(Duration::from_secs(2));
    }

    async fn group(&mut self, jobs: &mut [Job]) -> Result<Grouped, StoreError> {
        let (client, st) = self.conn.as_mut().ok_or(StoreError::WriterGone)?;
        let tx = client.transaction().await?;
        if run_parts(&tx, st, Parts::of(jobs)).await.is_err() {
            return Ok(Grouped::RolledBack); // dropping `tx` rolls back
        }
        tx.commit().await?;
        Ok(Grouped::Committed)
    }

    async fn one(&mut self, job: &mut Job) -> Result<(), StoreError> {
        let (client, st) = self.conn.as_mut().ok_or(StoreError::WriterGone)?;
        let tx = client.transaction().await?;
        exec(&tx, st, job).await?;
        Ok(tx.commit().await?)
    }

    fn failed(&self, e: &StoreError) -> StoreError {
        StoreError::Pool(e.to_string())
    }
}

/// The writer task of a store on `config`.
pub(super) async fn run_writer(config: tokio_postgres::Config, sync: Durability, rx: mpsc::UnboundedReceiver<Job>) {
    let writer = PgWriter { config, sync, conn: None, backoff: Duration::from_millis(50) };
    drive(writer, rx).await;
}

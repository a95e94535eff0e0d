//! The PostgreSQL backend: numbered migrations under an advisory lock (so
//! instances starting together migrate once), one writer task per instance
//! that commits many requests' records in one transaction with
//! `synchronous_commit = on` (its statements pipelined on one connection),
//! and a pool of read connections (deadpool-postgres).
//!
//! Several instances write to one database. What keeps them apart is in
//! the statements, not in any instance's memory: an append updates the
//! session row only where it still holds the batch's first line number and
//! inserts its lines in the same statement (so a race between instances is
//! a `Moved`, never a duplicate or a gap), and a new session's condition is
//! chosen under a per-study advisory lock held to the end of its
//! transaction (so the counts it is balanced on are every instance's).

use std::sync::Arc;
use std::time::Duration;

use deadpool_postgres::{Manager, ManagerConfig, Pool, RecyclingMethod};
use futures_util::future::join_all;
use kitchen::Condition;
use tokio::sync::mpsc;
use tokio_postgres::types::ToSql;
use tokio_postgres::{Client, NoTls, Row, Statement};

use super::StoreError;
use super::jobs::{Done, Job, Writer, reply};
use crate::rows::{
    Append, Appended, ConditionCounts, Created, Durability, LineRef, NewSession, Progress, SessionFilter, SessionRow,
    StageTimes,
};

/// The numbered migrations, applied in order; `adviser_schema.version` is
/// the number applied. Version N is the same schema as SQLite's version N.
const MIGRATIONS: [&str; 4] = [
    include_str!("../../migrations/postgres/0001_init.sql"),
    include_str!("../../migrations/postgres/0002_pauses.sql"),
    include_str!("../../migrations/postgres/0003_pilot.sql"),
    include_str!("../../migrations/postgres/0004_stage_times.sql"),
];

/// The advisory lock key that serialises migrations (any constant; "adviser" in ASCII).
const MIGRATION_LOCK: i64 = 0x61_6476_6973_6572;

/// The most jobs one transaction takes.
const MAX_GROUP: usize = 1024;

/// Read connections per instance.
const POOL_SIZE: usize = 8;

const SESSION_COLUMNS: &str = "id, session, study, participant_id, platform_study_id, platform_session_id, condition, seed, \
     scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, stored, ended, steps, violations, \
     collisions, human_burgers, robot_burgers, advice_shown, advice_followed, duration_ms, answers, answers_ms, \
     finished_ms, completion_code, pauses, paused_ms, pilot, started_ms, ended_ms";

type Param<'a> = &'a (dyn ToSql + Sync);

fn u32_of(v: i32) -> u32 {
    v.max(0) as u32
}

fn condition(s: &str) -> Result<Condition, StoreError> {
    s.parse().map_err(|e: kitchen::UnknownCondition| StoreError::Corrupt(e.to_string()))
}

fn session_row(r: &Row) -> Result<SessionRow, StoreError> {
    Ok(SessionRow {
        id: r.try_get(0)?,
        session: r.try_get(1)?,
        study: r.try_get(2)?,
        participant_id: r.try_get(3)?,
        platform_study_id: r.try_get(4)?,
        platform_session_id: r.try_get(5)?,
        condition: condition(r.try_get(6)?)?,
        seed: r.try_get::<_, i64>(7)? as u64,
        scenario: r.try_get(8)?,
        tables_hash: r.try_get(9)?,
        duration_s: u32_of(r.try_get(10)?),
        user_agent: r.try_get(11)?,
        created_ms: r.try_get(12)?,
        last_seen_ms: r.try_get(13)?,
        stored: u32_of(r.try_get(14)?),
        ended: r.try_get(15)?,
        progress: Progress {
            steps: u32_of(r.try_get(16)?),
            violations: u32_of(r.try_get(17)?),
            collisions: u32_of(r.try_get(18)?),
            human_burgers: u32_of(r.try_get(19)?),
            robot_burgers: u32_of(r.try_get(20)?),
            advice_shown: u32_of(r.try_get(21)?),
            advice_followed: u32_of(r.try_get(22)?),
            duration_ms: r.try_get(23)?,
            pauses: u32_of(r.try_get(28)?),
            paused_ms: r.try_get(29)?,
        },
        answers: r.try_get(24)?,
        answers_ms: r.try_get(25)?,
        finished_ms: r.try_get(26)?,
        completion_code: r.try_get(27)?,
        pilot: r.try_get(30)?,
        started_ms: r.try_get(31)?,
        ended_ms: r.try_get(32)?,
    })
}

/// A per-study advisory lock key: the first 8 bytes of the study id's SHA-256.
fn study_lock(study: &str) -> i64 {
    use sha2::Digest;
    let d = sha2::Sha256::digest(study.as_bytes());
    i64::from_le_bytes(d[..8].try_into().expect("8 bytes"))
}

async fn connect(config: &tokio_postgres::Config) -> Result<Client, StoreError> {
    let (client, conn) = config.connect(NoTls).await?;
    tokio::spawn(async move {
        if let Err(e) = conn.await {
            eprintln!("postgres connection: {e}");
        }
    });
    Ok(client)
}

async fn migrate(client: &mut Client) -> Result<(), StoreError> {
    client.execute("SELECT pg_advisory_lock($1)", &[&MIGRATION_LOCK]).await?;
    let r = async {
        client.batch_execute("CREATE TABLE IF NOT EXISTS adviser_schema (version INTEGER NOT NULL)").await?;
        let version: i32 = match client.query_opt("SELECT version FROM adviser_schema", &[]).await? {
            Some(r) => r.try_get(0)?,
            None => {
                client.execute("INSERT INTO adviser_schema (version) VALUES (0)", &[]).await?;
                0
            }
        };
        if version as usize > MIGRATIONS.len() {
            return Err(StoreError::TooNew(version as i64, MIGRATIONS.len()));
        }
        for (i, sql) in MIGRATIONS.iter().enumerate().skip(version as usize) {
            let tx = client.transaction().await?;
            tx.batch_execute(sql).await?;
            tx.execute("UPDATE adviser_schema SET version = $1", &[&((i + 1) as i32)]).await?;
            tx.commit().await?;
        }
        Ok(())
    }
    .await;
    client.execute("SELECT pg_advisory_unlock($1)", &[&MIGRATION_LOCK]).await?;
    r
}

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
                     AND (finished_ms IS NOT NULL OR (last_seen_ms >= $2 AND (stored > 1 OR created_ms >= $3))) \
                     GROUP BY condition",
                )
                .await?,
            insert: c
                .prepare(&format!(
                    "INSERT INTO sessions (session, study, participant_id, platform_study_id, platform_session_id, \
                     condition, seed, scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, pilot) \
                     VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $12, $13) RETURNING {SESSION_COLUMNS}"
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
                    "UPDATE sessions SET finished_ms = $3, completion_code = $2, last_seen_ms = $3 \
                     WHERE session = $1 AND finished_ms IS NULL AND ended AND answers IS NOT NULL",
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
    let params: [Param<'_>; 32] = [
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
    ];
    let placeholders: Vec<String> = (1..=32).map(|i| format!("${i}")).collect();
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

async fn exec(c: &impl tokio_postgres::GenericClient, st: &Stmts, job: &Job) -> Result<Done, StoreError> {
    Ok(match job {
        // Creates are decided together, under their study's lock (`creates`).
        Job::Create(..) => return Err(StoreError::Corrupt("a create outside `creates`".into())),
        Job::Append(..) => {
            let mut out = [None];
            appends(c, st, std::slice::from_ref(job), &[0], &mut out).await?;
            out[0].take().ok_or_else(|| StoreError::Corrupt("an append without a result".into()))?
        }
        Job::Answers(s, json, now, _) => Done::Flag(c.execute(&st.answers, &[s, json, now]).await? == 1),
        Job::Finish(s, code, now, _) => Done::Flag(c.execute(&st.finish, &[s, code, now]).await? == 1),
        Job::Delete(s, _) => {
            // The line count is read from the statement's snapshot, before the cascade.
            let r = c
                .query_one(
                    "WITH d AS (DELETE FROM sessions WHERE session = $1 RETURNING id) \
                     SELECT (SELECT COUNT(*) FROM d)::INTEGER, \
                     (SELECT COUNT(*) FROM lines WHERE sid IN (SELECT id FROM d))::INTEGER",
                    &[s],
                )
                .await?;
            let (n, lines): (i32, i32) = (r.try_get(0)?, r.try_get(1)?);
            Done::Count((n > 0).then_some(u32_of(lines)))
        }
        Job::DeletePilot(study, _) => {
            let mut keys = c
                .query("DELETE FROM sessions WHERE study = $1 AND pilot RETURNING session", &[study])
                .await?
                .iter()
                .map(|r| r.try_get(0))
                .collect::<Result<Vec<String>, _>>()?;
            keys.sort();
            Done::Keys(keys)
        }
        Job::SetMeta(k, v, replace, _) => {
            let sql = if *replace {
                "INSERT INTO meta (key, value) VALUES ($1, $2) ON CONFLICT (key) DO UPDATE SET value = EXCLUDED.value"
            } else {
                "INSERT INTO meta (key, value) VALUES ($1, $2) ON CONFLICT (key) DO NOTHING"
            };
            Done::Flag(c.execute(sql, &[k, v]).await? == 1)
        }
        Job::Import(b, _) => Done::Flag(import(c, &b.0, &b.1).await?),
    })
}

/// The order a group's jobs run in: creates first (they take the study's
/// advisory lock), then the rest by session row, so that two instances'
/// transactions lock rows in one order.
fn order(jobs: &[Job]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..jobs.len()).collect();
    idx.sort_by_key(|&i| match &jobs[i] {
        Job::Create(..) => (0, 0),
        Job::Append(a, _) => (1, a.sid),
        _ => (2, 0),
    });
    idx
}

/// The creates of a group, decided together: each study's lock is taken,
/// every participant looked up and each study's counts read (pipelined),
/// then the new sessions are assigned one after another as if created one
/// by one (each counts for the next), and inserted (pipelined).
async fn creates(
    tx: &tokio_postgres::Transaction<'_>,
    st: &Stmts,
    jobs: &[Job],
    idx: &[usize],
    out: &mut [Option<Done>],
) -> Result<(), StoreError> {
    let news: Vec<(usize, &NewSession)> = idx
        .iter()
        .map(|&i| match &jobs[i] {
            Job::Create(n, _) => (i, &**n),
            _ => unreachable!("creates only"),
        })
        .collect();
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
                out[*i] = Some(Done::Created(Box::new(Created::AlreadyParticipated)));
            } else {
                steps.push((*i, Step::Touch(row.id, n.now_ms)));
                out[*i] = Some(Done::Created(Box::new(Created::Resumed(SessionRow { last_seen_ms: n.now_ms, ..row }))));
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
            None => out[*i] = Some(Done::Created(Box::new(Created::Full))),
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
                    ],
                )
                .await
                .map(Some),
        }
    }))
    .await;
    for ((i, _), d) in steps.iter().zip(done) {
        if let Some(r) = d? {
            out[*i] = Some(Done::Created(Box::new(Created::New(session_row(&r)?))));
        }
    }
    Ok(())
}

/// Appends as one statement (`Stmts::appends`); each result in `out`.
/// Only for appends to distinct sessions.
async fn appends(
    tx: &impl tokio_postgres::GenericClient,
    st: &Stmts,
    jobs: &[Job],
    idx: &[usize],
    out: &mut [Option<Done>],
) -> Result<(), StoreError> {
    let aps: Vec<&Append> = idx
        .iter()
        .map(|&i| match &jobs[i] {
            Job::Append(a, _) => a,
            _ => unreachable!("appends only"),
        })
        .collect();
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
    for (&i, a) in idx.iter().zip(&aps) {
        let (updated, inserted, stored) =
            *by_sid.get(&a.sid).ok_or_else(|| StoreError::Corrupt("an append without a result".into()))?;
        out[i] = Some(Done::Appended(match (updated, stored) {
            (true, _) if inserted as usize == a.lines.len() => Appended::Stored,
            (true, _) => {
                return Err(StoreError::Corrupt(format!("an append wrote {inserted} of {} lines", a.lines.len())));
            }
            (false, None) => Appended::Gone,
            (false, Some(s)) => Appended::Moved { stored: u32_of(s) },
        }));
    }
    Ok(())
}

/// Run `jobs` in one transaction: the creates together under their
/// studies' locks, the appends as one statement, everything else pipelined. `None` if any of them
/// failed (the transaction is rolled back).
async fn group(client: &mut Client, st: &Stmts, jobs: &[Job]) -> Result<Option<Vec<Done>>, StoreError> {
    let tx = client.transaction().await?;
    let idx = order(jobs);
    let mut out: Vec<Option<Done>> = (0..jobs.len()).map(|_| None).collect();
    let split = idx.iter().take_while(|&&i| matches!(jobs[i], Job::Create(..))).count();
    if split > 0 && creates(&tx, st, jobs, &idx[..split], &mut out).await.is_err() {
        return Ok(None);
    }
    let mut rest = &idx[split..];
    let n_appends = rest.iter().take_while(|&&i| matches!(jobs[i], Job::Append(..))).count();
    let distinct = rest[..n_appends].windows(2).all(|w| match (&jobs[w[0]], &jobs[w[1]]) {
        (Job::Append(a, _), Job::Append(b, _)) => a.sid != b.sid, // sorted by sid: neighbours suffice
        _ => true,
    });
    if n_appends > 0 && distinct {
        if appends(&tx, st, jobs, &rest[..n_appends], &mut out).await.is_err() {
            return Ok(None);
        }
        rest = &rest[n_appends..];
    }
    let rest_done = join_all(rest.iter().map(|&i| exec(&tx, st, &jobs[i]))).await;
    for (&i, r) in rest.iter().zip(rest_done) {
        match r {
            Ok(d) => out[i] = Some(d),
            Err(_) => return Ok(None),
        }
    }
    tx.commit().await?;
    Ok(Some(out.into_iter().map(|d| d.expect("every job ran")).collect()))
}

async fn one(client: &mut Client, st: &Stmts, job: &Job) -> Result<Done, StoreError> {
    let tx = client.transaction().await?;
    let d = if matches!(job, Job::Create(..)) {
        let mut out = [None];
        creates(&tx, st, std::slice::from_ref(job), &[0], &mut out).await?;
        out[0].take().ok_or_else(|| StoreError::Corrupt("a create without a result".into()))?
    } else {
        exec(&tx, st, job).await?
    };
    tx.commit().await?;
    Ok(d)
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

async fn run_writer(config: tokio_postgres::Config, sync: Durability, mut rx: mpsc::UnboundedReceiver<Job>) {
    let mut conn: Option<(Client, Stmts)> = None;
    let mut backoff = Duration::from_millis(50);
    while let Some(first) = rx.recv().await {
        let mut jobs = vec![first];
        while jobs.len() < MAX_GROUP {
            match rx.try_recv() {
                Ok(j) => jobs.push(j),
                Err(_) => break,
            }
        }
        if conn.as_ref().is_none_or(|(c, _)| c.is_closed()) {
            match writer_connection(&config, sync).await {
                Ok(c) => {
                    conn = Some(c);
                    backoff = Duration::from_millis(50);
                }
                Err(e) => {
                    // Nothing was written: every request is answered with the
                    // failure (the client retries), and the next group tries again.
                    let msg = e.to_string();
                    for j in jobs {
                        reply(j, Err(StoreError::Pool(msg.clone())));
                    }
                    tokio::time::sleep(backoff).await;
                    backoff = (backoff * 2).min(Duration::from_secs(2));
                    continue;
                }
            }
        }
        let (client, st) = conn.as_mut().expect("connected");
        match group(client, st, &jobs).await {
            Ok(Some(done)) => {
                for (j, d) in jobs.into_iter().zip(done) {
                    reply(j, Ok(d));
                }
            }
            Ok(None) => {
                // Some job failed: run each on its own, so the others still commit.
                for j in jobs {
                    let r = one(client, st, &j).await;
                    reply(j, r);
                }
            }
            Err(e) => {
                // The commit itself failed (or the connection): nothing of
                // the group is acknowledged.
                let msg = e.to_string();
                for j in jobs {
                    reply(j, Err(StoreError::Pool(msg.clone())));
                }
            }
        }
    }
}

/// The PostgreSQL store's handle (cheap to clone).
#[derive(Clone)]
pub struct PgStore {
    pub(super) writer: Writer,
    pool: Pool,
    describe: Arc<str>,
}

/// A consistent read-only view: a `REPEATABLE READ READ ONLY` transaction,
/// read from a blocking thread (the closure of [`PgStore::snapshot`]).
pub struct PgSnap<'a> {
    tx: &'a deadpool_postgres::Transaction<'a>,
    rt: &'a tokio::runtime::Handle,
}

/// Rows of a query read in pages of this many (a portal), so an export
/// holds one page in memory, not the study.
const PAGE: i32 = 512;

impl PgSnap<'_> {
    fn each_row(
        &self,
        sql: &str,
        params: &[Param<'_>],
        mut each: impl FnMut(&Row) -> Result<bool, StoreError>,
    ) -> Result<(), StoreError> {
        // Each page is fetched in its own `block_on`, and `each` runs outside
        // it, so that `each` may read more (the portal stays open meanwhile).
        let portal = self.rt.block_on(async {
            let stmt = self.tx.prepare(sql).await?;
            self.tx.bind(&stmt, params).await
        })?;
        loop {
            let rows = self.rt.block_on(self.tx.query_portal(&portal, PAGE))?;
            for r in &rows {
                if !each(r)? {
                    return Ok(());
                }
            }
            if rows.len() < PAGE as usize {
                return Ok(());
            }
        }
    }

    /// Call `each` for every session of a study in creation order.
    pub fn for_each_session(&self, study: &str, mut each: impl FnMut(SessionRow) -> bool) -> Result<(), StoreError> {
        self.each_row(
            &format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE study = $1 ORDER BY created_ms, session"),
            &[&study],
            |r| Ok(each(session_row(r)?)),
        )
    }

    /// Call `each` for every line of a study's logs, sessions in creation order, lines in order.
    pub fn for_each_line(&self, study: &str, mut each: impl FnMut(LineRef<'_>) -> bool) -> Result<(), StoreError> {
        self.each_row(
            "SELECT s.session, s.participant_id, s.condition, l.n, l.text, s.pilot FROM sessions s \
             JOIN lines l ON l.sid = s.id WHERE s.study = $1 ORDER BY s.created_ms, s.session, l.n",
            &[&study],
            |r| {
                let (session, pid, cond, n, text, pilot): (String, String, String, i32, String, bool) =
                    (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?, r.try_get(3)?, r.try_get(4)?, r.try_get(5)?);
                Ok(each(LineRef {
                    session: &session,
                    participant_id: &pid,
                    condition: &cond,
                    n: u32_of(n),
                    text: &text,
                    pilot,
                }))
            },
        )
    }

    /// Every line of one session's log, in order.
    pub fn log_lines(&self, id: i64) -> Result<Vec<String>, StoreError> {
        let mut out = Vec::new();
        self.each_row("SELECT text FROM lines WHERE sid = $1 ORDER BY n", &[&id], |r| {
            out.push(r.try_get(0)?);
            Ok(true)
        })?;
        Ok(out)
    }

    /// The ids of every study with sessions, in order.
    pub fn studies(&self) -> Result<Vec<String>, StoreError> {
        let mut out = Vec::new();
        self.each_row("SELECT DISTINCT study FROM sessions ORDER BY study", &[], |r| {
            out.push(r.try_get(0)?);
            Ok(true)
        })?;
        Ok(out)
    }

    /// Every metadata key and value, in key order.
    pub fn meta(&self) -> Result<Vec<(String, String)>, StoreError> {
        let mut out = Vec::new();
        self.each_row("SELECT key, value FROM meta ORDER BY key", &[], |r| {
            out.push((r.try_get(0)?, r.try_get(1)?));
            Ok(true)
        })?;
        Ok(out)
    }
}

impl PgStore {
    /// Connect, migrate (once, however many instances start together), and
    /// start the writer.
    pub async fn open(url: &str, sync: Durability) -> Result<PgStore, StoreError> {
        let describe: Arc<str> = super::redact(url).into();
        let mut config: tokio_postgres::Config =
            url.parse().map_err(|e| StoreError::Address(format!("`{describe}`: {e}")))?;
        config.application_name("adviser");
        config.connect_timeout(Duration::from_secs(10));
        let mut client = connect(&config).await.map_err(|e| match e {
            StoreError::Postgres(e) => StoreError::Address(format!("cannot connect to {describe}: {e}")),
            other => other,
        })?;
        migrate(&mut client).await?;
        drop(client);
        let mgr =
            Manager::from_config(config.clone(), NoTls, ManagerConfig { recycling_method: RecyclingMethod::Fast });
        let pool = Pool::builder(mgr).max_size(POOL_SIZE).build().map_err(|e| StoreError::Pool(e.to_string()))?;
        let (writer, rx) = Writer::new();
        tokio::spawn(run_writer(config, sync, rx));
        Ok(PgStore { writer, pool, describe })
    }

    /// The address, without its password.
    pub fn describe(&self) -> &str {
        &self.describe
    }

    /// A metadata value.
    pub async fn meta(&self, key: &str) -> Result<Option<String>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c.prepare_cached("SELECT value FROM meta WHERE key = $1").await?;
        Ok(c.query_opt(&stmt, &[&key]).await?.map(|r| r.try_get(0)).transpose()?)
    }

    /// One session.
    pub async fn session(&self, session: &str) -> Result<Option<SessionRow>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c.prepare_cached(&format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE session = $1")).await?;
        c.query_opt(&stmt, &[&session]).await?.map(|r| session_row(&r)).transpose()
    }

    /// Lines `from..to` of a session's log.
    pub async fn lines(&self, session: &str, from: u32, to: u32) -> Result<Vec<String>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c
            .prepare_cached(
                "SELECT text FROM lines WHERE sid = (SELECT id FROM sessions WHERE session = $1) \
                 AND n >= $2 AND n < $3 ORDER BY n",
            )
            .await?;
        let (from, to) = (from.min(i32::MAX as u32) as i32, to.min(i32::MAX as u32) as i32);
        Ok(c.query(&stmt, &[&session, &from, &to]).await?.iter().map(|r| r.try_get(0)).collect::<Result<_, _>>()?)
    }

    /// Counts per condition of a study.
    pub async fn counts(
        &self,
        study: &str,
        abandoned_before_ms: i64,
    ) -> Result<Vec<(Condition, ConditionCounts)>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c
            .prepare_cached(
                "SELECT condition, COUNT(*) FILTER (WHERE NOT pilot)::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND finished_ms IS NOT NULL)::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND finished_ms IS NULL AND last_seen_ms < $2)::INTEGER, \
                 COUNT(*) FILTER (WHERE pilot)::INTEGER FROM sessions \
                 WHERE study = $1 GROUP BY condition ORDER BY condition",
            )
            .await?;
        c.query(&stmt, &[&study, &abandoned_before_ms])
            .await?
            .iter()
            .map(|r| {
                Ok((
                    condition(r.try_get(0)?)?,
                    ConditionCounts {
                        started: u32_of(r.try_get(1)?),
                        finished: u32_of(r.try_get(2)?),
                        abandoned: u32_of(r.try_get(3)?),
                        pilot: u32_of(r.try_get(4)?),
                    },
                ))
            })
            .collect()
    }

    /// Every non-pilot session's stage times, for the funnel.
    pub async fn stage_times(&self, study: &str) -> Result<Vec<StageTimes>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c
            .prepare_cached(
                "SELECT condition, created_ms, started_ms, ended_ms, answers_ms, finished_ms, stored, ended, \
                 answers IS NOT NULL FROM sessions WHERE study = $1 AND NOT pilot ORDER BY created_ms, session",
            )
            .await?;
        c.query(&stmt, &[&study])
            .await?
            .iter()
            .map(|r| {
                Ok(StageTimes {
                    condition: condition(r.try_get(0)?)?,
                    created_ms: r.try_get(1)?,
                    started_ms: r.try_get(2)?,
                    ended_ms: r.try_get(3)?,
                    answers_ms: r.try_get(4)?,
                    finished_ms: r.try_get(5)?,
                    started: r.try_get::<_, i32>(6)? > 0,
                    ended: r.try_get(7)?,
                    answered: r.try_get(8)?,
                })
            })
            .collect()
    }

    /// One page of a study's sessions, newest first, with the number that match.
    pub async fn sessions_page(
        &self,
        study: &str,
        filter: SessionFilter,
    ) -> Result<(u32, Vec<SessionRow>), StoreError> {
        let mut clauses = vec!["study = $1".to_string()];
        let cond = filter.condition.map(|c| c.name().to_string()).unwrap_or_default();
        let mut params: Vec<Param<'_>> = vec![&study];
        if filter.condition.is_some() {
            params.push(&cond);
            clauses.push(format!("condition = ${}", params.len()));
        }
        match filter.pilot {
            Some(true) => clauses.push("pilot".into()),
            Some(false) => clauses.push("NOT pilot".into()),
            None => {}
        }
        // The same rule as `SessionRow::status`, in SQL.
        let status = match filter.status.as_deref() {
            None => None,
            Some("finished") => Some("finished_ms IS NOT NULL"),
            Some("abandoned") => Some("finished_ms IS NULL AND last_seen_ms < $C"),
            Some("questionnaire") => Some("finished_ms IS NULL AND last_seen_ms >= $C AND ended"),
            Some("playing") => Some("finished_ms IS NULL AND last_seen_ms >= $C AND NOT ended AND stored > 0"),
            Some("consented") => Some("finished_ms IS NULL AND last_seen_ms >= $C AND stored = 0"),
            Some(_) => Some("FALSE"),
        };
        if let Some(s) = status {
            if s.contains("$C") {
                params.push(&filter.abandoned_before_ms);
                clauses.push(s.replace("$C", &format!("${}", params.len())));
            } else {
                clauses.push(s.to_string());
            }
        }
        let wh = clauses.join(" AND ");
        let (limit, offset) = (filter.limit as i64, filter.offset as i64);
        let c = self.pool.get().await?;
        let total: i64 =
            c.query_one(&format!("SELECT COUNT(*) FROM sessions WHERE {wh}"), &params).await?.try_get(0)?;
        let n = params.len();
        params.push(&limit);
        params.push(&offset);
        let rows = c
            .query(
                &format!(
                    "SELECT {SESSION_COLUMNS} FROM sessions WHERE {wh} ORDER BY created_ms DESC, session \
                     LIMIT ${} OFFSET ${}",
                    n + 1,
                    n + 2
                ),
                &params,
            )
            .await?
            .iter()
            .map(session_row)
            .collect::<Result<Vec<_>, _>>()?;
        Ok((total.max(0) as u32, rows))
    }

    /// Run `f` over one consistent snapshot, on a blocking thread.
    pub async fn snapshot<T: Send + 'static>(
        &self,
        f: impl FnOnce(PgSnap<'_>) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        let pool = self.pool.clone();
        let rt = tokio::runtime::Handle::current();
        tokio::task::spawn_blocking(move || {
            let mut c = rt.block_on(pool.get())?;
            let tx = rt.block_on(
                c.build_transaction()
                    .isolation_level(tokio_postgres::IsolationLevel::RepeatableRead)
                    .read_only(true)
                    .start(),
            )?;
            let out = f(PgSnap { tx: &tx, rt: &rt });
            drop(tx); // read only: nothing to commit
            out
        })
        .await
        .map_err(|e| StoreError::Io(std::io::Error::other(e.to_string())))?
    }
}

/// A new, empty database named `<prefix>_<random>` on the server that
/// `base` (a `postgres://` URL) points to; its URL. For tests and load
/// measurements, which each want a study database of their own.
pub async fn scratch_database(base: &str, prefix: &str) -> Result<String, StoreError> {
    let config: tokio_postgres::Config =
        base.parse().map_err(|e| StoreError::Address(format!("`{}`: {e}", super::redact(base))))?;
    let client = connect(&config).await?;
    let name = format!("{prefix}_{}", crate::random_hex(6));
    if !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
        return Err(StoreError::Address(format!("`{prefix}`: a database name prefix is letters, digits and _")));
    }
    client.batch_execute(&format!("CREATE DATABASE {name}")).await?;
    let (scheme, rest) = base
        .split_once("://")
        .ok_or_else(|| StoreError::Address(format!("`{}`: not a postgres:// URL", super::redact(base))))?;
    let (authority, query) = match rest.split_once('/') {
        Some((a, path)) => (a, path.split_once('?').map(|(_, q)| q)),
        None => (rest.split_once('?').map_or(rest, |(a, _)| a), rest.split_once('?').map(|(_, q)| q)),
    };
    Ok(match query {
        Some(q) => format!("{scheme}://{authority}/{name}?{q}"),
        None => format!("{scheme}://{authority}/{name}"),
    })
}

//! The SQLite backend's writer: one connection on a thread of its own,
//! running the group-commit driver; each job's statements, and the inserts
//! of a new session, an append and a copied session.

use rusqlite::{Connection, OptionalExtension, params};
use tokio::sync::mpsc;

use super::decode::{get_session, session_row};
use super::rooms;
use crate::columns::SESSION_COLUMNS;
use crate::driver::{GroupWriter, Grouped, drive};
use crate::error::StoreError;
use crate::jobs::Job;
use study::rows::{Append, Appended, Created, DeclineRow, NewSession, SessionRow};

fn create(conn: &Connection, n: &NewSession) -> Result<Created, StoreError> {
    let existing = conn
        .prepare_cached(&format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE study = ?1 AND participant_id = ?2"))?
        .query_row([&n.study, &n.participant_id], session_row)
        .optional()?;
    if let Some(row) = existing {
        if row.finished_ms.is_some() {
            return Ok(Created::AlreadyParticipated);
        }
        conn.prepare_cached("UPDATE sessions SET last_seen_ms = ?2 WHERE session = ?1")?
            .execute(params![row.session, n.now_ms])?;
        return Ok(Created::Resumed(SessionRow { last_seen_ms: n.now_ms, ..row }));
    }
    // Started and not abandoned, per condition: pilot sessions never count,
    // nor do sessions that posted no step since long.
    let mut stmt = conn.prepare_cached(
        "SELECT condition, COUNT(*) FROM sessions WHERE study = ?1 AND pilot = 0 AND (finished_ms IS NOT NULL \
         OR (outcome IS NULL AND last_seen_ms >= ?2 AND (stored > 1 OR started_ms IS NOT NULL \
         OR last_seen_ms >= ?3))) GROUP BY condition",
    )?;
    let counts = stmt
        .query_map(params![n.study, n.abandoned_before_ms, n.unstarted_before_ms], |r| Ok((r.get(0)?, r.get(1)?)))?
        .collect::<Result<Vec<(String, u32)>, _>>()?;
    let Some(cond) = n.assign(&counts) else {
        return Ok(Created::Full);
    };
    conn.prepare_cached(
        "INSERT INTO sessions (session, study, participant_id, platform_study_id, platform_session_id, condition, seed, \
         scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, pilot, language) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?12, ?13, ?14)",
    )?
    .execute(params![
        n.session,
        n.study,
        n.participant_id,
        n.platform_study_id,
        n.platform_session_id,
        cond.name(),
        n.seed as i64,
        n.scenario,
        n.tables_hash,
        n.duration_s,
        n.user_agent,
        n.now_ms,
        n.pilot,
        n.language.code()
    ])?;
    Ok(Created::New(get_session(conn, &n.session)?.expect("just inserted")))
}

fn append(conn: &Connection, a: &Append) -> Result<Appended, StoreError> {
    let p = &a.progress;
    let changed = conn
        .prepare_cached(
            "UPDATE sessions SET stored = ?2, ended = ?3, steps = ?4, violations = ?5, collisions = ?6, \
             human_burgers = ?7, robot_burgers = ?8, advice_shown = ?9, advice_followed = ?10, duration_ms = ?11, \
             last_seen_ms = ?12, pauses = ?14, paused_ms = ?15, \
             started_ms = COALESCE(started_ms, CASE WHEN ?13 = 0 THEN ?12 END), \
             ended_ms = CASE WHEN ?3 THEN COALESCE(ended_ms, ?12) ELSE ended_ms END \
             WHERE id = ?1 AND stored = ?13 AND session = ?16",
        )?
        .execute(params![
            a.sid,
            a.from + a.lines.len() as u32,
            a.ended,
            p.steps,
            p.violations,
            p.collisions,
            p.human_burgers,
            p.robot_burgers,
            p.advice_shown,
            p.advice_followed,
            p.duration_ms,
            a.now_ms,
            a.from,
            p.pauses,
            p.paused_ms,
            a.session
        ])?;
    if changed == 0 {
        // Withdrawn meanwhile, or not where the caller thought.
        let stored: Option<u32> = conn
            .prepare_cached("SELECT stored FROM sessions WHERE id = ?1 AND session = ?2")?
            .query_row(params![a.sid, a.session], |r| r.get(0))
            .optional()?;
        return Ok(stored.map_or(Appended::Gone, |stored| Appended::Moved { stored }));
    }
    let mut ins = conn.prepare_cached("INSERT INTO lines (sid, n, text) VALUES (?1, ?2, ?3)")?;
    for (i, l) in a.lines.iter().enumerate() {
        ins.execute(params![a.sid, a.from + i as u32, l])?;
    }
    Ok(Appended::Stored)
}

/// Insert a stored session as it is (a copy from another store): every
/// column but the row id, and its lines. `false` if the session key or the
/// participant is there already.
pub(crate) fn import(conn: &Connection, row: &SessionRow, lines: &[String]) -> Result<bool, StoreError> {
    let clash: bool = conn
        .prepare_cached(
            "SELECT EXISTS (SELECT 1 FROM sessions WHERE session = ?1 OR (study = ?2 AND participant_id = ?3))",
        )?
        .query_row(params![row.session, row.study, row.participant_id], |r| r.get(0))?;
    if clash {
        return Ok(false);
    }
    let p = &row.progress;
    conn.prepare_cached(&format!(
        "INSERT INTO sessions ({}) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, \
         ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29, ?30, ?31, ?32, ?33, ?34, ?35, ?36, ?37, ?38, ?39, ?40, ?41, ?42)",
        &SESSION_COLUMNS["id, ".len()..]
    ))?
    .execute(params![
        row.session,
        row.study,
        row.participant_id,
        row.platform_study_id,
        row.platform_session_id,
        row.condition.name(),
        row.seed as i64,
        row.scenario,
        row.tables_hash,
        row.duration_s,
        row.user_agent,
        row.created_ms,
        row.last_seen_ms,
        row.stored,
        row.ended,
        p.steps,
        p.violations,
        p.collisions,
        p.human_burgers,
        p.robot_burgers,
        p.advice_shown,
        p.advice_followed,
        p.duration_ms,
        row.answers,
        row.answers_ms,
        row.finished_ms,
        row.completion_code,
        p.pauses,
        p.paused_ms,
        row.pilot,
        row.started_ms,
        row.ended_ms,
        row.outcome.map(|o| o.name()),
        row.outcome_ms,
        row.check.as_ref().map_or(0, |c| c.tries),
        row.check.as_ref().and_then(|c| c.passed),
        row.check.as_ref().map_or(0, |c| c.first_right),
        row.check.as_ref().map(|c| c.answers.as_str()),
        row.language.code(),
        row.sound.as_ref().map_or(0, |c| c.tries),
        row.sound.as_ref().and_then(|c| c.heard),
        row.sound.as_ref().map(|c| c.tries_json.as_str())
    ])?;
    let sid = conn.last_insert_rowid();
    let mut ins = conn.prepare_cached("INSERT INTO lines (sid, n, text) VALUES (?1, ?2, ?3)")?;
    for (i, l) in lines.iter().enumerate() {
        ins.execute(params![sid, i as u32, l])?;
    }
    Ok(true)
}

/// Insert a declined consent (new, or copied from another store); its row id.
pub(crate) fn import_decline(conn: &Connection, r: &DeclineRow) -> Result<i64, StoreError> {
    conn.prepare_cached(
        "INSERT INTO declines (study, participant_id, platform_study_id, platform_session_id, user_agent, \
         created_ms, pilot, completion_code) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
    )?
    .execute(params![
        r.study,
        r.participant_id,
        r.platform_study_id,
        r.platform_session_id,
        r.user_agent,
        r.created_ms,
        r.pilot,
        r.completion_code
    ])?;
    Ok(conn.last_insert_rowid())
}

/// Run `job` in `conn`'s open transaction, setting its answer.
fn exec(conn: &Connection, job: &mut Job) -> Result<(), StoreError> {
    match job {
        Job::Create(a) => a.set(create(conn, &a.req)?),
        Job::Append(a) => a.set(append(conn, &a.req)?),
        Job::Answers(a) => {
            let r = &a.req;
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET answers = ?2, answers_ms = ?3, last_seen_ms = ?3 \
                     WHERE session = ?1 AND finished_ms IS NULL",
                )?
                .execute(params![r.session, r.json, r.now_ms])?;
            a.set(n == 1);
        }
        Job::Finish(a) => {
            let r = &a.req;
            let outcome = r.outcome.map(|o| o.name());
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET finished_ms = ?3, completion_code = ?2, last_seen_ms = ?3, outcome = ?4, \
                     outcome_ms = CASE WHEN ?4 IS NULL THEN NULL ELSE ?3 END \
                     WHERE session = ?1 AND finished_ms IS NULL AND outcome IS NULL AND ended = 1 \
                     AND answers IS NOT NULL",
                )?
                .execute(params![r.session, r.code, r.now_ms, outcome])?;
            a.set(n == 1);
        }
        Job::Delete(a) => {
            let s = &a.req.session;
            let lines: u32 = conn.query_row(
                "SELECT COUNT(*) FROM lines WHERE sid = (SELECT id FROM sessions WHERE session = ?1)",
                [s],
                |r| r.get(0),
            )?;
            // A room's seat keeps its place in the room (its partner's game is the same log) but no longer names the participant.
            conn.execute("UPDATE room_seats SET session = NULL, participant_id = 'withdrawn' WHERE session = ?1", [s])?;
            let n = conn.execute("DELETE FROM sessions WHERE session = ?1", [s])?;
            a.set((n > 0).then_some(lines));
        }
        Job::DeletePilot(a) => {
            let study = &a.req.study;
            let keys = conn
                .prepare_cached("SELECT session FROM sessions WHERE study = ?1 AND pilot = 1 ORDER BY session")?
                .query_map([study], |r| r.get(0))?
                .collect::<Result<Vec<String>, _>>()?;
            conn.execute("DELETE FROM sessions WHERE study = ?1 AND pilot = 1", [study])?;
            // Pilot rooms (only pilots play in them) go with their logs.
            conn.execute("DELETE FROM rooms WHERE study = ?1 AND pilot = 1", [study])?;
            a.set(keys);
        }
        Job::SetMeta(a) => {
            let r = &a.req;
            let sql = if r.replace {
                "INSERT INTO meta (key, value) VALUES (?1, ?2) ON CONFLICT (key) DO UPDATE SET value = ?2"
            } else {
                "INSERT INTO meta (key, value) VALUES (?1, ?2) ON CONFLICT (key) DO NOTHING"
            };
            let n = conn.execute(sql, [&r.key, &r.value])?;
            a.set(n == 1);
        }
        Job::Import(a) => a.set(import(conn, &a.req.row, &a.req.lines)?),
        Job::ImportRoom(a) => a.set(rooms::import_room(conn, &a.req.row, &a.req.lines)?),
        Job::CreateRoom(a) => a.set(rooms::create_room(conn, &a.req)?),
        Job::AppendRoom(a) => a.set(rooms::append_room(conn, &a.req)?),
        other => endings(conn, other)?,
    }
    Ok(())
}

/// The jobs of how sessions end and of who was seen: a check's try, an
/// unfinished end, a failed room, the lobby's sightings, a declined consent.
fn endings(conn: &Connection, job: &mut Job) -> Result<(), StoreError> {
    match job {
        Job::Check(a) => {
            let r = &a.req;
            let failed = r.record.passed == Some(false);
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET check_tries = ?2, check_passed = ?3, check_first_right = ?4, \
                     check_answers = ?5, last_seen_ms = ?6, \
                     outcome = CASE WHEN ?7 THEN 'failed-check' ELSE NULL END, \
                     outcome_ms = CASE WHEN ?7 THEN ?6 ELSE NULL END, \
                     completion_code = CASE WHEN ?7 THEN ?8 ELSE NULL END \
                     WHERE session = ?1 AND finished_ms IS NULL AND outcome IS NULL",
                )?
                .execute(params![
                    r.session,
                    r.record.tries,
                    r.record.passed,
                    r.record.first_right,
                    r.record.answers,
                    r.now_ms,
                    failed,
                    r.code
                ])?;
            a.set(n == 1);
        }
        Job::Sound(a) => {
            let r = &a.req;
            let failed = r.record.heard == Some(false);
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET sound_tries = ?2, sound_heard = ?3, sound_tries_json = ?4, last_seen_ms = ?5, \
                     outcome = CASE WHEN ?6 THEN 'cannot-take-part' ELSE NULL END, \
                     outcome_ms = CASE WHEN ?6 THEN ?5 ELSE NULL END, \
                     completion_code = CASE WHEN ?6 THEN ?7 ELSE NULL END \
                     WHERE session = ?1 AND finished_ms IS NULL AND outcome IS NULL",
                )?
                .execute(params![
                    r.session,
                    r.record.tries,
                    r.record.heard,
                    r.record.tries_json,
                    r.now_ms,
                    failed,
                    r.code
                ])?;
            a.set(n == 1);
        }
        Job::EndAs(a) => {
            let r = &a.req;
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET outcome = ?2, outcome_ms = ?3, completion_code = ?4, last_seen_ms = ?3 \
                     WHERE session = ?1 AND finished_ms IS NULL AND outcome IS NULL",
                )?
                .execute(params![r.session, r.outcome.name(), r.now_ms, r.code])?;
            a.set(n == 1);
        }
        Job::Decline(a) => a.set(import_decline(conn, &a.req)?),
        Job::Version(a) => a.set(super::versions::record(conn, &a.req)?),
        Job::FailRoom(a) => {
            let r = &a.req;
            conn.prepare_cached("UPDATE rooms SET failed = ?2 WHERE room = ?1 AND failed IS NULL")?
                .execute(params![r.room, r.reason])?;
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET outcome = 'room-failed', outcome_ms = ?2, completion_code = ?3, \
                     last_seen_ms = ?2 WHERE session IN (SELECT s.session FROM room_seats s JOIN rooms r \
                     ON r.id = s.rid WHERE r.room = ?1) AND finished_ms IS NULL AND outcome IS NULL",
                )?
                .execute(params![r.room, r.now_ms, r.code])?;
            a.set(n as u32);
        }
        Job::Touch(a) => {
            let r = &a.req;
            let mut stmt = conn.prepare_cached(
                "UPDATE sessions SET last_seen_ms = MAX(last_seen_ms, ?2) WHERE session = ?1 AND finished_ms IS NULL",
            )?;
            let mut n = 0;
            for s in &r.sessions {
                n += stmt.execute(params![s, r.now_ms])? as u32;
            }
            a.set(n);
        }
        // The others are `exec`'s; one left unanswered would be reported
        // as a write without its answer.
        _ => {}
    }
    Ok(())
}

/// The SQLite writer: its own connection, on its own thread.
struct SqliteWriter(Connection);

impl SqliteWriter {
    /// A transaction that takes the write lock first, so that another
    /// process's writer on the same file makes this one wait (busy_timeout),
    /// not fail when a read would have to become a write.
    fn transaction(&mut self) -> Result<rusqlite::Transaction<'_>, StoreError> {
        Ok(self.0.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?)
    }
}

impl GroupWriter for SqliteWriter {
    async fn group(&mut self, jobs: &mut [Job]) -> Result<Grouped, StoreError> {
        let tx = self.transaction()?;
        for j in jobs {
            if exec(&tx, j).is_err() {
                return Ok(Grouped::RolledBack); // dropping `tx` rolls back
            }
        }
        tx.commit()?;
        Ok(Grouped::Committed)
    }

    async fn one(&mut self, job: &mut Job) -> Result<(), StoreError> {
        let tx = self.transaction()?;
        exec(&tx, job)?;
        Ok(tx.commit()?)
    }

    fn failed(&self, e: &StoreError) -> StoreError {
        StoreError::Io(std::io::Error::other(e.to_string()))
    }

    async fn after_deletes(&mut self) {
        // Withdrawn data also leaves the write-ahead log.
        let _ = self.0.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()));
    }
}

/// The writer thread: the driver on a runtime of its own (every statement
/// blocks, and nothing else runs there).
pub(super) fn run_writer(conn: Connection, rx: mpsc::UnboundedReceiver<Job>) {
    match tokio::runtime::Builder::new_current_thread().build() {
        Ok(rt) => rt.block_on(drive(SqliteWriter(conn), rx)),
        // Every request is answered `WriterGone` when `rx` drops.
        Err(e) => tracing::error!("the SQLite writer cannot start: {e}"),
    }
}

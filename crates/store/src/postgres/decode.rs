//! PostgreSQL rows into the store's records: the session columns in the
//! order every query selects them, and their types.

use kitchen::Condition;
use tokio_postgres::Row;
use tokio_postgres::types::ToSql;

use crate::error::StoreError;
use study::rows::{Progress, SessionRow};

pub(super) const SESSION_COLUMNS: &str = "id, session, study, participant_id, platform_study_id, platform_session_id, condition, seed, \
     scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, stored, ended, steps, violations, \
     collisions, human_burgers, robot_burgers, advice_shown, advice_followed, duration_ms, answers, answers_ms, \
     finished_ms, completion_code, pauses, paused_ms, pilot, started_ms, ended_ms";

pub(super) type Param<'a> = &'a (dyn ToSql + Sync);

pub(super) fn u32_of(v: i32) -> u32 {
    v.max(0) as u32
}

pub(super) fn condition(s: &str) -> Result<Condition, StoreError> {
    s.parse().map_err(|e: kitchen::UnknownCondition| StoreError::Corrupt(e.to_string()))
}

pub(super) fn session_row(r: &Row) -> Result<SessionRow, StoreError> {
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

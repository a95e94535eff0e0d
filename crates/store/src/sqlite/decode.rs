//! Reading SQLite rows back into the study's records (the column list and
//! its decoding in one place).

use kitchen::Condition;
use study::rows::{Progress, SessionRow};

/// A stored condition's name as a condition.
pub(super) fn condition(s: String) -> rusqlite::Result<Condition> {
    s.parse().map_err(|e: kitchen::UnknownCondition| {
        rusqlite::Error::FromSqlConversionFailure(0, rusqlite::types::Type::Text, Box::new(e))
    })
}

/// The columns of a session row, in [`session_row`]'s order.
pub(super) const SESSION_COLUMNS: &str = "id, session, study, participant_id, platform_study_id, platform_session_id, condition, seed, \
     scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, stored, ended, steps, violations, \
     collisions, human_burgers, robot_burgers, advice_shown, advice_followed, duration_ms, answers, answers_ms, \
     finished_ms, completion_code, pauses, paused_ms, pilot, started_ms, ended_ms";

/// A session row from its columns.
pub(super) fn session_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<SessionRow> {
    Ok(SessionRow {
        id: r.get(0)?,
        session: r.get(1)?,
        study: r.get(2)?,
        participant_id: r.get(3)?,
        platform_study_id: r.get(4)?,
        platform_session_id: r.get(5)?,
        condition: condition(r.get(6)?)?,
        seed: r.get::<_, i64>(7)? as u64,
        scenario: r.get(8)?,
        tables_hash: r.get(9)?,
        duration_s: r.get(10)?,
        user_agent: r.get(11)?,
        created_ms: r.get(12)?,
        last_seen_ms: r.get(13)?,
        stored: r.get(14)?,
        ended: r.get(15)?,
        progress: Progress {
            steps: r.get(16)?,
            violations: r.get(17)?,
            collisions: r.get(18)?,
            human_burgers: r.get(19)?,
            robot_burgers: r.get(20)?,
            advice_shown: r.get(21)?,
            advice_followed: r.get(22)?,
            duration_ms: r.get(23)?,
            pauses: r.get(28)?,
            paused_ms: r.get(29)?,
        },
        answers: r.get(24)?,
        answers_ms: r.get(25)?,
        finished_ms: r.get(26)?,
        completion_code: r.get(27)?,
        pilot: r.get(30)?,
        started_ms: r.get(31)?,
        ended_ms: r.get(32)?,
    })
}

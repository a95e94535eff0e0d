//! The stored records' columns, written once for both backends: the column
//! lists every query selects, and the decoding of a row into a
//! [`SessionRow`] or a [`RoomRow`] over [`Cells`], which each backend
//! implements for its own row type (with its own error, so SQLite's decoding
//! still fits `query_map`).

use kitchen::Condition;
use study::outcome::Outcome;
use study::rows::{CheckRecord, Progress, RoomRow, SessionRow, SoundCheck};

/// The columns of a session row, in [`session_row`]'s order.
pub(crate) const SESSION_COLUMNS: &str = "id, session, study, participant_id, platform_study_id, platform_session_id, condition, seed, \
     scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, stored, ended, steps, violations, \
     collisions, human_burgers, robot_burgers, advice_shown, advice_followed, duration_ms, answers, answers_ms, \
     finished_ms, completion_code, pauses, paused_ms, pilot, started_ms, ended_ms, outcome, outcome_ms, \
     check_tries, check_passed, check_first_right, check_answers, language, sound_tries, sound_heard, sound_tries_json";

/// The columns of a room row (without its seats), in [`room_head`]'s order.
pub(crate) const ROOM_COLUMNS: &str =
    "id, room, study, condition, seed, humans, pilot, created_ms, started_ms, ended_ms, stored, failed, tables_hash";

/// One row of a query, read by column index with the column's stored type.
pub(crate) trait Cells {
    /// What a cell that cannot be read gives.
    type Error;
    /// A `BIGINT`.
    fn int(&self, i: usize) -> Result<i64, Self::Error>;
    /// A `BIGINT` or `NULL`.
    fn opt_int(&self, i: usize) -> Result<Option<i64>, Self::Error>;
    /// An `INTEGER` count.
    fn count(&self, i: usize) -> Result<u32, Self::Error>;
    /// A `DOUBLE PRECISION` / `REAL`.
    fn float(&self, i: usize) -> Result<f64, Self::Error>;
    /// A `DOUBLE PRECISION` / `REAL` or `NULL`.
    fn opt_float(&self, i: usize) -> Result<Option<f64>, Self::Error>;
    /// A boolean.
    fn flag(&self, i: usize) -> Result<bool, Self::Error>;
    /// A text.
    fn text(&self, i: usize) -> Result<String, Self::Error>;
    /// A text or `NULL`.
    fn opt_text(&self, i: usize) -> Result<Option<String>, Self::Error>;
    /// A condition's stored name.
    fn condition(&self, i: usize) -> Result<Condition, Self::Error>;
    /// A boolean or `NULL`.
    fn opt_flag(&self, i: usize) -> Result<Option<bool>, Self::Error>;
    /// An outcome's stored name or `NULL`.
    fn opt_outcome(&self, i: usize) -> Result<Option<Outcome>, Self::Error>;
}

/// A session row from the columns of [`SESSION_COLUMNS`].
pub(crate) fn session_row<C: Cells>(r: &C) -> Result<SessionRow, C::Error> {
    Ok(SessionRow {
        id: r.int(0)?,
        session: r.text(1)?,
        study: r.text(2)?,
        participant_id: r.text(3)?,
        platform_study_id: r.opt_text(4)?,
        platform_session_id: r.opt_text(5)?,
        condition: r.condition(6)?,
        seed: r.int(7)? as u64,
        scenario: r.text(8)?,
        tables_hash: r.text(9)?,
        duration_s: r.count(10)?,
        user_agent: r.text(11)?,
        created_ms: r.int(12)?,
        last_seen_ms: r.int(13)?,
        stored: r.count(14)?,
        ended: r.flag(15)?,
        progress: Progress {
            steps: r.count(16)?,
            violations: r.count(17)?,
            collisions: r.count(18)?,
            human_burgers: r.count(19)?,
            robot_burgers: r.count(20)?,
            advice_shown: r.count(21)?,
            advice_followed: r.count(22)?,
            duration_ms: r.opt_float(23)?,
            pauses: r.count(28)?,
            paused_ms: r.float(29)?,
        },
        answers: r.opt_text(24)?,
        answers_ms: r.opt_int(25)?,
        finished_ms: r.opt_int(26)?,
        completion_code: r.opt_text(27)?,
        pilot: r.flag(30)?,
        started_ms: r.opt_int(31)?,
        ended_ms: r.opt_int(32)?,
        outcome: r.opt_outcome(33)?,
        outcome_ms: r.opt_int(34)?,
        check: match r.opt_text(38)? {
            None => None,
            Some(answers) => {
                Some(CheckRecord { tries: r.count(35)?, passed: r.opt_flag(36)?, first_right: r.count(37)?, answers })
            }
        },
        // NULL (before schema 7) and a code this build does not know read as English.
        language: r.opt_text(39)?.and_then(|c| c.parse().ok()).unwrap_or_default(),
        // NULL: no try yet (and every session stored before schema 10).
        sound: match r.opt_text(42)? {
            None => None,
            Some(tries_json) => Some(SoundCheck { tries: r.count(40)?, heard: r.opt_flag(41)?, tries_json }),
        },
    })
}

/// A room row from the columns of [`ROOM_COLUMNS`], its seats still to read.
pub(crate) fn room_head<C: Cells>(r: &C) -> Result<RoomRow, C::Error> {
    Ok(RoomRow {
        id: r.int(0)?,
        room: r.text(1)?,
        study: r.text(2)?,
        condition: r.condition(3)?,
        seed: r.int(4)? as u64,
        humans: r.count(5)?,
        pilot: r.flag(6)?,
        created_ms: r.int(7)?,
        started_ms: r.opt_int(8)?,
        ended_ms: r.opt_int(9)?,
        stored: r.count(10)?,
        seats: Vec::new(),
        failed: r.opt_text(11)?,
        tables_hash: r.opt_text(12)?,
    })
}

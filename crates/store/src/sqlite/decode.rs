//! Reading SQLite rows back into the study's records: [`Cells`] for
//! SQLite's rows (the columns and their decoding are `crate::columns`).

use kitchen::Condition;
use rusqlite::{Connection, OptionalExtension, Row};
use study::rows::{RoomRow, SessionRow};

use crate::columns::{self, Cells, SESSION_COLUMNS};

/// A stored condition's name as a condition.
pub(super) fn condition(s: String) -> rusqlite::Result<Condition> {
    s.parse().map_err(|e: kitchen::UnknownCondition| {
        rusqlite::Error::FromSqlConversionFailure(0, rusqlite::types::Type::Text, Box::new(e))
    })
}

impl Cells for Row<'_> {
    type Error = rusqlite::Error;
    fn int(&self, i: usize) -> rusqlite::Result<i64> {
        self.get(i)
    }
    fn opt_int(&self, i: usize) -> rusqlite::Result<Option<i64>> {
        self.get(i)
    }
    fn count(&self, i: usize) -> rusqlite::Result<u32> {
        self.get(i)
    }
    fn float(&self, i: usize) -> rusqlite::Result<f64> {
        self.get(i)
    }
    fn opt_float(&self, i: usize) -> rusqlite::Result<Option<f64>> {
        self.get(i)
    }
    fn flag(&self, i: usize) -> rusqlite::Result<bool> {
        self.get(i)
    }
    fn text(&self, i: usize) -> rusqlite::Result<String> {
        self.get(i)
    }
    fn opt_text(&self, i: usize) -> rusqlite::Result<Option<String>> {
        self.get(i)
    }
    fn condition(&self, i: usize) -> rusqlite::Result<Condition> {
        condition(self.get(i)?)
    }
    fn opt_flag(&self, i: usize) -> rusqlite::Result<Option<bool>> {
        self.get(i)
    }
    fn opt_outcome(&self, i: usize) -> rusqlite::Result<Option<study::outcome::Outcome>> {
        let Some(s) = self.get::<_, Option<String>>(i)? else { return Ok(None) };
        s.parse().map(Some).map_err(|e: String| {
            rusqlite::Error::FromSqlConversionFailure(
                i,
                rusqlite::types::Type::Text,
                Box::new(std::io::Error::other(e)),
            )
        })
    }
}

/// A session row from the columns of `SESSION_COLUMNS` (for `query_map`).
pub(super) fn session_row(r: &Row<'_>) -> rusqlite::Result<SessionRow> {
    columns::session_row(r)
}

/// A room row without its seats from the columns of `ROOM_COLUMNS` (for `query_map`).
pub(super) fn room_head(r: &Row<'_>) -> rusqlite::Result<RoomRow> {
    columns::room_head(r)
}

/// The session of key `session`, if stored.
pub(super) fn get_session(conn: &Connection, session: &str) -> rusqlite::Result<Option<SessionRow>> {
    conn.prepare_cached(&format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE session = ?1"))?
        .query_row([session], session_row)
        .optional()
}

//! PostgreSQL rows into the store's records: [`Cells`] for PostgreSQL's
//! rows (the columns and their decoding are `crate::columns`), and the
//! parameter type of the writer's statements.

use kitchen::Condition;
use tokio_postgres::Row;
use tokio_postgres::types::ToSql;

use crate::columns::Cells;
use crate::error::StoreError;

pub(super) use crate::columns::{room_head, session_row};

pub(super) type Param<'a> = &'a (dyn ToSql + Sync);

/// A stored `INTEGER` count (never negative when this build wrote it).
pub(super) fn u32_of(v: i32) -> u32 {
    v.max(0) as u32
}

pub(super) fn condition(s: &str) -> Result<Condition, StoreError> {
    s.parse().map_err(|e: kitchen::UnknownCondition| StoreError::Corrupt(e.to_string()))
}

impl Cells for Row {
    type Error = StoreError;
    fn int(&self, i: usize) -> Result<i64, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn opt_int(&self, i: usize) -> Result<Option<i64>, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn count(&self, i: usize) -> Result<u32, StoreError> {
        Ok(u32_of(self.try_get(i)?))
    }
    fn float(&self, i: usize) -> Result<f64, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn opt_float(&self, i: usize) -> Result<Option<f64>, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn flag(&self, i: usize) -> Result<bool, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn text(&self, i: usize) -> Result<String, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn opt_text(&self, i: usize) -> Result<Option<String>, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn condition(&self, i: usize) -> Result<Condition, StoreError> {
        condition(self.try_get(i)?)
    }
    fn opt_flag(&self, i: usize) -> Result<Option<bool>, StoreError> {
        Ok(self.try_get(i)?)
    }
    fn opt_outcome(&self, i: usize) -> Result<Option<study::outcome::Outcome>, StoreError> {
        let s: Option<String> = self.try_get(i)?;
        s.map(|s| s.parse().map_err(StoreError::Corrupt)).transpose()
    }
}

//! The SQL of a study's scenario versions on SQLite: recording one (the
//! writer's job) and reading them back.

use rusqlite::{Connection, OptionalExtension, Row, params};

use crate::error::StoreError;
use crate::jobs::RecordVersion;
use study::rows::{ScenarioVersion, VersionOrigin};

const COLUMNS: &str = "study, tables_hash, number, scenario, scenario_toml, origin, recorded_ms, current_ms";

fn version_row(r: &Row<'_>) -> rusqlite::Result<ScenarioVersion> {
    let origin: String = r.get(5)?;
    Ok(ScenarioVersion {
        study: r.get(0)?,
        tables_hash: r.get(1)?,
        number: r.get(2)?,
        scenario: r.get(3)?,
        scenario_toml: r.get(4)?,
        origin: VersionOrigin::parse(&origin).ok_or_else(|| {
            rusqlite::Error::FromSqlConversionFailure(
                5,
                rusqlite::types::Type::Text,
                format!("origin `{origin}`").into(),
            )
        })?,
        recorded_ms: r.get(6)?,
        current_ms: r.get(7)?,
    })
}

/// Insert the version if its hash is new to the study (numbered next);
/// with `make_current`, move a known one's `current_ms` up. The row after.
pub(super) fn record(conn: &Connection, r: &RecordVersion) -> Result<ScenarioVersion, StoreError> {
    let v = &r.version;
    let known = conn
        .prepare_cached(&format!("SELECT {COLUMNS} FROM scenario_versions WHERE study = ?1 AND tables_hash = ?2"))?
        .query_row([&v.study, &v.tables_hash], version_row)
        .optional()?;
    match known {
        Some(k) if r.make_current && v.current_ms > k.current_ms => {
            conn.prepare_cached("UPDATE scenario_versions SET current_ms = ?3 WHERE study = ?1 AND tables_hash = ?2")?
                .execute(params![v.study, v.tables_hash, v.current_ms])?;
            Ok(ScenarioVersion { current_ms: v.current_ms, ..k })
        }
        Some(k) => Ok(k),
        None => {
            let number: u32 = conn
                .prepare_cached("SELECT COALESCE(MAX(number), 0) + 1 FROM scenario_versions WHERE study = ?1")?
                .query_row([&v.study], |r| r.get(0))?;
            let stored = ScenarioVersion { number, ..v.clone() };
            import(conn, &stored)?;
            Ok(stored)
        }
    }
}

/// A study's versions by number, or every study's (by study, then number).
pub(super) fn list(conn: &Connection, study: Option<&str>) -> Result<Vec<ScenarioVersion>, StoreError> {
    let rows = match study {
        Some(s) => conn
            .prepare_cached(&format!("SELECT {COLUMNS} FROM scenario_versions WHERE study = ?1 ORDER BY number"))?
            .query_map([s], version_row)?
            .collect::<Result<Vec<_>, _>>()?,
        None => conn
            .prepare_cached(&format!("SELECT {COLUMNS} FROM scenario_versions ORDER BY study, number"))?
            .query_map([], version_row)?
            .collect::<Result<Vec<_>, _>>()?,
    };
    Ok(rows)
}

/// Insert a version as it is, number and times kept (a new SQLite copy of a store).
pub(crate) fn import(conn: &Connection, v: &ScenarioVersion) -> Result<(), StoreError> {
    conn.prepare_cached(&format!("INSERT INTO scenario_versions ({COLUMNS}) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)"))?
        .execute(params![
            v.study,
            v.tables_hash,
            v.number,
            v.scenario,
            v.scenario_toml,
            v.origin.name(),
            v.recorded_ms,
            v.current_ms
        ])?;
    Ok(())
}

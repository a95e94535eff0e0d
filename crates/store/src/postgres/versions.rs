//! The SQL of a study's scenario versions on PostgreSQL: the same records
//! and rules as SQLite's. A new version is numbered under the study's
//! advisory lock (`versions:` and the study id), so two instances that
//! publish at once give their versions different numbers.

use tokio_postgres::{GenericClient, Row};

use super::decode::u32_of;
use super::schema::study_lock;
use crate::error::StoreError;
use crate::jobs::RecordVersion;
use study::rows::{ScenarioVersion, VersionOrigin};

const COLUMNS: &str = "study, tables_hash, number, scenario, scenario_toml, origin, recorded_ms, current_ms";

fn version_row(r: &Row) -> Result<ScenarioVersion, StoreError> {
    let origin: String = r.try_get(5)?;
    Ok(ScenarioVersion {
        study: r.try_get(0)?,
        tables_hash: r.try_get(1)?,
        number: u32_of(r.try_get(2)?),
        scenario: r.try_get(3)?,
        scenario_toml: r.try_get(4)?,
        origin: VersionOrigin::parse(&origin)
            .ok_or_else(|| StoreError::Corrupt(format!("a scenario version's origin is `{origin}`")))?,
        recorded_ms: r.try_get(6)?,
        current_ms: r.try_get(7)?,
    })
}

/// Insert the version if its hash is new to the study (numbered next);
/// with `make_current`, move a known one's `current_ms` up. The row after.
pub(super) async fn record(c: &impl GenericClient, r: &RecordVersion) -> Result<ScenarioVersion, StoreError> {
    let v = &r.version;
    c.execute("SELECT pg_advisory_xact_lock($1)", &[&study_lock(&format!("versions:{}", v.study))]).await?;
    let sql = format!("SELECT {COLUMNS} FROM scenario_versions WHERE study = $1 AND tables_hash = $2");
    let known = c.query_opt(&sql, &[&v.study, &v.tables_hash]).await?.map(|r| version_row(&r)).transpose()?;
    match known {
        Some(k) if r.make_current && v.current_ms > k.current_ms => {
            c.execute(
                "UPDATE scenario_versions SET current_ms = $3 WHERE study = $1 AND tables_hash = $2",
                &[&v.study, &v.tables_hash, &v.current_ms],
            )
            .await?;
            Ok(ScenarioVersion { current_ms: v.current_ms, ..k })
        }
        Some(k) => Ok(k),
        None => {
            let number: i32 = c
                .query_one(
                    "SELECT (COALESCE(MAX(number), 0) + 1)::INTEGER FROM scenario_versions WHERE study = $1",
                    &[&v.study],
                )
                .await?
                .try_get(0)?;
            c.execute(
                &format!("INSERT INTO scenario_versions ({COLUMNS}) VALUES ($1, $2, $3, $4, $5, $6, $7, $8)"),
                &[
                    &v.study,
                    &v.tables_hash,
                    &number,
                    &v.scenario,
                    &v.scenario_toml,
                    &v.origin.name(),
                    &v.recorded_ms,
                    &v.current_ms,
                ],
            )
            .await?;
            Ok(ScenarioVersion { number: u32_of(number), ..v.clone() })
        }
    }
}

/// A study's versions by number, or every study's (by study, then number).
pub(super) async fn list(c: &impl GenericClient, study: Option<&str>) -> Result<Vec<ScenarioVersion>, StoreError> {
    let rows = match study {
        Some(s) => {
            let sql = format!("SELECT {COLUMNS} FROM scenario_versions WHERE study = $1 ORDER BY number");
            c.query(&sql, &[&s]).await?
        }
        None => c.query(&format!("SELECT {COLUMNS} FROM scenario_versions ORDER BY study, number"), &[]).await?,
    };
    rows.iter().map(version_row).collect()
}

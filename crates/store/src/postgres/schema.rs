//! Connecting, the numbered migrations (applied once under an advisory
//! lock, however many instances start together), and scratch databases for
//! tests and measurements.

use tokio_postgres::{Client, NoTls};

use crate::error::StoreError;

/// The numbered migrations, applied in order; `adviser_schema.version` is
/// the number applied. Version N is the same schema as SQLite's version N.
const MIGRATIONS: [&str; crate::database::SCHEMA_VERSION] = [
    include_str!("../../migrations/postgres/0001_init.sql"),
    include_str!("../../migrations/postgres/0002_pauses.sql"),
    include_str!("../../migrations/postgres/0003_pilot.sql"),
    include_str!("../../migrations/postgres/0004_stage_times.sql"),
    include_str!("../../migrations/postgres/0005_rooms.sql"),
    include_str!("../../migrations/postgres/0006_outcomes.sql"),
    include_str!("../../migrations/postgres/0007_languages.sql"),
    include_str!("../../migrations/postgres/0008_shared_rooms.sql"),
    include_str!("../../migrations/postgres/0009_scenario_versions.sql"),
    include_str!("../../migrations/postgres/0010_sound_check.sql"),
];

/// A per-study advisory lock key: the first 8 bytes of the study id's SHA-256.
pub(super) fn study_lock(study: &str) -> i64 {
    use sha2::Digest;
    let d = sha2::Sha256::digest(study.as_bytes());
    i64::from_le_bytes(d[..8].try_into().expect("8 bytes"))
}

/// The advisory lock key that serialises migrations (any constant; "adviser" in ASCII).
const MIGRATION_LOCK: i64 = 0x61_6476_6973_6572;

pub(super) async fn connect(config: &tokio_postgres::Config) -> Result<Client, StoreError> {
    let (client, conn) = config.connect(NoTls).await?;
    tokio::spawn(async move {
        if let Err(e) = conn.await {
            tracing::warn!("postgres connection: {e}");
        }
    });
    Ok(client)
}

pub(super) async fn migrate(client: &mut Client) -> Result<(), StoreError> {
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

/// The schema version of the database `config` points to (0 without
/// adviser's tables), and this build's.
pub(super) async fn version(config: &tokio_postgres::Config) -> Result<(usize, usize), StoreError> {
    let client = connect(config).await?;
    let exists: bool = client
        .query_one("SELECT EXISTS (SELECT 1 FROM information_schema.tables WHERE table_name = 'adviser_schema')", &[])
        .await?
        .try_get(0)?;
    let v: i32 = if exists {
        client.query_opt("SELECT version FROM adviser_schema", &[]).await?.map_or(Ok(0), |r| r.try_get(0))?
    } else {
        0
    };
    Ok((v.max(0) as usize, MIGRATIONS.len()))
}

/// A new, empty database named `<prefix>_<random>` on the server that
/// `base` (a `postgres://` URL) points to; its URL. For tests and load
/// measurements, which each want a study database of their own (the
/// `testing` feature).
#[cfg(feature = "testing")]
pub async fn scratch_database(base: &str, prefix: &str) -> Result<String, StoreError> {
    let config: tokio_postgres::Config =
        base.parse().map_err(|e| StoreError::Address(format!("`{}`: {e}", crate::database::redact(base))))?;
    let client = connect(&config).await?;
    let name = format!("{prefix}_{}", study::ids::random_hex(6));
    if !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
        return Err(StoreError::Address(format!("`{prefix}`: a database name prefix is letters, digits and _")));
    }
    client.batch_execute(&format!("CREATE DATABASE {name}")).await?;
    let (scheme, rest) = base
        .split_once("://")
        .ok_or_else(|| StoreError::Address(format!("`{}`: not a postgres:// URL", crate::database::redact(base))))?;
    let (authority, query) = match rest.split_once('/') {
        Some((a, path)) => (a, path.split_once('?').map(|(_, q)| q)),
        None => (rest.split_once('?').map_or(rest, |(a, _)| a), rest.split_once('?').map(|(_, q)| q)),
    };
    Ok(match query {
        Some(q) => format!("{scheme}://{authority}/{name}?{q}"),
        None => format!("{scheme}://{authority}/{name}"),
    })
}

//! Where the study's data is stored: an SQLite file or a PostgreSQL address.

use std::path::PathBuf;

use super::error::StoreError;

/// The schema version of a database this build writes (SQLite's
/// `PRAGMA user_version`, PostgreSQL's `adviser_schema.version`); a database
/// of an earlier version is migrated at start, a later one refused.
pub const SCHEMA_VERSION: usize = 10;

/// Where the study's data is stored.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Database {
    /// An SQLite file.
    Sqlite(PathBuf),
    /// A PostgreSQL database (`postgres://USER@HOST:PORT/DB`, or the
    /// key-value form `host=... dbname=...`).
    Postgres(String),
}

impl Database {
    /// `postgres://...` or `postgresql://...` is PostgreSQL; `sqlite:PATH` or
    /// a path ending in `.sqlite` is an SQLite file. Anything else is an
    /// error naming both forms.
    pub fn parse(s: &str) -> Result<Database, StoreError> {
        let s = s.trim();
        if s.starts_with("postgres://") || s.starts_with("postgresql://") {
            s.parse::<tokio_postgres::Config>()
                .map_err(|e| StoreError::Address(format!("`{}`: not a PostgreSQL address: {e}", redact(s))))?;
            return Ok(Database::Postgres(s.to_string()));
        }
        if let Some(path) = s.strip_prefix("sqlite:") {
            return Ok(Database::Sqlite(PathBuf::from(path)));
        }
        if s.ends_with(".sqlite") || s.ends_with(".db") {
            return Ok(Database::Sqlite(PathBuf::from(s)));
        }
        Err(StoreError::Address(format!(
            "`{}`: expected postgres://USER@HOST:PORT/DATABASE, or an SQLite file (sqlite:PATH or a path ending in .sqlite)",
            redact(s)
        )))
    }

    /// For messages: the address without its password.
    pub fn describe(&self) -> String {
        match self {
            Database::Sqlite(p) => p.display().to_string(),
            Database::Postgres(url) => redact(url),
        }
    }
}

/// A PostgreSQL URL with its password (if any) replaced by `***`.
pub fn redact(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    let (auth, host) = match rest.rsplit_once('@') {
        Some((a, h)) => (a, h),
        None => return url.to_string(),
    };
    match auth.split_once(':') {
        Some((user, _)) => format!("{scheme}://{user}:***@{host}"),
        None => url.to_string(),
    }
}

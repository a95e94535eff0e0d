//! Why storage failed, and whether the request may be sent again.

/// A storage failure (logged by the server and answered 500).
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// SQLite said no.
    #[error("sqlite: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// PostgreSQL said no, or the connection failed.
    #[error("postgres: {0}")]
    Postgres(#[from] tokio_postgres::Error),
    /// No connection to PostgreSQL (the message says why).
    #[error("{0}")]
    Pool(String),
    /// A database address that cannot be used.
    #[error("{0}")]
    Address(String),
    /// The writer is gone.
    #[error("the storage writer has stopped")]
    WriterGone,
    /// A file operation failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The database is from a newer version of adviser.
    #[error("the database has schema version {0}; this build knows up to {1}")]
    TooNew(i64, usize),
    /// A stored value this build cannot read.
    #[error("a stored value cannot be read: {0}")]
    Corrupt(String),
}

impl StoreError {
    /// The database could not be reached (a connection failed or is
    /// closed), as opposed to a statement the database refused: the request
    /// may be sent again.
    pub fn unavailable(&self) -> bool {
        match self {
            StoreError::Pool(_) | StoreError::WriterGone => true,
            StoreError::Postgres(e) => {
                e.is_closed()
                    || e.as_db_error().is_none_or(|d| {
                        // admin_shutdown, crash_shutdown, cannot_connect_now
                        matches!(d.code().code(), "57P01" | "57P02" | "57P03")
                    })
            }
            _ => false,
        }
    }
}

impl From<deadpool_postgres::PoolError> for StoreError {
    fn from(e: deadpool_postgres::PoolError) -> StoreError {
        match e {
            deadpool_postgres::PoolError::Backend(e) => StoreError::Postgres(e),
            other => StoreError::Pool(format!("postgres pool: {other}")),
        }
    }
}

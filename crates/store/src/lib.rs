//! Durable storage, behind one narrow interface (`Store`) with two backends:
//! embedded SQLite (the default: one file in the data folder) and
//! PostgreSQL (`--database postgres://...`, for several server instances on
//! one database). Both apply numbered migrations (version N is the same
//! schema on both), commit many requests' records in one transaction
//! (group commit) and acknowledge a request only after that transaction
//! has committed with full durability.
//!
//! Nothing outside this crate sees SQL; the rules of what may be stored
//! (assignment, where an append may start) are the same functions for both
//! backends (`study::rows`). It knows nothing of HTTP: the study server
//! (`server`) and `adviser migrate` use it through [`Store`].
//!
//! ```no_run
//! # async fn run() -> Result<(), store::StoreError> {
//! let db = store::Database::parse("study-data/live/study.sqlite")?;
//! let store = store::Store::open(&db, store::Durability::Full).await?;
//! println!("{} sessions of study `burger` per condition: {:?}", store.backend(), store.counts("burger", 0).await?);
//! # Ok(()) }
//! ```

mod columns;
mod copy;
mod database;
mod driver;
mod error;
mod handle;
mod jobs;
mod postgres;
mod sqlite;
mod status;

pub use self::copy::{CopyReport, copy_store};
pub use self::database::{Database, SCHEMA_VERSION, redact};
pub use self::error::StoreError;
pub use self::handle::{Snapshot, Store};
#[cfg(feature = "testing")]
pub use self::postgres::scratch_database;
pub use self::postgres::{Listener, Notifier, PgStore};
pub use self::sqlite::SqliteStore;
pub use study::rows::{
    Append, Appended, CheckRecord, Claim, ConditionCounts, Created, DeclineRow, Durability, LineRef, LobbyEntry,
    NewRoom, NewSession, Progress, RoomAppend, RoomCreated, RoomRow, ScenarioVersion, SeatRow, SessionFilter,
    SessionRow, SessionStatus, SoundCheck, StageTimes, VersionOrigin,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn database_addresses_parse_or_say_what_is_expected() {
        assert_eq!(
            Database::parse("postgres://adviser@127.0.0.1:5432/study").unwrap(),
            Database::Postgres("postgres://adviser@127.0.0.1:5432/study".into())
        );
        assert_eq!(Database::parse("sqlite:x/y.db").unwrap(), Database::Sqlite("x/y.db".into()));
        assert_eq!(Database::parse("data/study.sqlite").unwrap(), Database::Sqlite("data/study.sqlite".into()));
        let e = Database::parse("mysql://root:hunter2@h/db").unwrap_err().to_string();
        assert!(e.contains("expected postgres://"), "{e}");
        assert!(!e.contains("hunter2"), "the password is not repeated: {e}");
        let e = Database::parse("postgres://a:pw@h:notaport/db").unwrap_err().to_string();
        assert!(e.contains("not a PostgreSQL address") && !e.contains("pw@"), "{e}");
    }

    #[test]
    fn passwords_are_redacted() {
        assert_eq!(redact("postgres://u:secret@h:5432/d"), "postgres://u:***@h:5432/d");
        assert_eq!(redact("postgres://u@h/d"), "postgres://u@h/d");
        assert_eq!(redact("postgres://h/d"), "postgres://h/d");
    }
}

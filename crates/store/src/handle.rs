//! The storage handle: one narrow interface over both backends, and a
//! consistent read-only snapshot for exports.

use std::path::Path;

use kitchen::Condition;
use study::outcome::Outcome;
use study::rows::{
    Append, Appended, CheckRecord, ConditionCounts, Created, DeclineRow, Durability, LineRef, NewRoom, NewSession,
    RoomAppend, RoomCreated, RoomRow, ScenarioVersion, SessionFilter, SessionRow, SoundCheck, StageTimes,
};

use super::database::Database;
use super::error::StoreError;
use super::postgres::{self, PgStore};
use super::sqlite::{self, SqliteStore};

/// The storage handle (cheap to clone).
#[derive(Clone)]
pub enum Store {
    /// Embedded SQLite.
    Sqlite(SqliteStore),
    /// PostgreSQL.
    Postgres(PgStore),
}

/// A consistent read-only view of the database, for streaming exports.
pub enum Snapshot<'a> {
    /// A read transaction on an SQLite connection.
    Sqlite(sqlite::SqliteSnap<'a>),
    /// A read-only repeatable-read transaction on PostgreSQL.
    Postgres(postgres::PgSnap<'a>),
}

macro_rules! both {
    ($self:expr, $s:ident => $e:expr) => {
        match $self {
            Store::Sqlite($s) => $e,
            Store::Postgres($s) => $e,
        }
    };
}

macro_rules! via_writer {
    ($self:expr, $m:ident($($a:expr),*)) => {
        match $self {
            Store::Sqlite(s) => s.writer.$m($($a),*).await,
            Store::Postgres(p) => p.writer.$m($($a),*).await,
        }
    };
}

impl Snapshot<'_> {
    /// Call `each` for every session of a study in creation order (streaming; no list in memory).
    pub fn for_each_session(&self, study: &str, each: impl FnMut(SessionRow) -> bool) -> Result<(), StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.for_each_session(study, each),
            Snapshot::Postgres(s) => s.for_each_session(study, each),
        }
    }

    /// Call `each` for every line of a study's logs, sessions in creation order, lines in order.
    pub fn for_each_line(&self, study: &str, each: impl FnMut(LineRef<'_>) -> bool) -> Result<(), StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.for_each_line(study, each),
            Snapshot::Postgres(s) => s.for_each_line(study, each),
        }
    }

    /// A study's declined consents, in the order they came.
    pub fn declines(&self, study: &str) -> Result<Vec<DeclineRow>, StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.declines(study),
            Snapshot::Postgres(s) => s.declines(study),
        }
    }

    /// Every line of one session's log (by row id), in order.
    pub fn log_lines(&self, id: i64) -> Result<Vec<String>, StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.log_lines(id),
            Snapshot::Postgres(s) => s.log_lines(id),
        }
    }

    /// The ids of every study with sessions, in order.
    pub fn studies(&self) -> Result<Vec<String>, StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.studies(),
            Snapshot::Postgres(s) => s.studies(),
        }
    }

    /// Every room of a study in creation order, with its seats.
    pub fn rooms(&self, study: &str) -> Result<Vec<RoomRow>, StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.rooms(study),
            Snapshot::Postgres(s) => s.rooms(study),
        }
    }

    /// Every line of one room's log (by row id), in order.
    pub fn room_lines(&self, rid: i64) -> Result<Vec<String>, StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.room_lines(rid),
            Snapshot::Postgres(s) => s.room_lines(rid),
        }
    }

    /// Every metadata key and value, in key order.
    pub fn meta(&self) -> Result<Vec<(String, String)>, StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.meta(),
            Snapshot::Postgres(s) => s.meta(),
        }
    }

    /// Every study's scenario versions, by study and number.
    pub fn scenario_versions(&self) -> Result<Vec<ScenarioVersion>, StoreError> {
        match self {
            Snapshot::Sqlite(s) => s.scenario_versions(None),
            Snapshot::Postgres(s) => s.scenario_versions(),
        }
    }
}

impl Store {
    /// Open (creating and migrating) the database and start its writer.
    pub async fn open(db: &Database, sync: Durability) -> Result<Store, StoreError> {
        Ok(match db {
            Database::Sqlite(path) => Store::Sqlite(SqliteStore::open(path, sync)?),
            Database::Postgres(url) => Store::Postgres(PgStore::open(url, sync).await?),
        })
    }

    /// Where the data is, for messages (no password).
    pub fn describe(&self) -> String {
        match self {
            Store::Sqlite(s) => s.path().display().to_string(),
            Store::Postgres(p) => p.describe().to_string(),
        }
    }

    /// The SQLite file, if this is the SQLite backend.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Store::Sqlite(s) => Some(s.path()),
            Store::Postgres(_) => None,
        }
    }

    /// Other server instances may write to this database: what an instance
    /// holds in memory is only a cache, checked against the stored row.
    pub fn shared(&self) -> bool {
        matches!(self, Store::Postgres(_))
    }

    /// The PostgreSQL store, where several instances share the database:
    /// its lobby, rooms' leases and the channel between instances.
    pub fn coordination(&self) -> Option<&PgStore> {
        match self {
            Store::Sqlite(_) => None,
            Store::Postgres(p) => Some(p),
        }
    }

    /// Open `db` to read and check it without changing it (`adviser
    /// verify`): an SQLite file is checked by SQLite and copied into
    /// `scratch` through SQLite's backup (the copy is what is opened, at
    /// this build's schema); a PostgreSQL database must be at this build's
    /// schema version (it is not migrated).
    pub async fn open_to_verify(db: &Database, scratch: &Path) -> Result<Store, StoreError> {
        match db {
            Database::Sqlite(path) => {
                if !path.is_file() {
                    return Err(StoreError::Io(std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        format!("{} is not a file", path.display()),
                    )));
                }
                let copy = sqlite::readable_copy(path, scratch)?;
                Store::open(&Database::Sqlite(copy), Durability::Normal).await
            }
            Database::Postgres(url) => {
                let (v, ours) = PgStore::schema_version(url).await?;
                if v != ours {
                    return Err(StoreError::Corrupt(format!(
                        "the database is at schema version {v} and this build's is {ours}; verify does not change a \
                         database: start a server of this build on it first (or verify a restored copy)"
                    )));
                }
                Store::open(db, Durability::Normal).await
            }
        }
    }

    /// The backend's name (`sqlite`, `postgres`).
    pub fn backend(&self) -> &'static str {
        match self {
            Store::Sqlite(_) => "sqlite",
            Store::Postgres(_) => "postgres",
        }
    }

    /// Create a session for a participant, or find theirs. Balanced
    /// assignment is decided in the transaction that inserts it.
    pub async fn create_session(&self, n: NewSession) -> Result<Created, StoreError> {
        via_writer!(self, create_session(n))
    }

    /// Append checked lines, only if the session holds exactly `a.from`
    /// lines when the transaction runs.
    pub async fn append(&self, a: Append) -> Result<Appended, StoreError> {
        via_writer!(self, append(a))
    }

    /// Save answers (JSON); `false` if the session is gone or finished.
    pub async fn save_answers(&self, session: &str, json: String, now_ms: i64) -> Result<bool, StoreError> {
        via_writer!(self, save_answers(session, json, now_ms))
    }

    /// Mark finished with `code` (and `partner-lost` as its outcome when a
    /// partner left); `false` unless it was ended, answered and unfinished.
    pub async fn finish(
        &self,
        session: &str,
        code: &str,
        outcome: Option<Outcome>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        via_writer!(self, finish(session, code, outcome, now_ms))
    }

    /// Store a try of the comprehension check; a failed check
    /// (`record.passed == Some(false)`) ends the session as `failed-check`
    /// with `code`. `false` unless the session is there and open.
    pub async fn save_check(
        &self,
        session: &str,
        record: CheckRecord,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        via_writer!(self, save_check(session, record, code, now_ms))
    }

    /// Store a try of the sound check; a check whose tries ran out unheard
    /// (`record.heard == Some(false)`) ends the session as
    /// `cannot-take-part` with `code`. `false` unless the session is there
    /// and open.
    pub async fn save_sound(
        &self,
        session: &str,
        record: SoundCheck,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        via_writer!(self, save_sound(session, record, code, now_ms))
    }

    /// End an open session unfinished as `outcome` (timed out) with `code`;
    /// `false` unless the session is there and open.
    pub async fn end_as(
        &self,
        session: &str,
        outcome: Outcome,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        via_writer!(self, end_as(session, outcome, code, now_ms))
    }

    /// Mark a room whose stored log does not replay as failed (`reason`)
    /// and end its participants' open sessions as `room-failed` with
    /// `code`; the sessions ended.
    pub async fn fail_room(
        &self,
        room: &str,
        reason: &str,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<u32, StoreError> {
        via_writer!(self, fail_room(room, reason, code, now_ms))
    }

    /// The sessions were seen now (waiting in a room's lobby): their idle
    /// time starts again. The sessions found.
    pub async fn touch(&self, sessions: Vec<String>, now_ms: i64) -> Result<u32, StoreError> {
        via_writer!(self, touch(sessions, now_ms))
    }

    /// Record a participant who declined consent; the row's id.
    pub async fn decline(&self, row: DeclineRow) -> Result<i64, StoreError> {
        via_writer!(self, decline(row))
    }

    /// A study's declined consents, in the order they came.
    pub async fn declines(&self, study: &str) -> Result<Vec<DeclineRow>, StoreError> {
        both!(self, s => s.declines(study).await)
    }

    /// Delete a session and everything of it; the number of lines removed, `None` if unknown.
    pub async fn delete(&self, session: &str) -> Result<Option<u32>, StoreError> {
        via_writer!(self, delete(session))
    }

    /// Delete every pilot session of `study` with its lines; returns their keys.
    pub async fn delete_pilot(&self, study: &str) -> Result<Vec<String>, StoreError> {
        via_writer!(self, delete_pilot(study))
    }

    /// Set a metadata value; with `replace` false only if the key is
    /// absent. `true`: it was written.
    pub async fn set_meta(&self, key: &str, value: &str, replace: bool) -> Result<bool, StoreError> {
        via_writer!(self, set_meta(key, value, replace))
    }

    /// A metadata value.
    pub async fn meta(&self, key: &str) -> Result<Option<String>, StoreError> {
        both!(self, s => s.meta(key).await)
    }

    /// Record a version of a study's scenario (its `number` is given by the
    /// store): a hash new to the study is added as its next version; with
    /// `make_current`, a known one becomes current again at its
    /// `current_ms`. The version as stored.
    pub async fn record_version(&self, v: ScenarioVersion, make_current: bool) -> Result<ScenarioVersion, StoreError> {
        via_writer!(self, record_version(v, make_current))
    }

    /// A study's scenario versions by number (the current one: the newest `current_ms`).
    pub async fn scenario_versions(&self, study: &str) -> Result<Vec<ScenarioVersion>, StoreError> {
        both!(self, s => s.scenario_versions(study).await)
    }

    /// Insert a session copied from another store with its lines (`false`:
    /// its key or participant is there already).
    pub async fn import(&self, row: SessionRow, lines: Vec<String>) -> Result<bool, StoreError> {
        via_writer!(self, import(row, lines))
    }

    /// Insert a stored room as it is, with its seats and log (`adviser
    /// migrate`; its sessions first); `false` if the room key is there already.
    pub async fn import_room(&self, row: RoomRow, lines: Vec<String>) -> Result<bool, StoreError> {
        via_writer!(self, import_room(row, lines))
    }

    /// Create a room of matched participants (`None` seats: simulated);
    /// its condition is balanced over the study's rooms in the transaction
    /// that inserts it.
    pub async fn create_room(&self, n: NewRoom) -> Result<RoomCreated, StoreError> {
        via_writer!(self, create_room(n))
    }

    /// Append rounds to a room's log, only if it holds exactly `a.from`
    /// lines when the transaction runs, with each seat's results.
    pub async fn append_room(&self, a: RoomAppend) -> Result<Appended, StoreError> {
        via_writer!(self, append_room(a))
    }

    /// One room by key.
    pub async fn room(&self, key: &str) -> Result<Option<RoomRow>, StoreError> {
        both!(self, s => s.room(key).await)
    }

    /// The room a session has a seat in.
    pub async fn room_of(&self, session: &str) -> Result<Option<RoomRow>, StoreError> {
        both!(self, s => s.room_of(session).await)
    }

    /// A study's rooms in creation order (only the unfinished with `open`).
    pub async fn rooms(&self, study: &str, open: bool) -> Result<Vec<RoomRow>, StoreError> {
        both!(self, s => s.rooms(study, open).await)
    }

    /// Every line of a room's log (by row id).
    pub async fn room_lines(&self, rid: i64) -> Result<Vec<String>, StoreError> {
        both!(self, s => s.room_lines(rid).await)
    }

    /// One session.
    pub async fn session(&self, session: &str) -> Result<Option<SessionRow>, StoreError> {
        both!(self, s => s.session(session).await)
    }

    /// Lines `from..to` of a session's log.
    pub async fn lines(&self, session: &str, from: u32, to: u32) -> Result<Vec<String>, StoreError> {
        both!(self, s => s.lines(session, from, to).await)
    }

    /// Counts per condition of a study (`abandoned_before_ms`: idle limit).
    pub async fn counts(
        &self,
        study: &str,
        abandoned_before_ms: i64,
    ) -> Result<Vec<(Condition, ConditionCounts)>, StoreError> {
        both!(self, s => s.counts(study, abandoned_before_ms).await)
    }

    /// Every non-pilot session's stage times, for the funnel.
    pub async fn stage_times(&self, study: &str) -> Result<Vec<StageTimes>, StoreError> {
        both!(self, s => s.stage_times(study).await)
    }

    /// One page of a study's sessions, newest first, with the number that
    /// match `filter` in all.
    pub async fn sessions_page(
        &self,
        study: &str,
        filter: SessionFilter,
    ) -> Result<(u32, Vec<SessionRow>), StoreError> {
        both!(self, s => s.sessions_page(study, filter).await)
    }

    /// Run `f` over one consistent snapshot of the database, on a blocking
    /// thread: exports stream from it.
    pub async fn snapshot<T: Send + 'static>(
        &self,
        f: impl FnOnce(&Snapshot<'_>) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        match self {
            Store::Sqlite(s) => s.snapshot(move |snap| f(&Snapshot::Sqlite(snap))).await,
            Store::Postgres(p) => p.snapshot(move |snap| f(&Snapshot::Postgres(snap))).await,
        }
    }
}

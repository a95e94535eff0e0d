//! The SQLite backend: embedded SQLite in WAL mode with `synchronous=FULL`,
//! numbered migrations, one writer thread that commits many requests'
//! records in one transaction (group commit), and a pool of read
//! connections. A request is acknowledged only after the transaction holding
//! its records has committed.

mod decode;
mod rooms;
mod versions;
mod writer;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use kitchen::Condition;
use rusqlite::{Connection, OptionalExtension, params};

use self::decode::{condition, get_session, session_row};
pub(crate) use self::rooms::import_room;
pub(crate) use self::versions::import as import_version;
use self::writer::run_writer;
pub(crate) use self::writer::{import, import_decline};
use super::error::StoreError;
use super::jobs::Writer;
use crate::columns::{Cells, SESSION_COLUMNS};
use study::rows::{
    ConditionCounts, DeclineRow, Durability, LineRef, RoomRow, ScenarioVersion, SessionFilter, SessionRow, StageTimes,
};

/// The numbered migrations, applied in order; `PRAGMA user_version` is the
/// number applied.
const MIGRATIONS: [&str; crate::database::SCHEMA_VERSION] = [
    include_str!("../../migrations/sqlite/0001_init.sql"),
    include_str!("../../migrations/sqlite/0002_pauses.sql"),
    include_str!("../../migrations/sqlite/0003_pilot.sql"),
    include_str!("../../migrations/sqlite/0004_stage_times.sql"),
    include_str!("../../migrations/sqlite/0005_rooms.sql"),
    include_str!("../../migrations/sqlite/0006_outcomes.sql"),
    include_str!("../../migrations/sqlite/0007_languages.sql"),
    include_str!("../../migrations/sqlite/0008_shared_rooms.sql"),
    include_str!("../../migrations/sqlite/0009_scenario_versions.sql"),
    include_str!("../../migrations/sqlite/0010_sound_check.sql"),
];

/// A consistent read-only view of the database, for streaming exports.
#[derive(Clone, Copy)]
pub struct SqliteSnap<'a>(&'a Connection);

impl SqliteSnap<'_> {
    /// Call `each` for every session of a study in creation order (streaming; no list in memory).
    pub fn for_each_session(&self, study: &str, mut each: impl FnMut(SessionRow) -> bool) -> Result<(), StoreError> {
        let mut stmt = self.0.prepare(&format!(
            "SELECT {SESSION_COLUMNS} FROM sessions WHERE study = ?1 ORDER BY created_ms, session"
        ))?;
        let mut rows = stmt.query([study])?;
        while let Some(r) = rows.next()? {
            if !each(session_row(r)?) {
                break;
            }
        }
        Ok(())
    }

    /// Call `each` for every line of a study's logs, sessions in creation order, lines in order.
    pub fn for_each_line(&self, study: &str, mut each: impl FnMut(LineRef<'_>) -> bool) -> Result<(), StoreError> {
        let mut stmt = self.0.prepare(
            "SELECT s.session, s.participant_id, s.condition, l.n, l.text, s.pilot FROM sessions s \
             JOIN lines l ON l.sid = s.id WHERE s.study = ?1 ORDER BY s.created_ms, s.session, l.n",
        )?;
        let mut rows = stmt.query([study])?;
        while let Some(r) = rows.next()? {
            let (session, pid, cond, n, text, pilot): (String, String, String, u32, String, bool) =
                (r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?);
            let line = LineRef { session: &session, participant_id: &pid, condition: &cond, n, text: &text, pilot };
            if !each(line) {
                break;
            }
        }
        Ok(())
    }

    /// Every line of one session's log, in order.
    pub fn log_lines(&self, id: i64) -> Result<Vec<String>, StoreError> {
        let mut stmt = self.0.prepare_cached("SELECT text FROM lines WHERE sid = ?1 ORDER BY n")?;
        let rows = stmt.query_map([id], |r| r.get(0))?;
        Ok(rows.collect::<Result<Vec<String>, _>>()?)
    }

    /// The ids of every study with sessions, in order.
    pub fn studies(&self) -> Result<Vec<String>, StoreError> {
        let mut stmt = self.0.prepare("SELECT study FROM sessions UNION SELECT study FROM declines ORDER BY 1")?;
        let rows = stmt.query_map([], |r| r.get(0))?;
        Ok(rows.collect::<Result<Vec<String>, _>>()?)
    }

    /// Every room of a study in creation order, with its seats.
    pub fn rooms(&self, study: &str) -> Result<Vec<RoomRow>, StoreError> {
        Ok(rooms::rooms(self.0, study, false)?)
    }

    /// Every line of one room's log (by row id), in order.
    pub fn room_lines(&self, rid: i64) -> Result<Vec<String>, StoreError> {
        Ok(rooms::room_lines(self.0, rid)?)
    }

    /// A study's declined consents, in the order they came.
    pub fn declines(&self, study: &str) -> Result<Vec<DeclineRow>, StoreError> {
        declines(self.0, study)
    }

    /// Every metadata key and value, in key order.
    pub fn meta(&self) -> Result<Vec<(String, String)>, StoreError> {
        let mut stmt = self.0.prepare("SELECT key, value FROM meta ORDER BY key")?;
        let rows = stmt.query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?;
        Ok(rows.collect::<Result<Vec<_>, _>>()?)
    }

    /// A study's scenario versions by number, or every study's.
    pub fn scenario_versions(&self, study: Option<&str>) -> Result<Vec<ScenarioVersion>, StoreError> {
        versions::list(self.0, study)
    }
}

fn declines(c: &Connection, study: &str) -> Result<Vec<DeclineRow>, StoreError> {
    let mut stmt = c.prepare_cached(
        "SELECT id, study, participant_id, platform_study_id, platform_session_id, user_agent, created_ms, pilot, \
         completion_code FROM declines WHERE study = ?1 ORDER BY id",
    )?;
    let rows = stmt.query_map([study], |r| {
        Ok(DeclineRow {
            id: r.get(0)?,
            study: r.get(1)?,
            participant_id: r.get(2)?,
            platform_study_id: r.get(3)?,
            platform_session_id: r.get(4)?,
            user_agent: r.get(5)?,
            created_ms: r.get(6)?,
            pilot: r.get(7)?,
            completion_code: r.get(8)?,
        })
    })?;
    Ok(rows.collect::<Result<Vec<_>, _>>()?)
}

/// A new SQLite file at `dest` (owner-only, at this build's schema version,
/// without a write-ahead log) to copy another store into (the caller,
/// `Store::sqlite_copy`, has checked that `dest` does not exist).
pub(super) fn new_copy(dest: &Path) -> Result<Connection, StoreError> {
    private_files(dest)?;
    let mut conn = Connection::open(dest)?;
    conn.pragma_update(None, "foreign_keys", "ON")?;
    migrate(&mut conn)?;
    Ok(conn)
}

/// A copy of the SQLite file `src` in `dir`, made without changing `src`
/// (SQLite's backup from a read-only connection, so a live database's
/// write-ahead log is included), after SQLite's own check of the file
/// (`PRAGMA quick_check`) and of its schema version; for `adviser verify`.
pub fn readable_copy(src: &Path, dir: &Path) -> Result<PathBuf, StoreError> {
    let flags = rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX;
    let conn = Connection::open_with_flags(src, flags)?;
    conn.busy_timeout(std::time::Duration::from_secs(30))?;
    let problems = conn
        .prepare("PRAGMA quick_check")?
        .query_map([], |r| r.get::<_, String>(0))?
        .collect::<Result<Vec<String>, _>>()?;
    if problems != ["ok"] {
        return Err(StoreError::Corrupt(format!("SQLite's check of the file fails: {}", problems.join("; "))));
    }
    let version: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    if version as usize > MIGRATIONS.len() {
        return Err(StoreError::TooNew(version, MIGRATIONS.len()));
    }
    let has_sessions: bool =
        conn.query_row("SELECT EXISTS (SELECT 1 FROM sqlite_master WHERE name = 'sessions')", [], |r| r.get(0))?;
    if !has_sessions {
        return Err(StoreError::Corrupt("the file is an SQLite database but no study database (no sessions)".into()));
    }
    let dest = dir.join("verify.sqlite");
    private_files(&dest)?;
    let mut out = Connection::open(&dest)?;
    rusqlite::backup::Backup::new(&conn, &mut out)?.run_to_completion(
        256,
        std::time::Duration::from_millis(0),
        None,
    )?;
    Ok(dest)
}

/// The SQLite store's handle (cheap to clone).
#[derive(Clone)]
pub struct SqliteStore {
    pub(super) writer: Writer,
    readers: Arc<Mutex<Vec<Connection>>>,
    path: PathBuf,
}

fn open(path: &Path, sync: Durability) -> Result<Connection, StoreError> {
    let conn = Connection::open(path)?;
    conn.busy_timeout(std::time::Duration::from_secs(30))?;
    conn.pragma_update(None, "journal_mode", "WAL")?;
    conn.pragma_update(None, "synchronous", if sync == Durability::Full { "FULL" } else { "NORMAL" })?;
    conn.pragma_update(None, "foreign_keys", "ON")?;
    // Withdrawn participants' data is overwritten, not only unlinked.
    conn.pragma_update(None, "secure_delete", "ON")?;
    conn.pragma_update(None, "cache_size", -65536)?; // 64 MiB
    // Once checkpointed, the write-ahead log shrinks back to at most 64 MiB.
    conn.pragma_update(None, "journal_size_limit", 64 << 20)?;
    Ok(conn)
}

fn migrate(conn: &mut Connection) -> Result<(), StoreError> {
    let version: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    if version as usize > MIGRATIONS.len() {
        return Err(StoreError::TooNew(version, MIGRATIONS.len()));
    }
    for (i, sql) in MIGRATIONS.iter().enumerate().skip(version as usize) {
        let tx = conn.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
        tx.execute_batch(sql)?;
        tx.pragma_update(None, "user_version", (i + 1) as i64)?;
        tx.commit()?;
    }
    Ok(())
}

/// The database and its `-wal` and `-shm` files hold participant data: the
/// database is created owner-only (SQLite gives its companions the same
/// mode) and an existing one is narrowed to it.
pub(super) fn private_files(path: &Path) -> Result<(), StoreError> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
        if !path.exists() {
            match std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(path) {
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(e.into()),
            }
        }
        for suffix in ["", "-wal", "-shm"] {
            let mut name = path.as_os_str().to_owned();
            name.push(suffix);
            let file = PathBuf::from(name);
            if let Ok(meta) = std::fs::metadata(&file)
                && meta.permissions().mode() & 0o077 != 0
            {
                std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o600))?;
            }
        }
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

impl SqliteStore {
    /// Open (creating and migrating) the database at `path` and start its writer.
    pub fn open(path: &Path, sync: Durability) -> Result<SqliteStore, StoreError> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        private_files(path)?;
        let mut conn = open(path, sync)?;
        migrate(&mut conn)?;
        let (writer, rx) = Writer::new();
        std::thread::Builder::new().name("sqlite-writer".into()).spawn(move || run_writer(conn, rx))?;
        Ok(SqliteStore { writer, readers: Arc::new(Mutex::new(Vec::new())), path: path.to_path_buf() })
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Run `f` with a read connection on a blocking thread.
    async fn read<T: Send + 'static>(
        &self,
        f: impl FnOnce(&Connection) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        let readers = Arc::clone(&self.readers);
        let path = self.path.clone();
        tokio::task::spawn_blocking(move || {
            let conn = readers.lock().expect("reader pool").pop();
            let conn = match conn {
                Some(c) => c,
                None => {
                    let c = Connection::open_with_flags(
                        &path,
                        rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
                    )?;
                    c.busy_timeout(std::time::Duration::from_secs(30))?;
                    c
                }
            };
            let out = f(&conn);
            let mut pool = readers.lock().expect("reader pool");
            if pool.len() < 8 {
                pool.push(conn);
            }
            out
        })
        .await
        .map_err(|e| StoreError::Io(std::io::Error::other(e.to_string())))?
    }

    /// A metadata value.
    pub async fn meta(&self, key: &str) -> Result<Option<String>, StoreError> {
        let key = key.to_string();
        self.read(move |c| Ok(c.query_row("SELECT value FROM meta WHERE key = ?1", [key], |r| r.get(0)).optional()?))
            .await
    }

    /// A study's scenario versions by number.
    pub async fn scenario_versions(&self, study: &str) -> Result<Vec<ScenarioVersion>, StoreError> {
        let s = study.to_string();
        self.read(move |c| versions::list(c, Some(&s))).await
    }

    /// A study's declined consents, in the order they came.
    pub async fn declines(&self, study: &str) -> Result<Vec<DeclineRow>, StoreError> {
        let s = study.to_string();
        self.read(move |c| declines(c, &s)).await
    }

    /// One session.
    pub async fn session(&self, session: &str) -> Result<Option<SessionRow>, StoreError> {
        let s = session.to_string();
        self.read(move |c| Ok(get_session(c, &s)?)).await
    }

    /// One room by key.
    pub async fn room(&self, key: &str) -> Result<Option<RoomRow>, StoreError> {
        let k = key.to_string();
        self.read(move |c| Ok(rooms::room(c, &k)?)).await
    }

    /// The room a session has a seat in.
    pub async fn room_of(&self, session: &str) -> Result<Option<RoomRow>, StoreError> {
        let s = session.to_string();
        self.read(move |c| Ok(rooms::room_of(c, &s)?)).await
    }

    /// A study's rooms in creation order (only the unfinished with `open`).
    pub async fn rooms(&self, study: &str, open: bool) -> Result<Vec<RoomRow>, StoreError> {
        let s = study.to_string();
        self.read(move |c| Ok(rooms::rooms(c, &s, open)?)).await
    }

    /// Every line of a room's log.
    pub async fn room_lines(&self, rid: i64) -> Result<Vec<String>, StoreError> {
        self.read(move |c| Ok(rooms::room_lines(c, rid)?)).await
    }

    /// Lines `from..to` of a session's log.
    pub async fn lines(&self, session: &str, from: u32, to: u32) -> Result<Vec<String>, StoreError> {
        let s = session.to_string();
        self.read(move |c| {
            let mut stmt = c.prepare_cached(
                "SELECT text FROM lines WHERE sid = (SELECT id FROM sessions WHERE session = ?1) AND n >= ?2 AND n < ?3 \
                 ORDER BY n",
            )?;
            let rows = stmt.query_map(params![s, from, to], |r| r.get(0))?;
            Ok(rows.collect::<Result<Vec<String>, _>>()?)
        })
        .await
    }

    /// Counts per condition of a study (`abandoned_before_ms`: idle limit).
    pub async fn counts(
        &self,
        study: &str,
        abandoned_before_ms: i64,
    ) -> Result<Vec<(Condition, ConditionCounts)>, StoreError> {
        let study = study.to_string();
        self.read(move |c| {
            let mut stmt = c.prepare_cached(
                "SELECT condition, SUM(pilot = 0), SUM(pilot = 0 AND finished_ms IS NOT NULL), \
                 SUM(pilot = 0 AND finished_ms IS NULL AND outcome IS NULL AND last_seen_ms < ?2), SUM(pilot), \
                 SUM(pilot = 0 AND outcome IS 'failed-check'), SUM(pilot = 0 AND outcome IS 'timed-out'), \
                 SUM(pilot = 0 AND outcome IS 'partner-lost'), SUM(pilot = 0 AND outcome IS 'cannot-take-part') \
                 FROM sessions \
                 WHERE study = ?1 GROUP BY condition ORDER BY condition",
            )?;
            let rows = stmt.query_map(params![study, abandoned_before_ms], |r| {
                Ok((
                    condition(r.get(0)?)?,
                    ConditionCounts {
                        started: r.get(1)?,
                        finished: r.get(2)?,
                        abandoned: r.get(3)?,
                        pilot: r.get(4)?,
                        failed_check: r.get(5)?,
                        timed_out: r.get(6)?,
                        partner_lost: r.get(7)?,
                        cannot_take_part: r.get(8)?,
                    },
                ))
            })?;
            Ok(rows.collect::<Result<Vec<_>, _>>()?)
        })
        .await
    }

    /// Every non-pilot session's stage times, for the funnel.
    pub async fn stage_times(&self, study: &str) -> Result<Vec<StageTimes>, StoreError> {
        let study = study.to_string();
        self.read(move |c| {
            let mut stmt = c.prepare_cached(
                "SELECT condition, created_ms, started_ms, ended_ms, answers_ms, finished_ms, stored, ended, \
                 answers IS NOT NULL, outcome, check_passed FROM sessions WHERE study = ?1 AND pilot = 0 \
                 ORDER BY created_ms, session",
            )?;
            let rows = stmt.query_map([study], |r| {
                Ok(StageTimes {
                    condition: condition(r.get(0)?)?,
                    created_ms: r.get(1)?,
                    started_ms: r.get(2)?,
                    ended_ms: r.get(3)?,
                    answers_ms: r.get(4)?,
                    finished_ms: r.get(5)?,
                    started: r.get::<_, u32>(6)? > 0,
                    ended: r.get(7)?,
                    answered: r.get(8)?,
                    outcome: r.opt_outcome(9)?,
                    check_passed: r.get(10)?,
                })
            })?;
            Ok(rows.collect::<Result<Vec<_>, _>>()?)
        })
        .await
    }

    /// One page of a study's sessions, newest first, with the number that
    /// match `filter` in all.
    pub async fn sessions_page(
        &self,
        study: &str,
        filter: SessionFilter,
    ) -> Result<(u32, Vec<SessionRow>), StoreError> {
        let study = study.to_string();
        self.read(move |c| {
            let mut clauses = vec!["study = ?1".to_string()];
            if filter.condition.is_some() {
                clauses.push("condition = ?2".into());
            }
            match filter.pilot {
                Some(true) => clauses.push("pilot = 1".into()),
                Some(false) => clauses.push("pilot = 0".into()),
                None => {}
            }
            // The same rule as `SessionRow::status`, in SQL.
            let status = filter.status.map(|st| crate::status::status_clause(st, "?3"));
            if let Some(s) = status {
                clauses.push(s);
            }
            let wh = clauses.join(" AND ");
            let cond = filter.condition.map(|c| c.name().to_string()).unwrap_or_default();
            let args = params![study, cond, filter.abandoned_before_ms, filter.limit, filter.offset];
            // Unused parameters are bound all the same (numbered), so one list serves every filter.
            let total: u32 = c.query_row(
                &format!("SELECT COUNT(*) FROM sessions WHERE {wh} AND ?2 = ?2 AND ?3 = ?3 AND ?4 = ?4 AND ?5 = ?5"),
                args,
                |r| r.get(0),
            )?;
            let mut stmt = c.prepare(&format!(
                "SELECT {SESSION_COLUMNS} FROM sessions WHERE {wh} AND ?2 = ?2 AND ?3 = ?3 \
                 ORDER BY created_ms DESC, session LIMIT ?4 OFFSET ?5"
            ))?;
            let rows = stmt.query_map(args, session_row)?.collect::<Result<Vec<_>, _>>()?;
            Ok((total, rows))
        })
        .await
    }

    /// Run `f` over one consistent snapshot of the database (a read
    /// transaction), on a blocking thread: exports stream from it.
    pub async fn snapshot<T: Send + 'static>(
        &self,
        f: impl FnOnce(SqliteSnap<'_>) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        self.read(move |c| {
            let tx = c.unchecked_transaction()?;
            let out = f(SqliteSnap(&tx));
            drop(tx); // read only: nothing to commit
            out
        })
        .await
    }

    /// A consistent copy of the whole database at `dest`, by SQLite's online backup.
    pub async fn backup(&self, dest: PathBuf) -> Result<(), StoreError> {
        self.read(move |c| {
            // A copy of participant data: owner-only, like the database.
            private_files(&dest)?;
            let mut out = Connection::open(&dest)?;
            {
                let b = rusqlite::backup::Backup::new(c, &mut out)?;
                b.run_to_completion(256, std::time::Duration::from_millis(0), None)?;
            }
            out.execute("DELETE FROM meta WHERE key LIKE 'secret.%'", [])?;
            out.pragma_update(None, "journal_mode", "DELETE")?;
            Ok(())
        })
        .await
    }
}

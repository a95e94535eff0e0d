//! The SQLite backend: embedded SQLite in WAL mode with `synchronous=FULL`,
//! numbered migrations, one writer thread that commits many requests'
//! records in one transaction (group commit), and a pool of read
//! connections. A request is acknowledged only after the transaction holding
//! its records has committed.

mod decode;
mod rooms;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use kitchen::Condition;
use rusqlite::{Connection, OptionalExtension, params};
use tokio::sync::mpsc;

use self::decode::{condition, session_row};
use super::driver::{GroupWriter, Grouped, drive};
use super::error::StoreError;
use super::jobs::{Job, Writer};
use crate::columns::SESSION_COLUMNS;
use study::rows::{
    Append, Appended, ConditionCounts, Created, Durability, LineRef, NewSession, RoomRow, SessionFilter, SessionRow,
    StageTimes,
};

/// The numbered migrations, applied in order; `PRAGMA user_version` is the
/// number applied.
const MIGRATIONS: [&str; 5] = [
    include_str!("../../migrations/sqlite/0001_init.sql"),
    include_str!("../../migrations/sqlite/0002_pauses.sql"),
    include_str!("../../migrations/sqlite/0003_pilot.sql"),
    include_str!("../../migrations/sqlite/0004_stage_times.sql"),
    include_str!("../../migrations/sqlite/0005_rooms.sql"),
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
        let mut stmt = self.0.prepare("SELECT DISTINCT study FROM sessions ORDER BY study")?;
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

    /// Every metadata key and value, in key order.
    pub fn meta(&self) -> Result<Vec<(String, String)>, StoreError> {
        let mut stmt = self.0.prepare("SELECT key, value FROM meta ORDER BY key")?;
        let rows = stmt.query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?;
        Ok(rows.collect::<Result<Vec<_>, _>>()?)
    }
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

fn get_session(conn: &Connection, session: &str) -> rusqlite::Result<Option<SessionRow>> {
    conn.prepare_cached(&format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE session = ?1"))?
        .query_row([session], session_row)
        .optional()
}

fn create(conn: &Connection, n: &NewSession) -> Result<Created, StoreError> {
    let existing = conn
        .prepare_cached(&format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE study = ?1 AND participant_id = ?2"))?
        .query_row([&n.study, &n.participant_id], session_row)
        .optional()?;
    if let Some(row) = existing {
        if row.finished_ms.is_some() {
            return Ok(Created::AlreadyParticipated);
        }
        conn.prepare_cached("UPDATE sessions SET last_seen_ms = ?2 WHERE session = ?1")?
            .execute(params![row.session, n.now_ms])?;
        return Ok(Created::Resumed(SessionRow { last_seen_ms: n.now_ms, ..row }));
    }
    // Started and not abandoned, per condition: pilot sessions never count,
    // nor do sessions that posted no step since long.
    let mut stmt = conn.prepare_cached(
        "SELECT condition, COUNT(*) FROM sessions WHERE study = ?1 AND pilot = 0 AND (finished_ms IS NOT NULL \
         OR (last_seen_ms >= ?2 AND (stored > 1 OR created_ms >= ?3))) GROUP BY condition",
    )?;
    let counts = stmt
        .query_map(params![n.study, n.abandoned_before_ms, n.unstarted_before_ms], |r| Ok((r.get(0)?, r.get(1)?)))?
        .collect::<Result<Vec<(String, u32)>, _>>()?;
    let Some(cond) = n.assign(&counts) else {
        return Ok(Created::Full);
    };
    conn.prepare_cached(
        "INSERT INTO sessions (session, study, participant_id, platform_study_id, platform_session_id, condition, seed, \
         scenario, tables_hash, duration_s, user_agent, created_ms, last_seen_ms, pilot) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?12, ?13)",
    )?
    .execute(params![
        n.session,
        n.study,
        n.participant_id,
        n.platform_study_id,
        n.platform_session_id,
        cond.name(),
        n.seed as i64,
        n.scenario,
        n.tables_hash,
        n.duration_s,
        n.user_agent,
        n.now_ms,
        n.pilot
    ])?;
    Ok(Created::New(get_session(conn, &n.session)?.expect("just inserted")))
}

fn append(conn: &Connection, a: &Append) -> Result<Appended, StoreError> {
    let p = &a.progress;
    let changed = conn
        .prepare_cached(
            "UPDATE sessions SET stored = ?2, ended = ?3, steps = ?4, violations = ?5, collisions = ?6, \
             human_burgers = ?7, robot_burgers = ?8, advice_shown = ?9, advice_followed = ?10, duration_ms = ?11, \
             last_seen_ms = ?12, pauses = ?14, paused_ms = ?15, \
             started_ms = COALESCE(started_ms, CASE WHEN ?13 = 0 THEN ?12 END), \
             ended_ms = CASE WHEN ?3 THEN COALESCE(ended_ms, ?12) ELSE ended_ms END \
             WHERE id = ?1 AND stored = ?13 AND session = ?16",
        )?
        .execute(params![
            a.sid,
            a.from + a.lines.len() as u32,
            a.ended,
            p.steps,
            p.violations,
            p.collisions,
            p.human_burgers,
            p.robot_burgers,
            p.advice_shown,
            p.advice_followed,
            p.duration_ms,
            a.now_ms,
            a.from,
            p.pauses,
            p.paused_ms,
            a.session
        ])?;
    if changed == 0 {
        // Withdrawn meanwhile, or not where the caller thought.
        let stored: Option<u32> = conn
            .prepare_cached("SELECT stored FROM sessions WHERE id = ?1 AND session = ?2")?
            .query_row(params![a.sid, a.session], |r| r.get(0))
            .optional()?;
        return Ok(stored.map_or(Appended::Gone, |stored| Appended::Moved { stored }));
    }
    let mut ins = conn.prepare_cached("INSERT INTO lines (sid, n, text) VALUES (?1, ?2, ?3)")?;
    for (i, l) in a.lines.iter().enumerate() {
        ins.execute(params![a.sid, a.from + i as u32, l])?;
    }
    Ok(Appended::Stored)
}

/// Insert a stored session as it is (a copy from another store): every
/// column but the row id, and its lines. `false` if the session key or the
/// participant is there already.
pub(super) fn import(conn: &Connection, row: &SessionRow, lines: &[String]) -> Result<bool, StoreError> {
    let clash: bool = conn
        .prepare_cached(
            "SELECT EXISTS (SELECT 1 FROM sessions WHERE session = ?1 OR (study = ?2 AND participant_id = ?3))",
        )?
        .query_row(params![row.session, row.study, row.participant_id], |r| r.get(0))?;
    if clash {
        return Ok(false);
    }
    let p = &row.progress;
    conn.prepare_cached(&format!(
        "INSERT INTO sessions ({}) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, \
         ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29, ?30, ?31, ?32)",
        &SESSION_COLUMNS["id, ".len()..]
    ))?
    .execute(params![
        row.session,
        row.study,
        row.participant_id,
        row.platform_study_id,
        row.platform_session_id,
        row.condition.name(),
        row.seed as i64,
        row.scenario,
        row.tables_hash,
        row.duration_s,
        row.user_agent,
        row.created_ms,
        row.last_seen_ms,
        row.stored,
        row.ended,
        p.steps,
        p.violations,
        p.collisions,
        p.human_burgers,
        p.robot_burgers,
        p.advice_shown,
        p.advice_followed,
        p.duration_ms,
        row.answers,
        row.answers_ms,
        row.finished_ms,
        row.completion_code,
        p.pauses,
        p.paused_ms,
        row.pilot,
        row.started_ms,
        row.ended_ms
    ])?;
    let sid = conn.last_insert_rowid();
    let mut ins = conn.prepare_cached("INSERT INTO lines (sid, n, text) VALUES (?1, ?2, ?3)")?;
    for (i, l) in lines.iter().enumerate() {
        ins.execute(params![sid, i as u32, l])?;
    }
    Ok(true)
}

/// Run `job` in `conn`'s open transaction, setting its answer.
fn exec(conn: &Connection, job: &mut Job) -> Result<(), StoreError> {
    match job {
        Job::Create(a) => a.set(create(conn, &a.req)?),
        Job::Append(a) => a.set(append(conn, &a.req)?),
        Job::Answers(a) => {
            let r = &a.req;
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET answers = ?2, answers_ms = ?3, last_seen_ms = ?3 \
                     WHERE session = ?1 AND finished_ms IS NULL",
                )?
                .execute(params![r.session, r.json, r.now_ms])?;
            a.set(n == 1);
        }
        Job::Finish(a) => {
            let r = &a.req;
            let n = conn
                .prepare_cached(
                    "UPDATE sessions SET finished_ms = ?3, completion_code = ?2, last_seen_ms = ?3 \
                     WHERE session = ?1 AND finished_ms IS NULL AND ended = 1 AND answers IS NOT NULL",
                )?
                .execute(params![r.session, r.code, r.now_ms])?;
            a.set(n == 1);
        }
        Job::Delete(a) => {
            let s = &a.req.session;
            let lines: u32 = conn.query_row(
                "SELECT COUNT(*) FROM lines WHERE sid = (SELECT id FROM sessions WHERE session = ?1)",
                [s],
                |r| r.get(0),
            )?;
            // A room's seat keeps its place in the room (its partner's game is the same log) but no longer names the participant.
            conn.execute("UPDATE room_seats SET session = NULL, participant_id = 'withdrawn' WHERE session = ?1", [s])?;
            let n = conn.execute("DELETE FROM sessions WHERE session = ?1", [s])?;
            a.set((n > 0).then_some(lines));
        }
        Job::DeletePilot(a) => {
            let study = &a.req.study;
            let keys = conn
                .prepare_cached("SELECT session FROM sessions WHERE study = ?1 AND pilot = 1 ORDER BY session")?
                .query_map([study], |r| r.get(0))?
                .collect::<Result<Vec<String>, _>>()?;
            conn.execute("DELETE FROM sessions WHERE study = ?1 AND pilot = 1", [study])?;
            // Pilot rooms (only pilots play in them) go with their logs.
            conn.execute("DELETE FROM rooms WHERE study = ?1 AND pilot = 1", [study])?;
            a.set(keys);
        }
        Job::SetMeta(a) => {
            let r = &a.req;
            let sql = if r.replace {
                "INSERT INTO meta (key, value) VALUES (?1, ?2) ON CONFLICT (key) DO UPDATE SET value = ?2"
            } else {
                "INSERT INTO meta (key, value) VALUES (?1, ?2) ON CONFLICT (key) DO NOTHING"
            };
            let n = conn.execute(sql, [&r.key, &r.value])?;
            a.set(n == 1);
        }
        Job::Import(a) => a.set(import(conn, &a.req.row, &a.req.lines)?),
        Job::CreateRoom(a) => a.set(rooms::create_room(conn, &a.req)?),
        Job::AppendRoom(a) => a.set(rooms::append_room(conn, &a.req)?),
    }
    Ok(())
}

/// The SQLite writer: its own connection, on its own thread.
struct SqliteWriter(Connection);

impl SqliteWriter {
    /// A transaction that takes the write lock first, so that another
    /// process's writer on the same file makes this one wait (busy_timeout),
    /// not fail when a read would have to become a write.
    fn transaction(&mut self) -> Result<rusqlite::Transaction<'_>, StoreError> {
        Ok(self.0.transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?)
    }
}

impl GroupWriter for SqliteWriter {
    async fn group(&mut self, jobs: &mut [Job]) -> Result<Grouped, StoreError> {
        let tx = self.transaction()?;
        for j in jobs {
            if exec(&tx, j).is_err() {
                return Ok(Grouped::RolledBack); // dropping `tx` rolls back
            }
        }
        tx.commit()?;
        Ok(Grouped::Committed)
    }

    async fn one(&mut self, job: &mut Job) -> Result<(), StoreError> {
        let tx = self.transaction()?;
        exec(&tx, job)?;
        Ok(tx.commit()?)
    }

    fn failed(&self, e: &StoreError) -> StoreError {
        StoreError::Io(std::io::Error::other(e.to_string()))
    }

    async fn after_deletes(&mut self) {
        // Withdrawn data also leaves the write-ahead log.
        let _ = self.0.query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()));
    }
}

/// The writer thread: the driver on a runtime of its own (every statement
/// blocks, and nothing else runs there).
fn run_writer(conn: Connection, rx: mpsc::UnboundedReceiver<Job>) {
    match tokio::runtime::Builder::new_current_thread().build() {
        Ok(rt) => rt.block_on(drive(SqliteWriter(conn), rx)),
        // Every request is answered `WriterGone` when `rx` drops.
        Err(e) => tracing::error!("the SQLite writer cannot start: {e}"),
    }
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
                 SUM(pilot = 0 AND finished_ms IS NULL AND last_seen_ms < ?2), SUM(pilot) FROM sessions \
                 WHERE study = ?1 GROUP BY condition ORDER BY condition",
            )?;
            let rows = stmt.query_map(params![study, abandoned_before_ms], |r| {
                Ok((
                    condition(r.get(0)?)?,
                    ConditionCounts { started: r.get(1)?, finished: r.get(2)?, abandoned: r.get(3)?, pilot: r.get(4)? },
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
                 answers IS NOT NULL FROM sessions WHERE study = ?1 AND pilot = 0 ORDER BY created_ms, session",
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

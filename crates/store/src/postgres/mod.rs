//! The PostgreSQL backend: numbered migrations under an advisory lock (so
//! instances starting together migrate once), one writer task per instance
//! that commits many requests' records in one transaction with
//! `synchronous_commit = on` (its statements pipelined on one connection),
//! and a pool of read connections (deadpool-postgres).
//!
//! Several instances write to one database. What keeps them apart is in
//! the statements, not in any instance's memory: an append updates the
//! session row only where it still holds the batch's first line number and
//! inserts its lines in the same statement (so a race between instances is
//! a `Moved`, never a duplicate or a gap), and a new session's condition is
//! chosen under a per-study advisory lock held to the end of its
//! transaction (so the counts it is balanced on are every instance's).

mod decode;
mod rooms;
mod schema;
mod shared;
mod versions;
mod writer;

use std::sync::Arc;
use std::time::Duration;

use deadpool_postgres::{Manager, ManagerConfig, Pool, RecyclingMethod};
use kitchen::Condition;
use tokio_postgres::{NoTls, Row};

use self::decode::{Param, condition, session_row, u32_of};
#[cfg(feature = "testing")]
pub use self::schema::scratch_database;
use self::schema::{connect, migrate};
pub use self::shared::{Listener, Notifier};
use super::jobs::Writer;
use crate::columns::{Cells, SESSION_COLUMNS};
use crate::error::StoreError;
use study::rows::{
    ConditionCounts, DeclineRow, Durability, LineRef, RoomRow, ScenarioVersion, SessionFilter, SessionRow, StageTimes,
};

/// Read connections per instance.
const POOL_SIZE: usize = 8;

/// The PostgreSQL store's handle (cheap to clone).
#[derive(Clone)]
pub struct PgStore {
    pub(super) writer: Writer,
    pool: Pool,
    describe: Arc<str>,
    /// For the connections of their own that notifications need.
    config: Arc<tokio_postgres::Config>,
}

/// A consistent read-only view: a `REPEATABLE READ READ ONLY` transaction,
/// read from a blocking thread (the closure of [`PgStore::snapshot`]).
pub struct PgSnap<'a> {
    tx: &'a deadpool_postgres::Transaction<'a>,
    rt: &'a tokio::runtime::Handle,
}

/// Rows of a query read in pages of this many (a portal), so an export
/// holds one page in memory, not the study.
const PAGE: i32 = 512;

impl PgSnap<'_> {
    fn each_row(
        &self,
        sql: &str,
        params: &[Param<'_>],
        mut each: impl FnMut(&Row) -> Result<bool, StoreError>,
    ) -> Result<(), StoreError> {
        // Each page is fetched in its own `block_on`, and `each` runs outside
        // it, so that `each` may read more (the portal stays open meanwhile).
        let portal = self.rt.block_on(async {
            let stmt = self.tx.prepare(sql).await?;
            self.tx.bind(&stmt, params).await
        })?;
        loop {
            let rows = self.rt.block_on(self.tx.query_portal(&portal, PAGE))?;
            for r in &rows {
                if !each(r)? {
                    return Ok(());
                }
            }
            if rows.len() < PAGE as usize {
                return Ok(());
            }
        }
    }

    /// Call `each` for every session of a study in creation order.
    pub fn for_each_session(&self, study: &str, mut each: impl FnMut(SessionRow) -> bool) -> Result<(), StoreError> {
        self.each_row(
            &format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE study = $1 ORDER BY created_ms, session"),
            &[&study],
            |r| Ok(each(session_row(r)?)),
        )
    }

    /// Call `each` for every line of a study's logs, sessions in creation order, lines in order.
    pub fn for_each_line(&self, study: &str, mut each: impl FnMut(LineRef<'_>) -> bool) -> Result<(), StoreError> {
        self.each_row(
            "SELECT s.session, s.participant_id, s.condition, l.n, l.text, s.pilot FROM sessions s \
             JOIN lines l ON l.sid = s.id WHERE s.study = $1 ORDER BY s.created_ms, s.session, l.n",
            &[&study],
            |r| {
                let (session, pid, cond, n, text, pilot): (String, String, String, i32, String, bool) =
                    (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?, r.try_get(3)?, r.try_get(4)?, r.try_get(5)?);
                Ok(each(LineRef {
                    session: &session,
                    participant_id: &pid,
                    condition: &cond,
                    n: u32_of(n),
                    text: &text,
                    pilot,
                }))
            },
        )
    }

    /// Every line of one session's log, in order.
    pub fn log_lines(&self, id: i64) -> Result<Vec<String>, StoreError> {
        let mut out = Vec::new();
        self.each_row("SELECT text FROM lines WHERE sid = $1 ORDER BY n", &[&id], |r| {
            out.push(r.try_get(0)?);
            Ok(true)
        })?;
        Ok(out)
    }

    /// The ids of every study with sessions, in order.
    pub fn studies(&self) -> Result<Vec<String>, StoreError> {
        let mut out = Vec::new();
        self.each_row("SELECT study FROM sessions UNION SELECT study FROM declines ORDER BY 1", &[], |r| {
            out.push(r.try_get(0)?);
            Ok(true)
        })?;
        Ok(out)
    }

    /// Every room of a study in creation order, with its seats.
    pub fn rooms(&self, study: &str) -> Result<Vec<RoomRow>, StoreError> {
        self.rt.block_on(rooms::rooms(&**self.tx, study, false))
    }

    /// Every line of one room's log, in order.
    pub fn room_lines(&self, rid: i64) -> Result<Vec<String>, StoreError> {
        self.rt.block_on(rooms::room_lines(&**self.tx, rid))
    }

    /// A study's declined consents, in the order they came.
    pub fn declines(&self, study: &str) -> Result<Vec<DeclineRow>, StoreError> {
        let mut out = Vec::new();
        self.each_row(DECLINES, &[&study], |r| {
            out.push(decline_row(r)?);
            Ok(true)
        })?;
        Ok(out)
    }

    /// Every metadata key and value, in key order.
    pub fn meta(&self) -> Result<Vec<(String, String)>, StoreError> {
        let mut out = Vec::new();
        self.each_row("SELECT key, value FROM meta ORDER BY key", &[], |r| {
            out.push((r.try_get(0)?, r.try_get(1)?));
            Ok(true)
        })?;
        Ok(out)
    }

    /// Every study's scenario versions, by study and number.
    pub fn scenario_versions(&self) -> Result<Vec<ScenarioVersion>, StoreError> {
        self.rt.block_on(versions::list(&**self.tx, None))
    }
}

const DECLINES: &str = "SELECT id, study, participant_id, platform_study_id, platform_session_id, user_agent, \
     created_ms, pilot, completion_code FROM declines WHERE study = $1 ORDER BY id";

fn decline_row(r: &tokio_postgres::Row) -> Result<DeclineRow, StoreError> {
    Ok(DeclineRow {
        id: r.try_get(0)?,
        study: r.try_get(1)?,
        participant_id: r.try_get(2)?,
        platform_study_id: r.try_get(3)?,
        platform_session_id: r.try_get(4)?,
        user_agent: r.try_get(5)?,
        created_ms: r.try_get(6)?,
        pilot: r.try_get(7)?,
        completion_code: r.try_get(8)?,
    })
}

impl PgStore {
    /// The schema version of the database at `url`, and this build's.
    pub async fn schema_version(url: &str) -> Result<(usize, usize), StoreError> {
        let describe = crate::database::redact(url);
        let mut config: tokio_postgres::Config =
            url.parse().map_err(|e| StoreError::Address(format!("`{describe}`: {e}")))?;
        config.connect_timeout(Duration::from_secs(10));
        schema::version(&config).await.map_err(|e| match e {
            StoreError::Postgres(e) => StoreError::Address(format!("cannot connect to {describe}: {e}")),
            other => other,
        })
    }

    /// Connect, migrate (once, however many instances start together), and
    /// start the writer.
    pub async fn open(url: &str, sync: Durability) -> Result<PgStore, StoreError> {
        let describe: Arc<str> = crate::database::redact(url).into();
        let mut config: tokio_postgres::Config =
            url.parse().map_err(|e| StoreError::Address(format!("`{describe}`: {e}")))?;
        config.application_name("adviser");
        config.connect_timeout(Duration::from_secs(10));
        let mut client = connect(&config).await.map_err(|e| match e {
            StoreError::Postgres(e) => StoreError::Address(format!("cannot connect to {describe}: {e}")),
            other => other,
        })?;
        migrate(&mut client).await?;
        drop(client);
        let mgr =
            Manager::from_config(config.clone(), NoTls, ManagerConfig { recycling_method: RecyclingMethod::Fast });
        let pool = Pool::builder(mgr).max_size(POOL_SIZE).build().map_err(|e| StoreError::Pool(e.to_string()))?;
        let (writer, rx) = Writer::new();
        tokio::spawn(writer::run_writer(config.clone(), sync, rx));
        Ok(PgStore { writer, pool, describe, config: Arc::new(config) })
    }

    /// The address, without its password.
    pub fn describe(&self) -> &str {
        &self.describe
    }

    /// A metadata value.
    pub async fn meta(&self, key: &str) -> Result<Option<String>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c.prepare_cached("SELECT value FROM meta WHERE key = $1").await?;
        Ok(c.query_opt(&stmt, &[&key]).await?.map(|r| r.try_get(0)).transpose()?)
    }

    /// One session.
    pub async fn session(&self, session: &str) -> Result<Option<SessionRow>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c.prepare_cached(&format!("SELECT {SESSION_COLUMNS} FROM sessions WHERE session = $1")).await?;
        c.query_opt(&stmt, &[&session]).await?.map(|r| session_row(&r)).transpose()
    }

    /// One room by key.
    pub async fn room(&self, key: &str) -> Result<Option<RoomRow>, StoreError> {
        rooms::room(&**self.pool.get().await?, key).await
    }

    /// The room a session has a seat in.
    pub async fn room_of(&self, session: &str) -> Result<Option<RoomRow>, StoreError> {
        rooms::room_of(&**self.pool.get().await?, session).await
    }

    /// A study's rooms in creation order (only the unfinished with `open`).
    pub async fn rooms(&self, study: &str, open: bool) -> Result<Vec<RoomRow>, StoreError> {
        rooms::rooms(&**self.pool.get().await?, study, open).await
    }

    /// Every line of a room's log.
    pub async fn room_lines(&self, rid: i64) -> Result<Vec<String>, StoreError> {
        rooms::room_lines(&**self.pool.get().await?, rid).await
    }

    /// Lines `from..to` of a session's log.
    pub async fn lines(&self, session: &str, from: u32, to: u32) -> Result<Vec<String>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c
            .prepare_cached(
                "SELECT text FROM lines WHERE sid = (SELECT id FROM sessions WHERE session = $1) \
                 AND n >= $2 AND n < $3 ORDER BY n",
            )
            .await?;
        let (from, to) = (from.min(i32::MAX as u32) as i32, to.min(i32::MAX as u32) as i32);
        Ok(c.query(&stmt, &[&session, &from, &to]).await?.iter().map(|r| r.try_get(0)).collect::<Result<_, _>>()?)
    }

    /// A study's scenario versions by number.
    pub async fn scenario_versions(&self, study: &str) -> Result<Vec<ScenarioVersion>, StoreError> {
        versions::list(&**self.pool.get().await?, Some(study)).await
    }

    /// A study's declined consents, in the order they came.
    pub async fn declines(&self, study: &str) -> Result<Vec<DeclineRow>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c.prepare_cached(DECLINES).await?;
        c.query(&stmt, &[&study]).await?.iter().map(decline_row).collect()
    }

    /// Counts per condition of a study.
    pub async fn counts(
        &self,
        study: &str,
        abandoned_before_ms: i64,
    ) -> Result<Vec<(Condition, ConditionCounts)>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c
            .prepare_cached(
                "SELECT condition, COUNT(*) FILTER (WHERE NOT pilot)::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND finished_ms IS NOT NULL)::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND finished_ms IS NULL AND outcome IS NULL \
                 AND last_seen_ms < $2)::INTEGER, \
                 COUNT(*) FILTER (WHERE pilot)::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND outcome = 'failed-check')::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND outcome = 'timed-out')::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND outcome = 'partner-lost')::INTEGER, \
                 COUNT(*) FILTER (WHERE NOT pilot AND outcome = 'cannot-take-part')::INTEGER FROM sessions \
                 WHERE study = $1 GROUP BY condition ORDER BY condition",
            )
            .await?;
        c.query(&stmt, &[&study, &abandoned_before_ms])
            .await?
            .iter()
            .map(|r| {
                Ok((
                    condition(r.try_get(0)?)?,
                    ConditionCounts {
                        started: u32_of(r.try_get(1)?),
                        finished: u32_of(r.try_get(2)?),
                        abandoned: u32_of(r.try_get(3)?),
                        pilot: u32_of(r.try_get(4)?),
                        failed_check: u32_of(r.try_get(5)?),
                        timed_out: u32_of(r.try_get(6)?),
                        partner_lost: u32_of(r.try_get(7)?),
                        cannot_take_part: u32_of(r.try_get(8)?),
                    },
                ))
            })
            .collect()
    }

    /// Every non-pilot session's stage times, for the funnel.
    pub async fn stage_times(&self, study: &str) -> Result<Vec<StageTimes>, StoreError> {
        let c = self.pool.get().await?;
        let stmt = c
            .prepare_cached(
                "SELECT condition, created_ms, started_ms, ended_ms, answers_ms, finished_ms, stored, ended, \
                 answers IS NOT NULL, outcome, check_passed FROM sessions WHERE study = $1 AND NOT pilot \
                 ORDER BY created_ms, session",
            )
            .await?;
        c.query(&stmt, &[&study])
            .await?
            .iter()
            .map(|r| {
                Ok(StageTimes {
                    condition: condition(r.try_get(0)?)?,
                    created_ms: r.try_get(1)?,
                    started_ms: r.try_get(2)?,
                    ended_ms: r.try_get(3)?,
                    answers_ms: r.try_get(4)?,
                    finished_ms: r.try_get(5)?,
                    started: r.try_get::<_, i32>(6)? > 0,
                    ended: r.try_get(7)?,
                    answered: r.try_get(8)?,
                    outcome: r.opt_outcome(9)?,
                    check_passed: r.try_get(10)?,
                })
            })
            .collect()
    }

    /// One page of a study's sessions, newest first, with the number that match.
    pub async fn sessions_page(
        &self,
        study: &str,
        filter: SessionFilter,
    ) -> Result<(u32, Vec<SessionRow>), StoreError> {
        let mut clauses = vec!["study = $1".to_string()];
        let cond = filter.condition.map(|c| c.name().to_string()).unwrap_or_default();
        let mut params: Vec<Param<'_>> = vec![&study];
        if filter.condition.is_some() {
            params.push(&cond);
            clauses.push(format!("condition = ${}", params.len()));
        }
        match filter.pilot {
            Some(true) => clauses.push("pilot".into()),
            Some(false) => clauses.push("NOT pilot".into()),
            None => {}
        }
        // The same rule as `SessionRow::status`, in SQL.
        let status = filter.status.map(|st| crate::status::status_clause(st, "$C"));
        if let Some(s) = status {
            if s.contains("$C") {
                params.push(&filter.abandoned_before_ms);
                clauses.push(s.replace("$C", &format!("${}", params.len())));
            } else {
                clauses.push(s.to_string());
            }
        }
        let wh = clauses.join(" AND ");
        let (limit, offset) = (filter.limit as i64, filter.offset as i64);
        let c = self.pool.get().await?;
        let total: i64 =
            c.query_one(&format!("SELECT COUNT(*) FROM sessions WHERE {wh}"), &params).await?.try_get(0)?;
        let n = params.len();
        params.push(&limit);
        params.push(&offset);
        let rows = c
            .query(
                &format!(
                    "SELECT {SESSION_COLUMNS} FROM sessions WHERE {wh} ORDER BY created_ms DESC, session \
                     LIMIT ${} OFFSET ${}",
                    n + 1,
                    n + 2
                ),
                &params,
            )
            .await?
            .iter()
            .map(session_row)
            .collect::<Result<Vec<_>, _>>()?;
        Ok((total.max(0) as u32, rows))
    }

    /// Run `f` over one consistent snapshot, on a blocking thread.
    pub async fn snapshot<T: Send + 'static>(
        &self,
        f: impl FnOnce(PgSnap<'_>) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        let pool = self.pool.clone();
        let rt = tokio::runtime::Handle::current();
        tokio::task::spawn_blocking(move || {
            let mut c = rt.block_on(pool.get())?;
            let tx = rt.block_on(
                c.build_transaction()
                    .isolation_level(tokio_postgres::IsolationLevel::RepeatableRead)
                    .read_only(true)
                    .start(),
            )?;
            let out = f(PgSnap { tx: &tx, rt: &rt });
            drop(tx); // read only: nothing to commit
            out
        })
        .await
        .map_err(|e| StoreError::Io(std::io::Error::other(e.to_string())))?
    }
}

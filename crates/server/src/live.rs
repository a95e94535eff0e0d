//! Sessions being played: the stored row and the kitchen state after its
//! stored lines, held in memory under a per-session lock and rebuilt by
//! replaying the stored log when absent. The memory is a cache: what is
//! stored is the truth. On a database that other instances write to, the
//! row is read again for every request and the state rebuilt when the
//! database holds more than the cache (a participant whose requests reach
//! several instances).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use kitchen::{EventCheck, Kitchen, Session};

use crate::error::AppError;
use crate::versions::Versions;
use store::{Progress, SessionRow, Store};

/// One session's slot: empty until loaded, or after it was cleared.
pub type Slot = Arc<tokio::sync::Mutex<Option<Live>>>;

/// A session being played: what is stored, and the kitchen state after it.
pub struct Live {
    /// The row as stored.
    pub row: SessionRow,
    /// The replayed session after the last stored step (once the header is stored).
    pub session: Option<Session>,
    /// Pauses, times and the end line, as checked so far.
    pub events: EventCheck,
    /// The kitchen of the session's scenario version (`None`: tables the
    /// study has no stored version of; such a session is not playable).
    pub kitchen: Option<Arc<Kitchen>>,
}

impl Live {
    /// The replay results after the stored lines.
    pub fn progress(&self, duration_ms: Option<f64>) -> Progress {
        self.session
            .as_ref()
            .map_or_else(Progress::default, |s| Progress::of(&s.state().counters, duration_ms, &self.events))
    }
}

/// The sessions being played on this instance, over the store and the
/// scenario versions they are replayed with (each session its own).
pub struct LiveSessions {
    map: Mutex<HashMap<String, Slot>>,
    store: Store,
    versions: Arc<Versions>,
}

impl LiveSessions {
    /// None held yet.
    pub fn new(store: Store, versions: Arc<Versions>) -> LiveSessions {
        LiveSessions { map: Mutex::new(HashMap::new()), store, versions }
    }

    /// Load a live session (replaying its stored log) or find it in
    /// memory; runs `f` under its lock. On a shared database the row is
    /// read again first.
    pub async fn with<T>(
        &self,
        key: &str,
        f: impl AsyncFnOnce(&mut Live) -> Result<T, AppError>,
    ) -> Result<T, AppError> {
        self.entry(key, self.store.shared(), f).await
    }

    /// [`LiveSessions::with`] that trusts a cached entry without reading the
    /// row: for log batches, whose append checks the stored count itself (a
    /// stale cache shows as `Appended::Moved` or a gap, and the caller
    /// reloads).
    pub async fn with_optimistic<T>(
        &self,
        key: &str,
        f: impl AsyncFnOnce(&mut Live) -> Result<T, AppError>,
    ) -> Result<T, AppError> {
        self.entry(key, false, f).await
    }

    /// The slot of `key`, made empty if there is none (to hold its lock
    /// while the session is deleted).
    pub fn slot(&self, key: &str) -> Slot {
        Arc::clone(self.map.lock().expect("live map").entry(key.to_string()).or_default())
    }

    /// Drop `key` from memory (a finished or deleted session takes no more lines).
    pub fn forget(&self, key: &str) {
        self.map.lock().expect("live map").remove(key);
    }

    /// Empty `key`'s slot under its lock, then drop it.
    pub async fn clear(&self, key: &str) {
        let entry = self.map.lock().expect("live map").get(key).cloned();
        if let Some(entry) = entry {
            *entry.lock().await = None;
        }
        self.forget(key);
    }

    async fn entry<T>(
        &self,
        key: &str,
        reread: bool,
        f: impl AsyncFnOnce(&mut Live) -> Result<T, AppError>,
    ) -> Result<T, AppError> {
        AppError::check_key(key)?;
        let entry = {
            let mut map = self.map.lock().expect("live map");
            if map.len() > 50_000 {
                map.retain(|_, v| Arc::strong_count(v) > 1);
            }
            Arc::clone(map.entry(key.to_string()).or_default())
        };
        let mut guard = entry.lock().await;
        if guard.is_none() || reread {
            let Some(row) = self.store.session(key).await? else {
                *guard = None;
                drop(guard);
                self.forget(key);
                return Err(AppError::unknown_session());
            };
            match guard.as_mut() {
                // The cache is current: only the row's other columns may have
                // moved on (answers, finishing), so it is replaced.
                Some(live) if live.row.id == row.id && live.row.stored == row.stored => live.row = row,
                _ => *guard = Some(self.rebuild(row).await?),
            }
        }
        let live = guard.as_mut().expect("loaded");
        f(live).await
    }

    /// Read `live`'s row again and rebuild its state from the stored log
    /// (after another request appended first).
    pub async fn reload(&self, live: &mut Live) -> Result<(), AppError> {
        let Some(row) = self.store.session(&live.row.session).await? else {
            return Err(AppError::unknown_session());
        };
        *live = self.rebuild(row).await?;
        Ok(())
    }

    async fn rebuild(&self, row: SessionRow) -> Result<Live, AppError> {
        let kitchen = self.versions.find(&self.store, &row.tables_hash).await?.map(|v| Arc::clone(v.kitchen()));
        let mut live = Live { session: None, events: EventCheck::default(), kitchen, row };
        let Some(kitchen) = live.kitchen.as_ref().filter(|_| live.row.stored > 0) else { return Ok(live) };
        let lines = self.store.lines(&live.row.session, 0, live.row.stored).await?;
        let log = kitchen::Log::from_jsonl(&lines.join("\n")).map_err(AppError::internal)?;
        let (session, events) = kitchen::replay_session(kitchen, &log).map_err(AppError::internal)?;
        live.events = events;
        live.session = Some(session);
        Ok(live)
    }
}

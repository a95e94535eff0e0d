//! Sessions being played: the stored row and the kitchen state after its
//! stored lines, held in memory under a per-session lock and rebuilt by
//! replaying the stored log when absent. The memory is a cache: what is
//! stored is the truth. On a database that other instances write to, the
//! row is read again for every request and the state rebuilt when the
//! database holds more than the cache (a participant whose requests reach
//! several instances).

use std::sync::Arc;

use kitchen::{EventCheck, Options, Session};

use crate::AppState;
use crate::error::AppError;
use crate::store::{Progress, SessionRow};

type Shared = Arc<AppState>;

/// A session being played: what is stored, and the kitchen state after it.
pub struct Live {
    /// The row as stored.
    pub row: SessionRow,
    /// The replayed session after the last stored step (once the header is stored).
    pub session: Option<Session>,
    /// Pauses, times and the end line, as checked so far.
    pub events: EventCheck,
}

impl Live {
    /// The replay results after the stored lines.
    pub fn progress(&self, duration_ms: Option<f64>) -> Progress {
        self.session
            .as_ref()
            .map_or_else(Progress::default, |s| Progress::of(&s.state().counters, duration_ms, &self.events))
    }
}

/// The session options the study requires of every log.
pub fn expected_options(state: &AppState) -> Options {
    Options { duration_s: state.study.duration_s, ..Options::default() }
}

/// A session key is 32 lower-case hex digits; anything else is unknown.
pub fn check_key(key: &str) -> Result<(), AppError> {
    if key.len() == 32 && key.bytes().all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase()) {
        Ok(())
    } else {
        Err(AppError::unknown_session())
    }
}

/// Load a live session (replaying its stored log) or find it in memory; runs `f` under its lock.
/// On a shared database the row is read again first.
pub async fn with_live<T>(
    state: &Shared,
    key: &str,
    f: impl AsyncFnOnce(&mut Live) -> Result<T, AppError>,
) -> Result<T, AppError> {
    live_entry(state, key, state.store.shared(), f).await
}

/// [`with_live`] that trusts a cached entry without reading the row: for
/// log batches, whose append checks the stored count itself (a stale cache
/// shows as `Appended::Moved` or a gap, and the caller reloads).
pub async fn with_live_optimistic<T>(
    state: &Shared,
    key: &str,
    f: impl AsyncFnOnce(&mut Live) -> Result<T, AppError>,
) -> Result<T, AppError> {
    live_entry(state, key, false, f).await
}

async fn live_entry<T>(
    state: &Shared,
    key: &str,
    reread: bool,
    f: impl AsyncFnOnce(&mut Live) -> Result<T, AppError>,
) -> Result<T, AppError> {
    check_key(key)?;
    let entry = {
        let mut map = state.live.lock().expect("live map");
        if map.len() > 50_000 {
            map.retain(|_, v| Arc::strong_count(v) > 1);
        }
        Arc::clone(map.entry(key.to_string()).or_default())
    };
    let mut guard = entry.lock().await;
    if guard.is_none() || reread {
        let Some(row) = state.store.session(key).await? else {
            *guard = None;
            drop(guard);
            state.live.lock().expect("live map").remove(key);
            return Err(AppError::unknown_session());
        };
        match guard.as_mut() {
            // The cache is current: only the row's other columns may have
            // moved on (answers, finishing), so it is replaced.
            Some(live) if live.row.id == row.id && live.row.stored == row.stored => live.row = row,
            _ => *guard = Some(rebuild(state, row).await?),
        }
    }
    let live = guard.as_mut().expect("loaded");
    f(live).await
}

/// Read `live`'s row again and rebuild its state from the stored log (after
/// another request appended first).
pub async fn reload(state: &Shared, live: &mut Live) -> Result<(), AppError> {
    let Some(row) = state.store.session(&live.row.session).await? else {
        return Err(AppError::unknown_session());
    };
    *live = rebuild(state, row).await?;
    Ok(())
}

async fn rebuild(state: &Shared, row: SessionRow) -> Result<Live, AppError> {
    let mut live = Live { session: None, events: EventCheck::default(), row };
    if live.row.stored == 0 || live.row.tables_hash != state.kitchen.tables().content_hash {
        return Ok(live);
    }
    let lines = state.store.lines(&live.row.session, 0, live.row.stored).await?;
    let log = kitchen::Log::from_jsonl(&lines.join("\n")).map_err(AppError::internal)?;
    let (session, events) = kitchen::replay_session(&state.kitchen, &log).map_err(AppError::internal)?;
    live.events = events;
    live.session = Some(session);
    Ok(live)
}

//! What the rooms of an instance need of the study server, and nothing
//! more: storage, the study's id, conditions and room rules, the per-human
//! index of the tables, the options every room runs with, and the signal
//! that the server stops. The lobby and each room's task hold this, never
//! the server's whole state.

use std::sync::Arc;

use kitchen::Condition;
use kitchen::crowd::{CrowdOptions, Duty, Priority};
use study::RoomRules;
use tokio::sync::watch;

use store::Store;

/// The rooms' share of the server.
pub struct RoomCtx {
    /// Storage.
    pub store: Store,
    /// The study's id.
    pub study: String,
    /// The study's conditions (a room's is balanced over them).
    pub conditions: Vec<Condition>,
    /// The study's room rules.
    pub rules: RoomRules,
    /// The study's scenario versions: a room plays the one it was made
    /// with (its `tables_hash`), a new room the current one.
    pub versions: Arc<crate::versions::Versions>,
    /// The options every room runs with (the session's length among them).
    pub options: CrowdOptions,
    /// Turns true when the server stops: room tasks and the lobby end (stored rounds stay as they are).
    pub stopping: watch::Receiver<bool>,
    /// The study's `[outcomes.room-failed]`: the code a room's participants
    /// get when its stored log does not replay.
    pub room_failed: Option<study::Completion>,
    /// This instance's id on a shared database (rooms' runner and lease,
    /// the lobby's rows); `None` on SQLite, where one instance runs everything.
    pub instance: Option<String>,
}

/// The options rooms run with: the study's session options, the nearest
/// human first where the split orders differ (it costs nothing against the
/// central controller, measured in `adviser simulate`), every capable
/// human asked to meet a duty; the sentences in `language` (a room study
/// runs in one language).
pub fn room_options(duration_s: u32, language: kitchen::words::Language) -> CrowdOptions {
    CrowdOptions {
        base: kitchen::Options { duration_s, language, ..kitchen::Options::default() },
        priority: Priority::Nearest,
        duty: Duty::Every,
    }
}

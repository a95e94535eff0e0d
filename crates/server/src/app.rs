//! The server's shared state: what every handler may read, built once at
//! start. Handlers take it as `State<Arc<AppState>>`; the parts that live
//! below the handlers (live sessions, rooms, storage) are built from their
//! own pieces and never see this struct.

use std::path::PathBuf;
use std::sync::Arc;

use study::Study;

use crate::live::LiveSessions;
use crate::pilot::PilotKey;
use crate::ratelimit::Limiter;
use crate::rooms::Rooms;
use crate::versions::Versions;
use store::Store;

/// Everything the handlers share.
pub struct AppState {
    /// The study.
    pub study: Study,
    /// The versions of the study's scenario: the current one for new
    /// sessions, each session's own by its tables hash.
    pub versions: Arc<Versions>,
    /// Storage.
    pub store: Store,
    /// SHA-256 of the researcher token (re-read on a shared database).
    pub token_sha256: crate::token::TokenHash,
    /// The built game.
    pub web: PathBuf,
    /// The built book (`cargo xtask docs`), served at `/docs`.
    pub docs: PathBuf,
    /// The data folder (researcher token, temporary export copies).
    pub data: PathBuf,
    /// Sessions being played, checked against their replayed state.
    pub live: LiveSessions,
    /// Signs and checks pilot links.
    pub pilot: PilotKey,
    /// Session creations per client address.
    pub session_limit: Limiter,
    /// The reverse proxies whose forwarding headers give the client's address.
    pub proxies: study::proxies::TrustedProxies,
    /// The path everything is served under (`/burger`), or empty for the root.
    pub base_path: String,
    /// The rooms and lobby of a study with several humans per game.
    pub rooms: Option<Arc<Rooms>>,
    /// Set when the server stops: room tasks and the lobby end (stored rounds stay as they are).
    pub stopping: tokio::sync::watch::Sender<bool>,
}

impl AppState {
    /// Stop the rooms and the lobby of this instance (what a restart does to
    /// them: they go on from their stored logs in the next process).
    pub fn shutdown(&self) {
        self.stopping.send_replace(true);
    }
}

//! What an instance on a shared database (PostgreSQL) holds for its rooms:
//! the database's coordination calls, its own id, and its relay to the
//! other instances ([`super::shared`] is how the rooms use them).

use std::sync::Arc;

use study::ids::now_ms;
use study::rows::Claim;

use super::relay::Relay;

/// How long a lease lasts unless renewed (renewed every second).
pub const LEASE_MS: i64 = 5_000;

/// A lobby row not refreshed for this long is a participant who left (its
/// instance stopped or lost it).
pub(super) const LIVE_MS: i64 = 2_000;

/// The most expired rooms one instance takes over per second (so that
/// several instances share a dead one's rooms).
pub(super) const TAKE_PER_SECOND: i64 = 25;

/// The shared database's part of the rooms.
pub(super) struct Shared {
    pub(super) pg: store::PgStore,
    pub(super) me: String,
    pub(super) relay: Arc<Relay>,
}

impl Shared {
    /// This instance (`me`) on `pg`.
    pub(super) fn new(pg: store::PgStore, me: &str) -> Shared {
        let relay = Arc::new(Relay::new(pg.notifier(), me));
        Shared { pg, me: me.to_string(), relay }
    }

    /// Take room `key`'s lease if it is free.
    pub(super) async fn claim(&self, key: &str) -> Result<Claim, store::StoreError> {
        self.pg.claim_room(key, &self.me, now_ms(), LEASE_MS).await
    }

    /// A participant left this instance's lobby.
    pub(super) fn leave(&self, session: &str) {
        let (pg, me, session) = (self.pg.clone(), self.me.clone(), session.to_string());
        tokio::spawn(async move {
            if let Err(e) = pg.lobby_leave(&session, &me).await {
                tracing::warn!("cannot take a participant out of the lobby: {e}");
            }
        });
    }
}

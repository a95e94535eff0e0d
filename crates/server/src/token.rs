//! The researcher token's hash as an instance knows it: read at start, and
//! on a shared database read again now and then, so that a new token made
//! on another instance holds here within seconds.

use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How long an instance on a shared database trusts its copy of the token
/// hash before it reads the database's again: a `--new-token` on another
/// instance reaches this one (and the old token stops working) within it.
pub const TOKEN_REFRESH: Duration = Duration::from_secs(2);

/// The researcher token's hash, as this instance knows it. Alone on its
/// database, the one read at start (only this process changes it); on a
/// shared database, re-read at most every [`TOKEN_REFRESH`] when a check
/// needs it (a database that does not answer within a second keeps the copy).
#[derive(Debug)]
pub struct TokenHash {
    known: Mutex<(String, Instant)>,
    shared: bool,
}

impl TokenHash {
    /// The hash read at start; `shared`: other instances may change it.
    pub fn new(hash: String, shared: bool) -> TokenHash {
        TokenHash { known: Mutex::new((hash, Instant::now())), shared }
    }

    /// The hash to check against now.
    pub async fn current(&self, store: &store::Store) -> String {
        let (hash, at) = self.known.lock().expect("token hash").clone();
        if !self.shared || at.elapsed() < TOKEN_REFRESH {
            return hash;
        }
        let read = tokio::time::timeout(Duration::from_secs(1), store.meta("researcher_token_sha256")).await;
        let fresh = match read {
            Ok(Ok(Some(h))) => h,
            _ => hash, // keep the copy; try again after the next interval
        };
        *self.known.lock().expect("token hash") = (fresh.clone(), Instant::now());
        fresh
    }
}

//! Authorization of the researcher's routes: [`Researcher`], an extractor
//! that checks `Authorization: Bearer TOKEN` against the stored token hash.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::FromRequestParts;
use axum::http::header;
use axum::http::request::Parts;

use crate::app::AppState;
use crate::error::AppError;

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

/// Proof that the request carries the researcher token. A handler that
/// takes one is answered 401 `unauthorized` without it.
#[derive(Clone, Copy, Debug)]
pub struct Researcher;

impl Researcher {
    /// Checks the `Authorization` header against `state`'s token.
    pub async fn check(state: &AppState, headers: &axum::http::HeaderMap) -> Result<Researcher, AppError> {
        let token = headers
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .ok_or_else(AppError::unauthorized)?;
        let h = study::ids::token_hash(token);
        let known = state.token_sha256.current(&state.store).await;
        // Compare without an early exit.
        let same = h.len() == known.len() && h.bytes().zip(known.bytes()).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0;
        if same { Ok(Researcher) } else { Err(AppError::unauthorized()) }
    }
}

impl FromRequestParts<Arc<AppState>> for Researcher {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, state: &Arc<AppState>) -> Result<Researcher, AppError> {
        Researcher::check(state, &parts.headers).await
    }
}

//! Authorization of the researcher's routes: [`Researcher`], an extractor
//! that checks `Authorization: Bearer TOKEN` against the stored token hash.

use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::http::header;
use axum::http::request::Parts;

use crate::app::AppState;
use crate::error::AppError;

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

//! What every arriving participant's request is checked for, whether it
//! makes a session or declines: the ids' text, and the per-address limit on
//! new arrivals (429 `too_many_sessions` with `Retry-After`).

use crate::app::AppState;
use crate::body::text_ok;
use crate::client::ClientAddr;
use crate::error::{AppError, ErrorCode};

/// The participant id and the platform's ids: 1 to 128 characters, no control characters.
pub(crate) fn check_ids(
    participant_id: &str,
    study_id: Option<&str>,
    session_id: Option<&str>,
) -> Result<(), AppError> {
    text_ok("participant_id", participant_id, 128)?;
    for (f, v) in [("study_id", study_id), ("session_id", session_id)] {
        if let Some(v) = v {
            text_ok(f, v, 128)?;
        }
    }
    Ok(())
}

/// Take one arrival from the client's allowance (behind a trusted proxy,
/// the forwarded client's).
pub(crate) fn take_arrival(state: &AppState, client: &ClientAddr) -> Result<(), AppError> {
    if let Some(ip) = client.0
        && let Err(wait) = state.session_limit.take(ip, study::ids::now_ms())
    {
        return Err(AppError::new(
            ErrorCode::TooManySessions,
            format!("too many new sessions from this address; try again in {wait} s"),
        )
        .retry_after(wait));
    }
    Ok(())
}

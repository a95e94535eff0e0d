//! [`JsonBody`]: a JSON request body with the server's refusals and caps.

use axum::extract::{FromRequest, Request};
use axum::http::header;
use serde::de::DeserializeOwned;

use crate::error::{AppError, ErrorCode};

/// Largest body of a log batch (bytes).
pub const MAX_LOG_BODY: usize = 4 << 20;
/// Largest body of any other request (bytes).
pub const MAX_BODY: usize = 64 << 10;
/// Most lines in one batch.
pub const MAX_BATCH_LINES: usize = 2000;
/// Longest log line (bytes).
pub use study::batch::MAX_LINE;
/// A body over its cap is still read (and dropped) up to this size, so the
/// client gets its 413; beyond it the connection is closed.
pub const MAX_DRAIN: usize = 16 << 20;

/// A JSON body with our refusals: 413 over the cap, 400 for bad JSON, 422 for
/// wrong types or unknown fields, 415 without a JSON content type.
pub struct JsonBody<T, const CAP: usize>(pub T);

impl<T: DeserializeOwned, S: Send + Sync, const CAP: usize> FromRequest<S> for JsonBody<T, CAP> {
    type Rejection = AppError;
    async fn from_request(req: Request, _state: &S) -> Result<Self, AppError> {
        let json_type =
            req.headers().get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).is_some_and(|t| {
                t.split(';').next().is_some_and(|m| m.trim().eq_ignore_ascii_case("application/json"))
            });
        if !json_type {
            return Err(AppError::new(
                ErrorCode::UnsupportedMediaType,
                "the body must be JSON (Content-Type: application/json)",
            ));
        }
        // Read up to the cap; past it, keep reading (and dropping) up to
        // MAX_DRAIN so that the client, still sending, gets the 413 instead
        // of a reset connection.
        use http_body_util::BodyExt;
        let hint = req.headers().get(header::CONTENT_LENGTH).and_then(|v| v.to_str().ok()?.parse::<usize>().ok());
        let mut body = req.into_body();
        let mut bytes = Vec::with_capacity(hint.unwrap_or(0).min(CAP));
        let mut seen = 0usize;
        while let Some(frame) = body.frame().await {
            let Ok(frame) = frame else { return Err(AppError::malformed("the body could not be read")) };
            let Ok(data) = frame.into_data() else { continue };
            seen += data.len();
            if seen <= CAP {
                bytes.extend_from_slice(&data);
            } else if seen > MAX_DRAIN {
                break;
            }
        }
        if seen > CAP {
            return Err(too_large(CAP));
        }
        serde_json::from_slice(&bytes).map(JsonBody).map_err(|e| {
            use serde_json::error::Category;
            match e.classify() {
                Category::Data => AppError::invalid(e.to_string()),
                _ => AppError::malformed(e.to_string()),
            }
        })
    }
}

/// 413 `body_too_large` for a cap of `cap` bytes.
pub fn too_large(cap: usize) -> AppError {
    AppError::new(ErrorCode::BodyTooLarge, format!("the body is over {cap} bytes"))
}

/// A text field of a body: 1 to `max` characters, no control characters
/// (422 `invalid_body` naming the field otherwise).
pub(crate) fn text_ok(field: &str, v: &str, max: usize) -> Result<(), AppError> {
    if v.is_empty() || v.chars().count() > max || v.chars().any(char::is_control) {
        return Err(AppError::invalid(format!("`{field}` must be 1 to {max} characters without control characters"))
            .with(serde_json::json!({ "field": field })));
    }
    Ok(())
}

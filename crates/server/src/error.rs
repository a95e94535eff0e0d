//! `AppError`: every refusal the API gives, with its HTTP status and a
//! stable code ([`ErrorCode`]). Bodies are `{"code", "message", ...details}`;
//! internal errors are logged and answered 500 without detail.
//!
//! **Invariant:** an [`ErrorCode`]'s string name never changes once shipped
//! (the participant page and clients match on it); each code has one status.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};

pub use study::codes::ErrorCode;

/// The HTTP status `code` is answered with.
fn status_of(code: ErrorCode) -> StatusCode {
    StatusCode::from_u16(code.http_status()).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR)
}

/// A refusal (4xx) or an internal error (500).
#[derive(Debug)]
pub struct AppError {
    /// HTTP status (the code's).
    pub status: StatusCode,
    /// Stable machine-readable code.
    pub code: ErrorCode,
    /// For people.
    pub message: String,
    /// Extra fields merged into the body (`stored`, `line`, `field`, ...).
    pub details: Value,
    /// Seconds for a `Retry-After` header.
    pub retry_after_s: Option<u64>,
}

impl AppError {
    /// A refusal with the code's status.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> AppError {
        AppError { status: status_of(code), code, message: message.into(), details: Value::Null, retry_after_s: None }
    }

    /// With extra body fields.
    pub fn with(mut self, details: Value) -> AppError {
        self.details = details;
        self
    }

    /// With a `Retry-After` header of `seconds` (also `retry_after_s` in the body).
    pub fn retry_after(mut self, seconds: u64) -> AppError {
        self.retry_after_s = Some(seconds);
        self
    }

    /// 400 `malformed_json`.
    pub fn malformed(message: impl Into<String>) -> AppError {
        AppError::new(ErrorCode::MalformedJson, message)
    }

    /// 422 `invalid_body`.
    pub fn invalid(message: impl Into<String>) -> AppError {
        AppError::new(ErrorCode::InvalidBody, message)
    }

    /// 404 `unknown_session`.
    pub fn unknown_session() -> AppError {
        AppError::new(ErrorCode::UnknownSession, "no such session")
    }

    /// A session key as the server makes them, or 404 `unknown_session`.
    pub fn check_key(key: &str) -> Result<(), AppError> {
        if study::ids::is_session_key(key) { Ok(()) } else { Err(AppError::unknown_session()) }
    }

    /// 401 `unauthorized`.
    pub fn unauthorized() -> AppError {
        AppError::new(ErrorCode::Unauthorized, "this needs the researcher token: Authorization: Bearer TOKEN")
    }

    /// 500, logged with its cause.
    pub fn internal(cause: impl std::fmt::Display) -> AppError {
        tracing::error!("internal error: {cause}");
        AppError::new(ErrorCode::Internal, "internal error")
    }
}

impl From<study::batch::Refusal> for AppError {
    fn from(r: study::batch::Refusal) -> AppError {
        AppError::new(r.code, r.message).with(r.details)
    }
}

impl From<store::StoreError> for AppError {
    fn from(e: store::StoreError) -> AppError {
        if e.unavailable() {
            tracing::warn!("database unavailable: {e}");
            return AppError::new(ErrorCode::StoreUnavailable, "the database cannot be reached just now; send again")
                .retry_after(1);
        }
        AppError::internal(e)
    }
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        let mut body = json!({ "code": self.code.as_str(), "message": self.message });
        if let (Value::Object(b), Value::Object(d)) = (&mut body, self.details) {
            for (k, v) in d {
                b.insert(k, v);
            }
        }
        if let (Some(s), Value::Object(b)) = (self.retry_after_s, &mut body) {
            b.insert("retry_after_s".into(), s.into());
        }
        let mut resp = (self.status, axum::Json(body)).into_response();
        if let Some(s) = self.retry_after_s {
            resp.headers_mut().insert(axum::http::header::RETRY_AFTER, s.into());
        }
        resp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names the participant page and clients match on.
    #[test]
    fn error_code_names_are_stable_and_distinct() {
        let names: Vec<&str> = ErrorCode::ALL.iter().map(|c| c.as_str()).collect();
        assert_eq!(
            names,
            [
                "malformed_json",
                "invalid_body",
                "unsupported_media_type",
                "body_too_large",
                "unknown_session",
                "unauthorized",
                "condition_not_allowed",
                "already_participated",
                "study_full",
                "gap",
                "conflict",
                "finished",
                "log_complete",
                "tables_changed",
                "malformed_line",
                "header_mismatch",
                "replay_mismatch",
                "invalid_answer",
                "incomplete",
                "not_found",
                "not_built",
                "method_not_allowed",
                "pilot_link_invalid",
                "too_many_sessions",
                "internal",
                "store_unavailable",
                "check_required",
                "sound_check_required",
                "session_ended",
                "scenario_invalid",
            ]
        );
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
    }

    #[test]
    fn every_code_but_internal_and_store_unavailable_is_a_client_error() {
        for c in ErrorCode::ALL {
            let server_side = matches!(c, ErrorCode::Internal | ErrorCode::StoreUnavailable);
            assert_eq!(status_of(c).is_client_error(), !server_side, "{c}");
            assert_eq!(status_of(c).is_server_error(), server_side, "{c}");
        }
    }
}

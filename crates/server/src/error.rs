//! `AppError`: every refusal the API gives, with its HTTP status and a
//! stable code. Bodies are `{"code", "message", ...details}`; internal errors
//! are logged and answered 500 without detail.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};

/// A refusal (4xx) or an internal error (500).
#[derive(Debug)]
pub struct AppError {
    /// HTTP status.
    pub status: StatusCode,
    /// Stable machine-readable code (`gap`, `conflict`, `replay_mismatch`, ...).
    pub code: &'static str,
    /// For people.
    pub message: String,
    /// Extra fields merged into the body (`stored`, `line`, `field`, ...).
    pub details: Value,
}

impl AppError {
    /// A refusal.
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> AppError {
        AppError { status, code, message: message.into(), details: Value::Null }
    }

    /// With extra body fields.
    pub fn with(mut self, details: Value) -> AppError {
        self.details = details;
        self
    }

    /// 400 `malformed_json`.
    pub fn malformed(message: impl Into<String>) -> AppError {
        AppError::new(StatusCode::BAD_REQUEST, "malformed_json", message)
    }

    /// 422 `invalid_body`.
    pub fn invalid(message: impl Into<String>) -> AppError {
        AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_body", message)
    }

    /// 404 `unknown_session`.
    pub fn unknown_session() -> AppError {
        AppError::new(StatusCode::NOT_FOUND, "unknown_session", "no such session")
    }

    /// 401 `unauthorized`.
    pub fn unauthorized() -> AppError {
        AppError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            "this needs the researcher token: Authorization: Bearer TOKEN",
        )
    }

    /// 500, logged with its cause.
    pub fn internal(cause: impl std::fmt::Display) -> AppError {
        eprintln!("internal error: {cause}");
        AppError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", "internal error")
    }
}

impl From<crate::store::StoreError> for AppError {
    fn from(e: crate::store::StoreError) -> AppError {
        AppError::internal(e)
    }
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        let mut body = json!({ "code": self.code, "message": self.message });
        if let (Value::Object(b), Value::Object(d)) = (&mut body, self.details) {
            for (k, v) in d {
                b.insert(k, v);
            }
        }
        (self.status, axum::Json(body)).into_response()
    }
}

//! `AppError`: every refusal the API gives, with its HTTP status and a
//! stable code ([`ErrorCode`]). Bodies are `{"code", "message", ...details}`;
//! internal errors are logged and answered 500 without detail.
//!
//! **Invariant:** an [`ErrorCode`]'s string name never changes once shipped
//! (the participant page and clients match on it); each code has one status.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde_json::{Value, json};

/// The stable, machine-readable code of a refusal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// 400: the body is not JSON.
    MalformedJson,
    /// 422: the JSON has wrong types, missing or unknown fields, or bad values.
    InvalidBody,
    /// 415: the body is not declared as JSON.
    UnsupportedMediaType,
    /// 413: the body is over its cap.
    BodyTooLarge,
    /// 404: no such session.
    UnknownSession,
    /// 401: the route needs the researcher token.
    Unauthorized,
    /// 422: the requested condition cannot be chosen.
    ConditionNotAllowed,
    /// 409: this participant finished the study already.
    AlreadyParticipated,
    /// 409: the study has all its participants.
    StudyFull,
    /// 409: a batch starts past the stored lines.
    Gap,
    /// 409: a batch's line differs from the stored one.
    Conflict,
    /// 409: the session is finished.
    Finished,
    /// 409: the log's end line is stored already.
    LogComplete,
    /// 409: the server's tables changed since the session started.
    TablesChanged,
    /// 422: a log line is not a log line.
    MalformedLine,
    /// 422: the log header does not match the session.
    HeaderMismatch,
    /// 422: a step differs from its replay.
    ReplayMismatch,
    /// 422: a questionnaire answer is invalid.
    InvalidAnswer,
    /// 409: the session cannot finish yet.
    Incomplete,
    /// 404: no such route or file.
    NotFound,
    /// 404: the game is not built.
    NotBuilt,
    /// 405: the route does not take this method.
    MethodNotAllowed,
    /// 403: a pilot link whose token does not sign its condition.
    PilotLinkInvalid,
    /// 429: too many sessions from one address; `Retry-After` says when to try again.
    TooManySessions,
    /// 500: an internal error (logged).
    Internal,
    /// 503: the database cannot be reached just now (PostgreSQL restarting,
    /// a network failure); nothing was stored, `Retry-After` says when to
    /// send again.
    StoreUnavailable,
}

impl ErrorCode {
    /// Every code, in declaration order.
    pub const ALL: [ErrorCode; 26] = [
        ErrorCode::MalformedJson,
        ErrorCode::InvalidBody,
        ErrorCode::UnsupportedMediaType,
        ErrorCode::BodyTooLarge,
        ErrorCode::UnknownSession,
        ErrorCode::Unauthorized,
        ErrorCode::ConditionNotAllowed,
        ErrorCode::AlreadyParticipated,
        ErrorCode::StudyFull,
        ErrorCode::Gap,
        ErrorCode::Conflict,
        ErrorCode::Finished,
        ErrorCode::LogComplete,
        ErrorCode::TablesChanged,
        ErrorCode::MalformedLine,
        ErrorCode::HeaderMismatch,
        ErrorCode::ReplayMismatch,
        ErrorCode::InvalidAnswer,
        ErrorCode::Incomplete,
        ErrorCode::NotFound,
        ErrorCode::NotBuilt,
        ErrorCode::MethodNotAllowed,
        ErrorCode::PilotLinkInvalid,
        ErrorCode::TooManySessions,
        ErrorCode::Internal,
        ErrorCode::StoreUnavailable,
    ];

    /// The stable name sent as `code`.
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorCode::MalformedJson => "malformed_json",
            ErrorCode::InvalidBody => "invalid_body",
            ErrorCode::UnsupportedMediaType => "unsupported_media_type",
            ErrorCode::BodyTooLarge => "body_too_large",
            ErrorCode::UnknownSession => "unknown_session",
            ErrorCode::Unauthorized => "unauthorized",
            ErrorCode::ConditionNotAllowed => "condition_not_allowed",
            ErrorCode::AlreadyParticipated => "already_participated",
            ErrorCode::StudyFull => "study_full",
            ErrorCode::Gap => "gap",
            ErrorCode::Conflict => "conflict",
            ErrorCode::Finished => "finished",
            ErrorCode::LogComplete => "log_complete",
            ErrorCode::TablesChanged => "tables_changed",
            ErrorCode::MalformedLine => "malformed_line",
            ErrorCode::HeaderMismatch => "header_mismatch",
            ErrorCode::ReplayMismatch => "replay_mismatch",
            ErrorCode::InvalidAnswer => "invalid_answer",
            ErrorCode::Incomplete => "incomplete",
            ErrorCode::NotFound => "not_found",
            ErrorCode::NotBuilt => "not_built",
            ErrorCode::MethodNotAllowed => "method_not_allowed",
            ErrorCode::PilotLinkInvalid => "pilot_link_invalid",
            ErrorCode::TooManySessions => "too_many_sessions",
            ErrorCode::Internal => "internal",
            ErrorCode::StoreUnavailable => "store_unavailable",
        }
    }

    /// The HTTP status the code is answered with.
    pub fn status(self) -> StatusCode {
        match self {
            ErrorCode::MalformedJson => StatusCode::BAD_REQUEST,
            ErrorCode::Unauthorized => StatusCode::UNAUTHORIZED,
            ErrorCode::UnknownSession | ErrorCode::NotFound | ErrorCode::NotBuilt => StatusCode::NOT_FOUND,
            ErrorCode::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ErrorCode::PilotLinkInvalid => StatusCode::FORBIDDEN,
            ErrorCode::TooManySessions => StatusCode::TOO_MANY_REQUESTS,
            ErrorCode::BodyTooLarge => StatusCode::PAYLOAD_TOO_LARGE,
            ErrorCode::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ErrorCode::InvalidBody
            | ErrorCode::ConditionNotAllowed
            | ErrorCode::MalformedLine
            | ErrorCode::HeaderMismatch
            | ErrorCode::ReplayMismatch
            | ErrorCode::InvalidAnswer => StatusCode::UNPROCESSABLE_ENTITY,
            ErrorCode::AlreadyParticipated
            | ErrorCode::StudyFull
            | ErrorCode::Gap
            | ErrorCode::Conflict
            | ErrorCode::Finished
            | ErrorCode::LogComplete
            | ErrorCode::TablesChanged
            | ErrorCode::Incomplete => StatusCode::CONFLICT,
            ErrorCode::Internal => StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::StoreUnavailable => StatusCode::SERVICE_UNAVAILABLE,
        }
    }
}

impl std::fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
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
        AppError { status: code.status(), code, message: message.into(), details: Value::Null, retry_after_s: None }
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
            assert_eq!(c.status().is_client_error(), !server_side, "{c}");
            assert_eq!(c.status().is_server_error(), server_side, "{c}");
        }
    }
}

//! The stable codes of every refusal the study server gives, with the HTTP
//! status each is answered with (as a number: this crate knows no HTTP).
//!
//! **Invariant:** an [`ErrorCode`]'s string name never changes once shipped
//! (the participant page and clients match on it); each code has one status.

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
    /// 409: the comprehension check comes before the game.
    CheckRequired,
    /// 409: the sound check comes before the game (the `sound` condition).
    SoundCheckRequired,
    /// 409: the session has ended without finishing (it failed the
    /// comprehension check or timed out); the body's `ending` says how.
    SessionEnded,
    /// 503: the database cannot be reached just now (PostgreSQL restarting,
    /// a network failure); nothing was stored, `Retry-After` says when to
    /// send again.
    StoreUnavailable,
    /// 422: a published scenario does not parse, is unrealizable, over a
    /// limit, or does not fit the study (the body's `message` says where).
    ScenarioInvalid,
}

impl ErrorCode {
    /// Every code, in declaration order.
    pub const ALL: [ErrorCode; 30] = [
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
        ErrorCode::CheckRequired,
        ErrorCode::SoundCheckRequired,
        ErrorCode::SessionEnded,
        ErrorCode::ScenarioInvalid,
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
            ErrorCode::CheckRequired => "check_required",
            ErrorCode::SoundCheckRequired => "sound_check_required",
            ErrorCode::SessionEnded => "session_ended",
            ErrorCode::ScenarioInvalid => "scenario_invalid",
        }
    }

    /// What the refusal means to a client, for the book's reference.
    pub fn meaning(self) -> &'static str {
        match self {
            ErrorCode::MalformedJson => "The body is not JSON.",
            ErrorCode::InvalidBody => "The JSON has wrong types, missing or unknown fields, or bad values.",
            ErrorCode::UnsupportedMediaType => "The body is not sent as `application/json`.",
            ErrorCode::BodyTooLarge => "The body is over its route's cap.",
            ErrorCode::UnknownSession => "No session has this key.",
            ErrorCode::Unauthorized => "The route needs `Authorization: Bearer TOKEN` with the researcher token.",
            ErrorCode::ConditionNotAllowed => "The requested condition is not one of the study's.",
            ErrorCode::AlreadyParticipated => "This participant id has finished the study already.",
            ErrorCode::StudyFull => "The study has `max_participants`.",
            ErrorCode::Gap => "A batch of log lines starts past the lines stored; send the missing ones first.",
            ErrorCode::Conflict => "A line of the batch differs from the one stored at its place.",
            ErrorCode::Finished => "The session is finished.",
            ErrorCode::LogComplete => "The log's end line is stored already.",
            ErrorCode::TablesChanged => "The server's advice tables changed since the session started.",
            ErrorCode::MalformedLine => "A log line is not a log line.",
            ErrorCode::HeaderMismatch => "The log's header does not match the session.",
            ErrorCode::ReplayMismatch => "A step differs from the server's replay of it.",
            ErrorCode::InvalidAnswer => "A questionnaire or check answer is not valid for its item.",
            ErrorCode::Incomplete => "The session cannot finish yet (the log or the questionnaire is missing).",
            ErrorCode::NotFound => "No such route or file.",
            ErrorCode::NotBuilt => "The game (or the book) is not built: run `cargo xtask web` (`cargo xtask docs`).",
            ErrorCode::MethodNotAllowed => "The route does not take this method.",
            ErrorCode::PilotLinkInvalid => "A pilot link whose token does not sign its condition.",
            ErrorCode::TooManySessions => {
                "Too many new sessions from one address; `Retry-After` says when to try again."
            }
            ErrorCode::Internal => "An internal error (logged with its cause).",
            ErrorCode::StoreUnavailable => {
                "The database cannot be reached just now; nothing was stored, `Retry-After` says when to send again."
            }
            ErrorCode::CheckRequired => "The comprehension check comes before the game.",
            ErrorCode::SoundCheckRequired => "The sound check comes before the game (the `sound` condition).",
            ErrorCode::SessionEnded => "The session has ended without finishing; the body's `ending` says how.",
            ErrorCode::ScenarioInvalid => {
                "A published scenario does not parse, is unrealizable, is over a limit or does not fit the study."
            }
        }
    }

    /// The HTTP status the code is answered with.
    pub fn http_status(self) -> u16 {
        match self {
            ErrorCode::MalformedJson => 400,
            ErrorCode::Unauthorized => 401,
            ErrorCode::UnknownSession | ErrorCode::NotFound | ErrorCode::NotBuilt => 404,
            ErrorCode::MethodNotAllowed => 405,
            ErrorCode::PilotLinkInvalid => 403,
            ErrorCode::TooManySessions => 429,
            ErrorCode::BodyTooLarge => 413,
            ErrorCode::UnsupportedMediaType => 415,
            ErrorCode::InvalidBody
            | ErrorCode::ConditionNotAllowed
            | ErrorCode::MalformedLine
            | ErrorCode::HeaderMismatch
            | ErrorCode::ReplayMismatch
            | ErrorCode::InvalidAnswer
            | ErrorCode::ScenarioInvalid => 422,
            ErrorCode::AlreadyParticipated
            | ErrorCode::StudyFull
            | ErrorCode::Gap
            | ErrorCode::Conflict
            | ErrorCode::Finished
            | ErrorCode::LogComplete
            | ErrorCode::TablesChanged
            | ErrorCode::Incomplete
            | ErrorCode::CheckRequired
            | ErrorCode::SoundCheckRequired
            | ErrorCode::SessionEnded => 409,
            ErrorCode::Internal => 500,
            ErrorCode::StoreUnavailable => 503,
        }
    }
}

impl std::fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_has_a_distinct_name_and_a_refusal_or_error_status() {
        let mut names: Vec<&str> = ErrorCode::ALL.iter().map(|c| c.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), ErrorCode::ALL.len());
        assert!(ErrorCode::ALL.iter().all(|c| (400..600).contains(&c.http_status())));
    }
}

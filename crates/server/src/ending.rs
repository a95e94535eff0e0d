//! How a participant's part ends when it does not simply finish: declined
//! consent (`POST /api/declines`), the study's time limit, a partner lost
//! in a room; and the ending a page shows (the outcome, its message, its
//! code and redirect from the study file's `[outcomes]`).

use std::sync::Arc;

use axum::Json;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use kitchen::words::Language;
use serde::Deserialize;
use serde_json::{Value, json};
use study::ids::{fresh_code, now_ms};
use study::outcome::Outcome;

use crate::app::AppState;
use crate::body::JsonBody;
use crate::client::ClientAddr;
use crate::error::{AppError, ErrorCode};
use crate::live::Live;
use store::{DeclineRow, SessionRow};

/// What a page shows at an ending: the outcome, its message, the code (if
/// the outcome has one) and the redirect (if the study file gives one); the
/// message in the participant's language `lang`.
pub(crate) fn ending_json(state: &AppState, outcome: Outcome, code: Option<&str>, lang: Language) -> Value {
    let redirect = code.and_then(|c| state.study.redirect_for(outcome, c));
    json!({
        "outcome": outcome.name(),
        "message": state.study.texts(lang).outcome(outcome),
        "completion_code": code,
        "redirect": redirect,
    })
}

/// The ending of a session that ended without finishing (failed the check,
/// timed out), if it did.
pub(crate) fn ended_early(state: &AppState, row: &SessionRow) -> Option<Value> {
    match row.outcome {
        Some(o @ (Outcome::FailedCheck | Outcome::CannotTakePart | Outcome::TimedOut | Outcome::RoomFailed))
            if row.finished_ms.is_none() =>
        {
            Some(ending_json(state, o, row.completion_code.as_deref(), row.language))
        }
        _ => None,
    }
}

/// End `live` as timed out if it is open and past the study's time limit.
pub(crate) async fn expire(state: &AppState, live: &mut Live) -> Result<(), AppError> {
    let row = &live.row;
    if row.finished_ms.is_some() || row.outcome.is_some() {
        return Ok(());
    }
    let now = now_ms();
    if !state.study.timed_out(row.created_ms, now) {
        return Ok(());
    }
    let code = state.study.code_for(Outcome::TimedOut, &fresh_code());
    if state.store.end_as(&row.session, Outcome::TimedOut, code.clone(), now).await? {
        live.row.outcome = Some(Outcome::TimedOut);
        live.row.outcome_ms = Some(now);
        live.row.completion_code = code;
        live.row.last_seen_ms = now;
    } else if let Some(fresh) = state.store.session(&row.session).await? {
        // Another request (or instance) ended it first: take what is stored.
        live.row = fresh;
    }
    Ok(())
}

/// Refuse a participant's write to a session that ended without finishing
/// (after ending it if its time is up): 409 `session_ended` with the ending.
pub(crate) async fn refuse_if_ended(state: &AppState, live: &mut Live) -> Result<(), AppError> {
    expire(state, live).await?;
    match ended_early(state, &live.row) {
        Some(ending) => Err(AppError::new(
            ErrorCode::SessionEnded,
            format!("the session has ended ({})", ending["outcome"].as_str().unwrap_or("")),
        )
        .with(json!({ "ending": ending }))),
        None => Ok(()),
    }
}

/// Whether a partner of the room that `session` played in left, so that a
/// bot took a seat that a participant had held: any stored round in which a
/// participant's seat other than this one was played by the bot.
pub(crate) async fn partner_lost(state: &AppState, session: &str) -> Result<bool, AppError> {
    let Some(room) = state.store.room_of(session).await? else { return Ok(false) };
    let partners: Vec<usize> = room
        .seats
        .iter()
        .filter(|s| s.session.as_deref().is_some_and(|k| k != session) || s.participant_id == "withdrawn")
        .map(|s| s.seat as usize)
        .collect();
    if partners.is_empty() {
        return Ok(false);
    }
    let lines = state.store.room_lines(room.id).await?;
    let log = kitchen::crowd::CrowdLog::from_jsonl(&lines.join("\n")).map_err(AppError::internal)?;
    Ok(log.steps.iter().any(|step| {
        partners.iter().any(|&p| step.seats.get(p).is_some_and(|s| s.controller == kitchen::crowd::Controller::Bot))
    }))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DeclineBody {
    participant_id: String,
    study_id: Option<String>,
    session_id: Option<String>,
    condition: Option<String>,
    pilot: Option<String>,
    /// The page's language (one of the study's; another gives the default).
    language: Option<String>,
}

/// `POST /api/declines`: a participant did not agree on the consent page.
/// No session is made; the decline is stored with its ids (for the funnel
/// and `declines.csv`), and the study's `[outcomes.declined]` code given.
pub(crate) async fn post_decline(
    State(state): State<Arc<AppState>>,
    client: ClientAddr,
    headers: HeaderMap,
    JsonBody(body): JsonBody<DeclineBody, { crate::body::MAX_BODY }>,
) -> Result<Response, AppError> {
    crate::arrival::check_ids(&body.participant_id, body.study_id.as_deref(), body.session_id.as_deref())?;
    crate::arrival::take_arrival(&state, &client)?;
    // A pilot link's decline is a pilot's (its token must sign its condition).
    let pilot = match (&body.condition, &body.pilot) {
        (Some(c), Some(token)) => {
            let cond: kitchen::Condition = c.parse().map_err(|e: kitchen::UnknownCondition| {
                AppError::invalid(e.to_string()).with(json!({ "field": "condition" }))
            })?;
            if !state.pilot.verify(&state.study.id, cond, token) {
                return Err(AppError::new(ErrorCode::PilotLinkInvalid, "this pilot link is not valid")
                    .with(json!({ "field": "pilot" })));
            }
            true
        }
        _ => false,
    };
    let code = state.study.code_for(Outcome::Declined, &fresh_code());
    let ua = headers.get(header::USER_AGENT).and_then(|v| v.to_str().ok()).unwrap_or("");
    state
        .store
        .decline(DeclineRow {
            id: 0,
            study: state.study.id.clone(),
            participant_id: body.participant_id,
            platform_study_id: body.study_id,
            platform_session_id: body.session_id,
            user_agent: ua.chars().take(512).collect(),
            created_ms: now_ms(),
            pilot,
            completion_code: code.clone(),
        })
        .await?;
    let lang = state.study.language_for(body.language.as_deref());
    let ending = ending_json(&state, Outcome::Declined, code.as_deref(), lang);
    Ok((StatusCode::CREATED, Json(json!({ "ending": ending }))).into_response())
}

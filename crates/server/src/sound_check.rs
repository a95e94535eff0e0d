//! The `sound` condition's sound check before the game
//! (`GET`/`POST /api/sessions/{key}/sound-check`): the tones the page plays
//! at the session's next try, and the grading of each try. A wrong count
//! uses a try; when the study's `sound_check_tries` are used up the session
//! ends as `cannot-take-part`, with that outcome's code. Until a try is
//! right, log lines and the room socket are refused
//! (`sound_check_required`).

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use serde::Deserialize;
use serde_json::{Value, json};
use study::ids::{fresh_code, now_ms};
use study::outcome::Outcome;
use study::sound_check::{MAX_TONES, Try, take_try, tones, tries_left};

use crate::app::AppState;
use crate::body::{JsonBody, MAX_BODY};
use crate::ending::{ending_json, refuse_if_ended};
use crate::error::{AppError, ErrorCode};
use crate::live::Live;
use store::SessionRow;

/// Whether `row` still has to hear the sound check before it plays.
pub(crate) fn sound_pending(state: &AppState, row: &SessionRow) -> bool {
    state.study.sound_check_for(row.condition).is_some() && row.sound.as_ref().is_none_or(|c| c.heard != Some(true))
}

/// The session's sound check as the page needs it (`None`: it has none).
pub(crate) fn sound_json(state: &AppState, row: &SessionRow) -> Option<Value> {
    let tries = state.study.sound_check_for(row.condition)?;
    let made = row.sound.as_ref().map_or(0, |c| c.tries);
    let (hz, ms) = kitchen::signals::CHECK_TONE;
    Some(json!({
        "heard": row.sound.as_ref().is_some_and(|c| c.heard == Some(true)),
        "tries": tries,
        "tries_left": tries_left(row.sound.as_ref(), tries),
        "tones": tones(row.seed, made),
        "max_tones": MAX_TONES,
        "tone_hz": hz,
        "tone_ms": ms,
        "gap_ms": kitchen::signals::CHECK_GAP_MS,
    }))
}

fn tries_of(state: &AppState, row: &SessionRow) -> Result<u32, AppError> {
    state.study.sound_check_for(row.condition).ok_or_else(|| {
        AppError::new(ErrorCode::NotFound, "this session has no sound check (its condition is not sound)")
    })
}

/// `GET /api/sessions/{key}/sound-check`: the tones of the next try and
/// where the session stands.
pub(crate) async fn get_sound_check(
    State(state): State<Arc<AppState>>,
    Path(key): Path<String>,
) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    state
        .live
        .with(&key, async move |live: &mut Live| {
            refuse_if_ended(&s, live).await?;
            tries_of(&s, &live.row)?;
            Ok(Json(sound_json(&s, &live.row).unwrap_or(Value::Null)))
        })
        .await
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SoundBody {
    /// How many tones the participant heard (0: none).
    answer: u32,
    /// The page's audio state (`running`), or why audio could not start.
    audio: String,
}

/// `POST /api/sessions/{key}/sound-check`: grade one try. Right: the game
/// may start. Wrong with tries left: the next try's tones. Wrong at the
/// last try: the session ends as `cannot-take-part`, with that outcome's code.
pub(crate) async fn post_sound_check(
    State(state): State<Arc<AppState>>,
    Path(key): Path<String>,
    JsonBody(body): JsonBody<SoundBody, MAX_BODY>,
) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    state
        .live
        .with(&key, async move |live: &mut Live| {
            refuse_if_ended(&s, live).await?;
            let tries = tries_of(&s, &live.row)?;
            if live.row.sound.as_ref().is_some_and(|c| c.heard == Some(true)) {
                return Ok(Json(sound_json(&s, &live.row).unwrap_or(Value::Null)));
            }
            if live.row.finished_ms.is_some() {
                return Err(AppError::new(ErrorCode::Finished, "the session is finished"));
            }
            let made = live.row.sound.as_ref().map_or(0, |c| c.tries);
            let t = Try { tones: tones(live.row.seed, made), answer: body.answer, audio: body.audio };
            let record = take_try(live.row.sound.as_ref(), tries, t).map_err(|e| {
                let field = if matches!(e, study::sound_check::SoundCheckError::Audio) { "audio" } else { "answer" };
                AppError::new(ErrorCode::InvalidAnswer, e.to_string()).with(json!({ "field": field }))
            })?;
            let ends = record.heard == Some(false);
            let code = ends.then(|| s.study.code_for(Outcome::CannotTakePart, &fresh_code())).flatten();
            let now = now_ms();
            if !s.store.save_sound(&live.row.session, record.clone(), code.clone(), now).await? {
                return Err(AppError::unknown_session());
            }
            live.row.sound = Some(record);
            live.row.last_seen_ms = now;
            let mut v = sound_json(&s, &live.row).unwrap_or(Value::Null);
            if ends {
                live.row.outcome = Some(Outcome::CannotTakePart);
                live.row.outcome_ms = Some(now);
                live.row.completion_code = code.clone();
                v["ending"] = ending_json(&s, Outcome::CannotTakePart, code.as_deref(), live.row.language);
            }
            Ok(Json(v))
        })
        .await
}

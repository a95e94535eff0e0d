//! The participant API: sessions (created with balanced assignment,
//! resumed), log batches (checked by replay before they are stored), the
//! questionnaire, finishing, and withdrawal by the researcher.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use kitchen::Condition;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::auth::Researcher;
use crate::body::{JsonBody, too_large};
pub use crate::body::{MAX_BATCH_LINES, MAX_BODY, MAX_DRAIN, MAX_LINE, MAX_LOG_BODY};
use crate::client::ClientAddr;
use crate::error::{AppError, ErrorCode};
pub use crate::live::Live;
use store::{Append, Appended, Created, NewSession, Progress};
use study::batch::{self, Replayed, Rules};
use study::ids::{now_ms, random_hex, random_u64};

use crate::app::AppState;

type Shared = Arc<AppState>;

fn session_json(state: &AppState, row: &store::SessionRow) -> Value {
    json!({
        "session": row.session,
        "participant_id": row.participant_id,
        "condition": row.condition.name(),
        "seed": row.seed,
        "scenario": row.scenario,
        "duration_s": row.duration_s,
        "tables_hash": row.tables_hash,
        "study_id": row.platform_study_id,
        "session_id": row.platform_session_id,
        "stored": row.stored,
        "ended": row.ended,
        "answered": row.answers.is_some(),
        "finished": row.finished_ms.is_some(),
        "playable": state.versions.built(&row.tables_hash).is_some(),
        "tables": format!("tables/{}.json", crate::versions::file_key(&row.tables_hash)),
        "pilot": row.pilot,
        "language": row.language.code(),
        "check": state.study.questionnaire_in(row.language).comprehension.as_ref().map(|c| json!({
            "passed": row.check.as_ref().is_some_and(|k| k.passed == Some(true)),
            "tries": c.tries,
            "tries_left": c.tries.saturating_sub(row.check.as_ref().map_or(0, |k| k.tries)),
        })),
        "sound_check": crate::sound_check::sound_json(state, row),
        "time_left_ms": state.study.time_limit_s.map(|l| (row.created_ms + l as i64 * 1000 - now_ms()).max(0)),
        "ending": crate::ending::ended_early(state, row),
    })
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CreateBody {
    participant_id: String,
    study_id: Option<String>,
    session_id: Option<String>,
    condition: Option<String>,
    /// A pilot link's token (`?pilot=`), signing `condition`.
    pilot: Option<String>,
    /// The page's language (one of the study's; another gives the default).
    language: Option<String>,
}

/// The condition a new session is given (`None`: assigned in balance) and
/// whether it is a pilot session. A pilot link's token must sign its
/// condition (403 otherwise); an unsigned condition is honoured only where
/// the study allows it, and otherwise ignored.
fn assignment(
    study: &study::Study,
    key: &crate::pilot::PilotKey,
    body: &CreateBody,
) -> Result<(Option<Condition>, bool), AppError> {
    let parse = |c: &str| -> Result<Condition, AppError> {
        let cond: Condition = c.parse().map_err(|e: kitchen::UnknownCondition| {
            AppError::invalid(e.to_string()).with(json!({ "field": "condition" }))
        })?;
        if !study.conditions.contains(&cond) {
            return Err(AppError::new(
                ErrorCode::ConditionNotAllowed,
                format!("`{cond}` is not one of the study's conditions"),
            )
            .with(json!({ "field": "condition" })));
        }
        Ok(cond)
    };
    match (&body.condition, &body.pilot) {
        (Some(c), Some(token)) => {
            let cond = parse(c)?;
            if !key.verify(&study.id, cond, token) {
                return Err(AppError::new(
                    ErrorCode::PilotLinkInvalid,
                    "this pilot link is not valid (a new pilot secret was made, or the link was changed)",
                )
                .with(json!({ "field": "pilot" })));
            }
            Ok((Some(cond), true))
        }
        (None, Some(_)) => {
            Err(AppError::invalid("a pilot link names its condition (`condition`)")
                .with(json!({ "field": "condition" })))
        }
        (Some(c), None) if study.allow_condition_override => Ok((Some(parse(c)?), false)),
        // Unsigned, and the study does not take it: assigned as usual.
        (Some(_), None) | (None, None) => Ok((None, false)),
    }
}

pub(crate) async fn create_session(
    State(state): State<Shared>,
    client: ClientAddr,
    headers: HeaderMap,
    JsonBody(body): JsonBody<CreateBody, MAX_BODY>,
) -> Result<Response, AppError> {
    crate::arrival::check_ids(&body.participant_id, body.study_id.as_deref(), body.session_id.as_deref())?;
    let study = &state.study;
    crate::arrival::take_arrival(&state, &client)?;
    let (forced, pilot) = assignment(study, &state.pilot, &body)?;
    let ua = headers.get(header::USER_AGENT).and_then(|v| v.to_str().ok()).unwrap_or("");
    let now = now_ms();
    let current = state.versions.current();
    let created = state
        .store
        .create_session(NewSession {
            session: random_hex(16),
            study: study.id.clone(),
            participant_id: body.participant_id.clone(),
            platform_study_id: body.study_id.clone(),
            platform_session_id: body.session_id.clone(),
            conditions: study.conditions.clone(),
            forced,
            // 53 bits: exact as a JavaScript number.
            seed: random_u64() >> 11,
            tie_break: random_u64(),
            scenario: current.row.scenario.clone(),
            tables_hash: current.hash().to_string(),
            duration_s: study.duration_s,
            user_agent: ua.chars().take(512).collect(),
            now_ms: now,
            abandoned_before_ms: study.abandoned_before(now),
            max_participants: study.max_participants,
            unstarted_before_ms: now - study.unstarted_expire_s as i64 * 1000,
            pilot,
            language: study.language_for(body.language.as_deref()),
        })
        .await?;
    match created {
        Created::New(row) => {
            let mut v = session_json(&state, &row);
            v["resumed"] = false.into();
            Ok((StatusCode::CREATED, Json(v)).into_response())
        }
        Created::Resumed(row) => {
            // Its version built here (begun before a restart, or on another instance).
            state.versions.find(&state.store, &row.tables_hash).await?;
            let mut v = session_json(&state, &row);
            v["resumed"] = true.into();
            Ok((StatusCode::OK, Json(v)).into_response())
        }
        Created::AlreadyParticipated => {
            Err(AppError::new(ErrorCode::AlreadyParticipated, "this participant id has already finished this study"))
        }
        Created::Full => Err(AppError::new(ErrorCode::StudyFull, "the study has all the participants it needs")),
    }
}

pub(crate) async fn get_session(State(state): State<Shared>, Path(key): Path<String>) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    let Json(mut v) = state
        .live
        .with(&key, async move |live: &mut Live| {
            crate::ending::expire(&s, live).await?;
            Ok(Json(session_json(&s, &live.row)))
        })
        .await?;
    if state.rooms.is_some() {
        // A room's participant: where it sits and how far its room is (the rounds it has stored).
        let room = state.store.room_of(&key).await?;
        v["room"] = room.as_ref().map_or(Value::Null, |r| {
            let seat = r.seats.iter().find(|s| s.session.as_deref() == Some(key.as_str())).map_or(0, |s| s.seat);
            json!({
                "room": r.room,
                "seat": seat,
                "status": r.status(),
                "rounds": r.stored.saturating_sub(1 + u32::from(r.ended_ms.is_some())),
            })
        });
    }
    Ok(Json(v))
}

#[derive(Deserialize)]
pub(crate) struct LinesQuery {
    from: Option<u32>,
}

pub(crate) async fn get_log(
    State(state): State<Shared>,
    Path(key): Path<String>,
    Query(q): Query<LinesQuery>,
) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    state
        .live
        .with(&key, async move |live: &mut Live| {
            let from = q.from.unwrap_or(0).min(live.row.stored);
            let lines = s.store.lines(&live.row.session, from, live.row.stored).await?;
            Ok(Json(json!({ "from": from, "stored": live.row.stored, "lines": lines })))
        })
        .await
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LogBody {
    from: u32,
    lines: Vec<String>,
}

/// `POST /api/sessions/{session}/log`: lines from `from` on; the stored ones
/// must agree, the new ones pass [`batch::check_new_lines`] and are stored
/// in one commit before the answer.
pub(crate) async fn post_log(
    State(state): State<Shared>,
    Path(key): Path<String>,
    JsonBody(body): JsonBody<LogBody, MAX_LOG_BODY>,
) -> Result<Json<Value>, AppError> {
    if body.lines.len() > MAX_BATCH_LINES {
        return Err(too_large(MAX_LOG_BODY).with(json!({ "max_lines": MAX_BATCH_LINES })));
    }
    if state.rooms.is_some() {
        return Err(AppError::new(
            ErrorCode::Conflict,
            "this study plays in rooms: moves go over the room socket (/api/room/socket), the server keeps the log",
        ));
    }
    let s = Arc::clone(&state);
    state
        .live
        .with_optimistic(&key, async move |live: &mut Live| {
            crate::ending::refuse_if_ended(&s, live).await?;
            let pending = |row: &store::SessionRow| {
                crate::check::check_pending(&s, row) || crate::sound_check::sound_pending(&s, row)
            };
            if pending(&live.row) && s.store.shared() {
                // Passed on another instance? This one's cache may be behind.
                s.live.reload(live).await?;
            }
            if crate::sound_check::sound_pending(&s, &live.row) {
                return Err(AppError::new(
                    ErrorCode::SoundCheckRequired,
                    "the sound check comes before the game (/api/sessions/{key}/sound-check)",
                ));
            }
            if crate::check::check_pending(&s, &live.row) {
                return Err(AppError::new(
                    ErrorCode::CheckRequired,
                    "the comprehension check comes before the game (/api/sessions/{key}/check)",
                ));
            }
            // A batch is checked against the held state and appended only where
            // the database still holds that many lines. When another request
            // (here or on another instance) appended first, the state is rebuilt
            // from the database and the batch checked again: its lines are then
            // held already (identical: stored once) or differ (409).
            let mut reloaded = false;
            for _ in 0..4 {
                let stored = live.row.stored;
                if body.from > stored && s.store.shared() && !reloaded {
                    // Another instance may hold more than this one's cache.
                    s.live.reload(live).await?;
                    reloaded = true;
                    continue;
                }
                batch::check_start(body.from, stored)?;
                // Lines the server holds already must be identical.
                let overlap = ((stored - body.from) as usize).min(body.lines.len());
                if overlap > 0 {
                    let held = s.store.lines(&live.row.session, body.from, body.from + overlap as u32).await?;
                    batch::check_overlap(body.from, stored, &held, &body.lines)?;
                }
                let new = &body.lines[overlap..];
                if new.is_empty() {
                    return Ok(Json(json!({ "stored": stored })));
                }
                let kitchen = live.kitchen.clone();
                batch::check_open(&live.row, kitchen.as_ref().map_or("", |k| &k.tables().content_hash))?;
                let Some(kitchen) = kitchen else { return Err(AppError::internal("open with no kitchen")) };
                // Check every new line by replay, on a copy of the live state.
                let rules = Rules {
                    kitchen: &kitchen,
                    options: s.study.session_options_in(live.row.language),
                    duration_s: s.study.duration_s,
                };
                let start = Replayed { session: live.session.clone(), events: live.events.clone(), end_ms: None };
                let checked = batch::check_new_lines(&rules, &live.row, start, stored, new)?;
                let added = new.len() as u32;
                let progress = match &checked.session {
                    Some(sess) => Progress::of(&sess.state().counters, checked.end_ms, &checked.events),
                    None => live.progress(None),
                };
                let ended = checked.events.ended;
                let now = now_ms();
                let append = Append {
                    sid: live.row.id,
                    session: live.row.session.clone(),
                    from: stored,
                    lines: new.to_vec(),
                    progress,
                    ended,
                    now_ms: now,
                };
                match s.store.append(append).await? {
                    Appended::Stored => {}
                    Appended::Gone => return Err(AppError::unknown_session()),
                    Appended::Moved { .. } => {
                        s.live.reload(live).await?;
                        reloaded = true;
                        continue;
                    }
                }
                live.session = checked.session;
                live.row.stored = stored + added;
                live.row.ended = ended;
                live.events = checked.events;
                live.row.progress = progress;
                live.row.last_seen_ms = now;
                return Ok(Json(json!({ "stored": live.row.stored })));
            }
            Err(AppError::new(
                ErrorCode::Conflict,
                "other requests keep appending to this session; send the batch again",
            )
            .with(json!({ "stored": live.row.stored })))
        })
        .await
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AnswersBody {
    answers: serde_json::Map<String, Value>,
}

pub(crate) async fn post_questionnaire(
    State(state): State<Shared>,
    Path(key): Path<String>,
    JsonBody(body): JsonBody<AnswersBody, MAX_BODY>,
) -> Result<Json<Value>, AppError> {
    let answers = state
        .study
        .questionnaire
        .validate(&body.answers)
        .map_err(|e| AppError::new(ErrorCode::InvalidAnswer, e.to_string()).with(json!({ "field": e.field })))?;
    let obj: serde_json::Map<String, Value> = answers.iter().map(|(k, v)| (k.clone(), v.json())).collect();
    let text = serde_json::to_string(&obj).expect("answers serialise");
    let s = Arc::clone(&state);
    state
        .live
        .with(&key, async move |live: &mut Live| {
            crate::ending::refuse_if_ended(&s, live).await?;
            if live.row.finished_ms.is_some() {
                if live.row.answers.as_deref() == Some(text.as_str()) {
                    return Ok(Json(json!({ "saved": true })));
                }
                return Err(AppError::new(ErrorCode::Finished, "the session is finished; its answers are final"));
            }
            let now = now_ms();
            if !s.store.save_answers(&live.row.session, text.clone(), now).await? {
                return Err(AppError::unknown_session());
            }
            live.row.answers = Some(text);
            live.row.answers_ms = Some(now);
            Ok(Json(json!({ "saved": true })))
        })
        .await
}

fn finish_json(state: &AppState, row: &store::SessionRow, code: &str) -> Value {
    use study::outcome::Outcome;
    let outcome = if row.outcome == Some(Outcome::PartnerLost) { Outcome::PartnerLost } else { Outcome::Finished };
    let mut v = json!({ "completion_code": code });
    if let Some(r) = state.study.redirect_for(outcome, code) {
        v["redirect"] = r.into();
    }
    v["ending"] = crate::ending::ending_json(state, outcome, Some(code), row.language);
    v
}

pub(crate) async fn post_finish(State(state): State<Shared>, Path(key): Path<String>) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    let r = state
        .live
        .with(&key, async move |live: &mut Live| {
            crate::ending::refuse_if_ended(&s, live).await?;
            if let Some(code) = &live.row.completion_code {
                return Ok(Json(finish_json(&s, &live.row, code)));
            }
            let mut missing = Vec::new();
            if !live.row.ended {
                missing.push("log");
            }
            if live.row.answers.is_none() {
                missing.push("questionnaire");
            }
            if !missing.is_empty() {
                return Err(AppError::new(
                    ErrorCode::Incomplete,
                    format!(
                        "not finished yet: missing {}",
                        missing
                            .iter()
                            .map(|m| if *m == "log" { "the whole log (its end line)" } else { "the questionnaire" })
                            .collect::<Vec<_>>()
                            .join(" and ")
                    ),
                )
                .with(json!({ "missing": missing, "stored": live.row.stored })));
            }
            use study::outcome::Outcome;
            // A room whose partner left (a bot took their seat) ends with its own code, if the study gives one.
            let lost = s.rooms.is_some()
                && s.study.outcomes.contains_key(&Outcome::PartnerLost)
                && crate::ending::partner_lost(&s, &live.row.session).await?;
            let outcome = if lost { Outcome::PartnerLost } else { Outcome::Finished };
            let fresh = study::ids::fresh_code();
            let code = s.study.code_for(outcome, &fresh).unwrap_or(fresh);
            let now = now_ms();
            let stored_outcome = lost.then_some(Outcome::PartnerLost);
            if !s.store.finish(&live.row.session, &code, stored_outcome, now).await? {
                return Err(AppError::unknown_session());
            }
            live.row.finished_ms = Some(now);
            live.row.completion_code = Some(code.clone());
            live.row.outcome = stored_outcome;
            live.row.outcome_ms = stored_outcome.map(|_| now);
            Ok(Json(finish_json(&s, &live.row, &code)))
        })
        .await;
    if r.is_ok() {
        // A finished session takes no more lines: it need not stay in memory.
        state.live.forget(&key);
    }
    r
}

pub(crate) async fn delete_session(
    _: Researcher,
    State(state): State<Shared>,
    Path(key): Path<String>,
) -> Result<Json<Value>, AppError> {
    AppError::check_key(&key)?;
    let entry = state.live.slot(&key);
    let mut guard = entry.lock().await;
    let deleted = state.store.delete(&key).await?;
    *guard = None;
    drop(guard);
    state.live.forget(&key);
    match deleted {
        Some(lines) => Ok(Json(json!({ "deleted": true, "lines": lines }))),
        None => Err(AppError::unknown_session()),
    }
}

/// `DELETE /api/pilot-sessions` (researcher): every pilot session of the
/// study, with its lines and answers.
pub(crate) async fn delete_pilot_sessions(_: Researcher, State(state): State<Shared>) -> Result<Json<Value>, AppError> {
    let keys = state.store.delete_pilot(&state.study.id).await?;
    for key in &keys {
        state.live.clear(key).await;
    }
    Ok(Json(json!({ "deleted": keys.len() })))
}

#[derive(Deserialize)]
pub(crate) struct StudyQuery {
    /// The language asked for (`?lang=` or the browser's); one the study
    /// does not run in gives its default.
    lang: Option<String>,
}

/// `GET /api/study?lang=`: what the page needs, in the participant's
/// language: the title, consent, questionnaire form and adviser's own
/// words (`text`: the page's, the questionnaire's and the game's);
/// compressed as the client takes it (most of a page load's bytes besides
/// the game).
pub(crate) async fn study_info(
    State(state): State<Shared>,
    Query(q): Query<StudyQuery>,
    headers: axum::http::HeaderMap,
) -> Response {
    let st = &state.study;
    let lang = st.language_for(q.lang.as_deref());
    let texts = st.texts(lang);
    let current = state.versions.current();
    let info = json!({
        "id": st.id,
        "language": lang.code(),
        "languages": st.languages.iter().map(|l| l.code()).collect::<Vec<_>>(),
        "text": {
            "page": texts.section_json("page"),
            "game": texts.section_json("game"),
        },
        "title": st.title_in(lang),
        "scenario": current.row.scenario,
        "conditions": st.conditions.iter().map(|c| c.name()).collect::<Vec<_>>(),
        "duration_s": st.duration_s,
        "tables_hash": current.hash(),
        "allow_condition_override": st.allow_condition_override,
        "consent_html": st.consent_html_in(lang),
        "check": st.questionnaire_in(lang).comprehension.is_some(),
        "outcomes": st.outcomes.keys().map(|o| o.name()).collect::<Vec<_>>(),
        "questionnaire_html": crate::pages::questionnaire_form(st.questionnaire_in(lang), texts),
        "humans": st.rooms.as_ref().map_or(1, |r| r.humans),
        "rooms": st.rooms.as_ref().map(|r| json!({
            "lobby_timeout_s": r.lobby_timeout_s,
            "round_deadline_ms": r.round_deadline_ms,
            "reconnect_grace_s": r.reconnect_grace_s,
            "start_timeout_s": r.start_timeout_s,
        })),
    });
    crate::encoding::negotiated(&headers, "application/json", info.to_string())
}

/// `GET /healthz`: for a load balancer: 200 when this instance can read
/// its database (within 2 s), 503 `store_unavailable` otherwise.
pub(crate) async fn healthz(State(state): State<Shared>) -> Response {
    let probe = tokio::time::timeout(std::time::Duration::from_secs(2), state.store.meta("researcher_token_sha256"));
    match probe.await {
        Ok(Ok(_)) => {
            Json(json!({ "ok": true, "study": state.study.id, "database": state.store.backend() })).into_response()
        }
        Ok(Err(e)) => AppError::from(e).into_response(),
        Err(_) => AppError::new(ErrorCode::StoreUnavailable, "the database did not answer within 2 s")
            .retry_after(1)
            .into_response(),
    }
}

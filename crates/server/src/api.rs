//! The HTTP API and the router: sessions, log batches (checked by replay
//! before they are stored), the questionnaire, finishing, withdrawal,
//! exports, the researcher page, the tables and the static game.

use std::sync::Arc;

use axum::extract::{FromRequest, Path, Query, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use kitchen::{Condition, EventCheck, EventLine, LogHeader, Options, Session};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::{Value, json};

use crate::error::AppError;
use crate::store::{Append, Created, NewSession, Progress, SessionRow};
use crate::{AppState, now_ms, random_hex, random_u64};

/// Largest body of a log batch (bytes).
pub const MAX_LOG_BODY: usize = 4 << 20;
/// Largest body of any other request (bytes).
pub const MAX_BODY: usize = 64 << 10;
/// Most lines in one batch.
pub const MAX_BATCH_LINES: usize = 2000;
/// Longest log line (bytes).
pub const MAX_LINE: usize = 64 << 10;
/// A body over its cap is still read (and dropped) up to this size, so the
/// client gets its 413; beyond it the connection is closed.
pub const MAX_DRAIN: usize = 16 << 20;

type Shared = Arc<AppState>;

/// A JSON body with our refusals: 413 over the cap, 400 for bad JSON, 422 for
/// wrong types or unknown fields, 415 without a JSON content type.
pub struct Body<T, const CAP: usize>(pub T);

impl<T: DeserializeOwned, S: Send + Sync, const CAP: usize> FromRequest<S> for Body<T, CAP> {
    type Rejection = AppError;
    async fn from_request(req: Request, _state: &S) -> Result<Self, AppError> {
        let json_type =
            req.headers().get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).is_some_and(|t| {
                t.split(';').next().is_some_and(|m| m.trim().eq_ignore_ascii_case("application/json"))
            });
        if !json_type {
            return Err(AppError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported_media_type",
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
        serde_json::from_slice(&bytes).map(Body).map_err(|e| {
            use serde_json::error::Category;
            match e.classify() {
                Category::Data => AppError::invalid(e.to_string()),
                _ => AppError::malformed(e.to_string()),
            }
        })
    }
}

fn too_large(cap: usize) -> AppError {
    AppError::new(StatusCode::PAYLOAD_TOO_LARGE, "body_too_large", format!("the body is over {cap} bytes"))
}

/// A session being played: what is stored, and the kitchen state after it.
pub struct Live {
    row: SessionRow,
    /// The replayed session after the last stored step (once the header is stored).
    session: Option<Session>,
    /// Pauses, times and the end line, as checked so far.
    events: EventCheck,
}

impl Live {
    fn progress(&self, duration_ms: Option<f64>) -> Progress {
        self.session
            .as_ref()
            .map_or_else(Progress::default, |s| Progress::of(&s.state().counters, duration_ms, &self.events))
    }
}

fn expected_options(state: &AppState) -> Options {
    Options { duration_s: state.study.duration_s, ..Options::default() }
}

fn check_key(key: &str) -> Result<(), AppError> {
    if key.len() == 32 && key.bytes().all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase()) {
        Ok(())
    } else {
        Err(AppError::unknown_session())
    }
}

/// Load a live session (replaying its stored log) or find it in memory; runs `f` under its lock.
async fn with_live<T>(
    state: &Shared,
    key: &str,
    f: impl AsyncFnOnce(&mut Live) -> Result<T, AppError>,
) -> Result<T, AppError> {
    check_key(key)?;
    let entry = {
        let mut map = state.live.lock().expect("live map");
        if map.len() > 50_000 {
            map.retain(|_, v| Arc::strong_count(v) > 1);
        }
        Arc::clone(map.entry(key.to_string()).or_default())
    };
    let mut guard = entry.lock().await;
    if guard.is_none() {
        let Some(row) = state.store.session(key).await? else {
            drop(guard);
            state.live.lock().expect("live map").remove(key);
            return Err(AppError::unknown_session());
        };
        *guard = Some(rebuild(state, row).await?);
    }
    let live = guard.as_mut().expect("loaded");
    f(live).await
}

async fn rebuild(state: &Shared, row: SessionRow) -> Result<Live, AppError> {
    let mut live = Live { session: None, events: EventCheck::default(), row };
    if live.row.stored == 0 || live.row.tables_hash != state.kitchen.tables().content_hash {
        return Ok(live);
    }
    let lines = state.store.lines(&live.row.session, 0, live.row.stored).await?;
    let log = kitchen::Log::from_jsonl(&lines.join("\n")).map_err(AppError::internal)?;
    let (session, events) = kitchen::replay_session(&state.kitchen, &log).map_err(AppError::internal)?;
    live.events = events;
    live.session = Some(session);
    Ok(live)
}

fn session_json(state: &AppState, row: &SessionRow) -> Value {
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
        "playable": row.tables_hash == state.kitchen.tables().content_hash,
    })
}

fn text_ok(field: &str, v: &str, max: usize) -> Result<(), AppError> {
    if v.is_empty() || v.chars().count() > max || v.chars().any(char::is_control) {
        return Err(AppError::invalid(format!("`{field}` must be 1 to {max} characters without control characters"))
            .with(json!({ "field": field })));
    }
    Ok(())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CreateBody {
    participant_id: String,
    study_id: Option<String>,
    session_id: Option<String>,
    condition: Option<String>,
}

async fn create_session(
    State(state): State<Shared>,
    headers: HeaderMap,
    Body(body): Body<CreateBody, MAX_BODY>,
) -> Result<Response, AppError> {
    text_ok("participant_id", &body.participant_id, 128)?;
    for (f, v) in [("study_id", &body.study_id), ("session_id", &body.session_id)] {
        if let Some(v) = v {
            text_ok(f, v, 128)?;
        }
    }
    let study = &state.study;
    let forced = match &body.condition {
        None => None,
        Some(c) => {
            let cond: Condition = c.parse().map_err(|e: kitchen::UnknownCondition| {
                AppError::invalid(e.to_string()).with(json!({ "field": "condition" }))
            })?;
            if !study.conditions.contains(&cond) || !study.allow_condition_override {
                return Err(AppError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "condition_not_allowed",
                    format!(
                        "this study does not allow choosing the condition `{cond}`{}",
                        if study.allow_condition_override { "; it is not one of the study's conditions" } else { "" }
                    ),
                )
                .with(json!({ "field": "condition" })));
            }
            Some(cond)
        }
    };
    let ua = headers.get(header::USER_AGENT).and_then(|v| v.to_str().ok()).unwrap_or("");
    let now = now_ms();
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
            scenario: study.scenario.clone(),
            tables_hash: state.kitchen.tables().content_hash.clone(),
            duration_s: study.duration_s,
            user_agent: ua.chars().take(512).collect(),
            now_ms: now,
            abandoned_before_ms: now - study.abandon_after_s as i64 * 1000,
            max_participants: study.max_participants,
        })
        .await?;
    match created {
        Created::New(row) => {
            let mut v = session_json(&state, &row);
            v["resumed"] = false.into();
            Ok((StatusCode::CREATED, Json(v)).into_response())
        }
        Created::Resumed(row) => {
            let mut v = session_json(&state, &row);
            v["resumed"] = true.into();
            Ok((StatusCode::OK, Json(v)).into_response())
        }
        Created::AlreadyParticipated => Err(AppError::new(
            StatusCode::CONFLICT,
            "already_participated",
            "this participant id has already finished this study",
        )),
        Created::Full => {
            Err(AppError::new(StatusCode::CONFLICT, "study_full", "the study has all the participants it needs"))
        }
    }
}

async fn get_session(State(state): State<Shared>, Path(key): Path<String>) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    with_live(&state, &key, async move |live: &mut Live| Ok(Json(session_json(&s, &live.row)))).await
}

#[derive(Deserialize)]
struct LinesQuery {
    from: Option<u32>,
}

async fn get_log(
    State(state): State<Shared>,
    Path(key): Path<String>,
    Query(q): Query<LinesQuery>,
) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    with_live(&state, &key, async move |live: &mut Live| {
        let from = q.from.unwrap_or(0).min(live.row.stored);
        let lines = s.store.lines(&live.row.session, from, live.row.stored).await?;
        Ok(Json(json!({ "from": from, "stored": live.row.stored, "lines": lines })))
    })
    .await
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LogBody {
    from: u32,
    lines: Vec<String>,
}

fn mismatch(line: u32, field: &str, message: String) -> AppError {
    AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "replay_mismatch", format!("line {line}: {message}"))
        .with(json!({ "line": line, "field": field }))
}

fn header_mismatch(field: &str, logged: impl std::fmt::Display, want: impl std::fmt::Display) -> AppError {
    AppError::new(
        StatusCode::UNPROCESSABLE_ENTITY,
        "header_mismatch",
        format!("line 0: the header's `{field}` is {logged}, the session's is {want}"),
    )
    .with(json!({ "line": 0, "field": field }))
}

fn check_header(state: &AppState, row: &SessionRow, text: &str) -> Result<LogHeader, AppError> {
    let h: LogHeader = serde_json::from_str(text).map_err(|e| {
        AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "malformed_line", format!("line 0: not a log header: {e}"))
            .with(json!({ "line": 0 }))
    })?;
    let show = |o: &Option<String>| o.as_deref().map_or_else(|| "absent".to_string(), |s| format!("\"{s}\""));
    if h.format != kitchen::LOG_FORMAT || h.version != kitchen::LOG_VERSION {
        return Err(header_mismatch("version", format!("{} {}", h.format, h.version), kitchen::LOG_VERSION));
    }
    if h.scenario != row.scenario {
        return Err(header_mismatch("scenario", &h.scenario, &row.scenario));
    }
    if h.tables_hash != row.tables_hash {
        return Err(header_mismatch("tables_hash", &h.tables_hash, &row.tables_hash));
    }
    if h.condition != row.condition {
        return Err(header_mismatch("condition", h.condition, row.condition));
    }
    if h.seed != row.seed {
        return Err(header_mismatch("seed", h.seed, row.seed));
    }
    if h.participant_id != row.participant_id {
        return Err(header_mismatch("participant_id", &h.participant_id, &row.participant_id));
    }
    if h.study_id != row.platform_study_id {
        return Err(header_mismatch("study_id", show(&h.study_id), show(&row.platform_study_id)));
    }
    if h.session_id != row.platform_session_id {
        return Err(header_mismatch("session_id", show(&h.session_id), show(&row.platform_session_id)));
    }
    let want = expected_options(state);
    if h.options != want {
        return Err(header_mismatch(
            "options",
            serde_json::to_string(&h.options).unwrap_or_default(),
            serde_json::to_string(&want).unwrap_or_default(),
        ));
    }
    Ok(h)
}

async fn post_log(
    State(state): State<Shared>,
    Path(key): Path<String>,
    Body(body): Body<LogBody, MAX_LOG_BODY>,
) -> Result<Json<Value>, AppError> {
    if body.lines.len() > MAX_BATCH_LINES {
        return Err(too_large(MAX_LOG_BODY).with(json!({ "max_lines": MAX_BATCH_LINES })));
    }
    let s = Arc::clone(&state);
    with_live(&state, &key, async move |live: &mut Live| {
        let stored = live.row.stored;
        if body.from > stored {
            return Err(AppError::new(
                StatusCode::CONFLICT,
                "gap",
                format!("the batch starts at line {} but the server holds {stored} lines", body.from),
            )
            .with(json!({ "stored": stored })));
        }
        // Lines the server holds already must be identical.
        let overlap = ((stored - body.from) as usize).min(body.lines.len());
        if overlap > 0 {
            let held = s.store.lines(&live.row.session, body.from, body.from + overlap as u32).await?;
            for (i, (a, b)) in held.iter().zip(&body.lines).enumerate() {
                if a != b {
                    let n = body.from + i as u32;
                    return Err(AppError::new(
                        StatusCode::CONFLICT,
                        "conflict",
                        format!("line {n} differs from the line the server holds"),
                    )
                    .with(json!({ "line": n, "stored": stored })));
                }
            }
        }
        let mut lines = body.lines;
        let new = lines.split_off(overlap);
        if new.is_empty() {
            return Ok(Json(json!({ "stored": stored })));
        }
        if live.row.finished_ms.is_some() {
            return Err(AppError::new(StatusCode::CONFLICT, "finished", "the session is finished; its log is closed")
                .with(json!({ "stored": stored })));
        }
        if live.row.ended {
            return Err(AppError::new(StatusCode::CONFLICT, "log_complete", "the log's end line is stored already")
                .with(json!({ "stored": stored })));
        }
        if live.row.tables_hash != s.kitchen.tables().content_hash {
            return Err(AppError::new(
                StatusCode::CONFLICT,
                "tables_changed",
                "the server's tables changed since this session started; it cannot go on",
            ));
        }
        // Check every new line by replay, on a copy of the live state.
        let mut session = live.session.clone();
        let mut events = live.events.clone();
        let mut end_ms = None;
        let max_steps = expected_options(&s).max_steps();
        for (i, text) in new.iter().enumerate() {
            let n = stored + i as u32;
            if text.len() > MAX_LINE {
                return Err(AppError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "malformed_line",
                    format!("line {n} is over {MAX_LINE} bytes"),
                )
                .with(json!({ "line": n })));
            }
            if n == 0 {
                let h = check_header(&s, &live.row, text)?;
                session = Some(Session::new(Arc::clone(&s.kitchen), h.condition, h.seed, h.options));
                continue;
            }
            let sess = session.as_mut().expect("the header comes first");
            let steps = sess.state().counters.steps;
            if let Some(e) = EventLine::from_line(text) {
                let field = match &e {
                    Ok(EventLine::Pause { .. }) => "pause",
                    Ok(EventLine::Resume { .. }) => "resume",
                    _ => "end",
                };
                let e = e.map_err(|m| mismatch(n, field, format!("not a {field} line: {m}")))?;
                events.event(&e, steps).map_err(|m| mismatch(n, field, m))?;
                if let EventLine::End(end) = e {
                    end_ms = Some(end.duration_ms);
                }
                continue;
            }
            if events.ended {
                return Err(mismatch(n, "end", "a line after the end line".into()));
            }
            if steps >= max_steps {
                return Err(mismatch(
                    n,
                    "index",
                    format!("a session of {} s has at most {max_steps} steps", s.study.duration_s),
                ));
            }
            let t = kitchen::check_step_line(sess, steps, text).map_err(|e| match e {
                kitchen::LogError::Divergence { field, expected, found, .. } => AppError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "replay_mismatch",
                    format!("line {n}: `{field}` differs: the log says {expected}, the replay gives {found}"),
                )
                .with(json!({ "line": n, "field": field, "logged": expected, "replayed": found })),
                kitchen::LogError::Malformed { message, .. } => {
                    AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "malformed_line", format!("line {n}: {message}"))
                        .with(json!({ "line": n }))
                }
                other => mismatch(n, "record", other.to_string()),
            })?;
            events.step(t).map_err(|m| mismatch(n, "time_ms", m))?;
        }
        let added = new.len() as u32;
        let progress = match &session {
            Some(sess) => Progress::of(&sess.state().counters, end_ms, &events),
            None => live.progress(None),
        };
        let now = now_ms();
        let ok = s
            .store
            .append(Append { sid: live.row.id, from: stored, lines: new, progress, ended: events.ended, now_ms: now })
            .await?;
        if !ok {
            return Err(AppError::unknown_session());
        }
        live.session = session;
        live.row.stored = stored + added;
        live.row.ended = events.ended;
        live.events = events;
        live.row.progress = progress;
        live.row.last_seen_ms = now;
        Ok(Json(json!({ "stored": live.row.stored })))
    })
    .await
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AnswersBody {
    answers: serde_json::Map<String, Value>,
}

async fn post_questionnaire(
    State(state): State<Shared>,
    Path(key): Path<String>,
    Body(body): Body<AnswersBody, MAX_BODY>,
) -> Result<Json<Value>, AppError> {
    let answers = crate::questionnaire::validate(&body.answers).map_err(|e| {
        AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_answer", e.to_string())
            .with(json!({ "field": e.field }))
    })?;
    let obj: serde_json::Map<String, Value> = answers.iter().map(|(k, v)| (k.clone(), v.json())).collect();
    let text = serde_json::to_string(&obj).expect("answers serialise");
    let s = Arc::clone(&state);
    with_live(&state, &key, async move |live: &mut Live| {
        if live.row.finished_ms.is_some() {
            if live.row.answers.as_deref() == Some(text.as_str()) {
                return Ok(Json(json!({ "saved": true })));
            }
            return Err(AppError::new(
                StatusCode::CONFLICT,
                "finished",
                "the session is finished; its answers are final",
            ));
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

fn finish_json(state: &AppState, code: &str) -> Value {
    let mut v = json!({ "completion_code": code });
    if let Some(r) = state.study.redirect(code) {
        v["redirect"] = r.into();
    }
    v
}

async fn post_finish(State(state): State<Shared>, Path(key): Path<String>) -> Result<Json<Value>, AppError> {
    let s = Arc::clone(&state);
    let r = with_live(&state, &key, async move |live: &mut Live| {
        if let Some(code) = &live.row.completion_code {
            return Ok(Json(finish_json(&s, code)));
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
                StatusCode::CONFLICT,
                "incomplete",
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
        let fresh: String = random_hex(5).to_uppercase();
        let code = s.study.completion_code(&fresh);
        let now = now_ms();
        if !s.store.finish(&live.row.session, &code, now).await? {
            return Err(AppError::unknown_session());
        }
        live.row.finished_ms = Some(now);
        live.row.completion_code = Some(code.clone());
        Ok(Json(finish_json(&s, &code)))
    })
    .await;
    if r.is_ok() {
        // A finished session takes no more lines: it need not stay in memory.
        state.live.lock().expect("live map").remove(&key);
    }
    r
}

/// Check `Authorization: Bearer TOKEN`.
pub fn authorize(state: &AppState, headers: &HeaderMap) -> Result<(), AppError> {
    let token = headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .ok_or_else(AppError::unauthorized)?;
    let h = crate::token_hash(token);
    // Compare without an early exit.
    let same = h.len() == state.token_sha256.len()
        && h.bytes().zip(state.token_sha256.bytes()).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0;
    if same { Ok(()) } else { Err(AppError::unauthorized()) }
}

async fn delete_session(
    State(state): State<Shared>,
    headers: HeaderMap,
    Path(key): Path<String>,
) -> Result<Json<Value>, AppError> {
    authorize(&state, &headers)?;
    check_key(&key)?;
    let entry = Arc::clone(state.live.lock().expect("live map").entry(key.clone()).or_default());
    let mut guard = entry.lock().await;
    let deleted = state.store.delete(&key).await?;
    *guard = None;
    drop(guard);
    state.live.lock().expect("live map").remove(&key);
    match deleted {
        Some(lines) => Ok(Json(json!({ "deleted": true, "lines": lines }))),
        None => Err(AppError::unknown_session()),
    }
}

async fn study_info(State(state): State<Shared>) -> Json<Value> {
    let st = &state.study;
    Json(json!({
        "id": st.id,
        "title": st.title,
        "scenario": st.scenario,
        "conditions": st.conditions.iter().map(|c| c.name()).collect::<Vec<_>>(),
        "duration_s": st.duration_s,
        "tables_hash": state.kitchen.tables().content_hash,
        "allow_condition_override": st.allow_condition_override,
        "consent_html": st.consent_html(),
        "questionnaire_html": crate::pages::questionnaire_form(),
    }))
}

async fn healthz(State(state): State<Shared>) -> Json<Value> {
    Json(json!({ "ok": true, "study": state.study.id }))
}

async fn tables(
    State(state): State<Shared>,
    Path(file): Path<String>,
    headers: axum::http::HeaderMap,
) -> Result<Response, AppError> {
    if file != format!("{}.json", state.study.scenario) {
        return Err(AppError::new(StatusCode::NOT_FOUND, "not_found", "this server serves its study's tables only"));
    }
    let gzip = accepts_gzip(&headers);
    let json = [(header::CONTENT_TYPE, "application/json"), (header::CACHE_CONTROL, "no-store")];
    Ok(if gzip {
        (json, [(header::CONTENT_ENCODING, "gzip"), (header::VARY, "accept-encoding")], state.tables_gz.clone())
            .into_response()
    } else {
        (json, [(header::VARY, "accept-encoding")], state.tables_json.clone()).into_response()
    })
}

/// Whether `Accept-Encoding` takes gzip (with a q-value above 0, if any).
fn accepts_gzip(headers: &axum::http::HeaderMap) -> bool {
    headers.get_all(header::ACCEPT_ENCODING).iter().filter_map(|v| v.to_str().ok()).flat_map(|v| v.split(',')).any(
        |e| {
            let mut parts = e.split(';');
            let name = parts.next().unwrap_or("").trim();
            let q = parts
                .filter_map(|p| p.trim().strip_prefix("q="))
                .next()
                .map_or(1.0, |q| q.trim().parse::<f32>().unwrap_or(0.0));
            (name.eq_ignore_ascii_case("gzip") || name == "*") && q > 0.0
        },
    )
}

/// The game's page, marked as served by the study server (so the page runs the study flow).
async fn index(State(state): State<Shared>) -> Result<Response, AppError> {
    let path = state.web.join("index.html");
    let html = tokio::fs::read_to_string(&path).await.map_err(|_| {
        AppError::new(
            StatusCode::NOT_FOUND,
            "not_built",
            format!("{} is missing: build the game with `cargo xtask web`", path.display()),
        )
    })?;
    let marked = html.replacen("<head>", "<head>\n  <meta name=\"adviser-server\" content=\"study\">", 1);
    Ok(([(header::CONTENT_TYPE, "text/html; charset=utf-8")], marked).into_response())
}

async fn api_not_found() -> AppError {
    AppError::new(StatusCode::NOT_FOUND, "not_found", "no such API route")
}

async fn method_not_allowed() -> AppError {
    AppError::new(StatusCode::METHOD_NOT_ALLOWED, "method_not_allowed", "this route does not take that method")
}

/// The router: API, researcher page, tables, then the static game.
pub fn router(state: Shared) -> Router {
    // `cargo xtask web` writes a `.gz` beside each file; browsers that take gzip get it.
    let serve_dir =
        tower_http::services::ServeDir::new(&state.web).append_index_html_on_directories(true).precompressed_gzip();
    let no_store = tower_http::set_header::SetResponseHeaderLayer::if_not_present(
        header::CACHE_CONTROL,
        HeaderValue::from_static("no-store"),
    );
    let api = Router::new()
        .route("/sessions", post(create_session).fallback(method_not_allowed))
        .route("/sessions/{session}", get(get_session).delete(delete_session).fallback(method_not_allowed))
        .route("/sessions/{session}/log", get(get_log).post(post_log).fallback(method_not_allowed))
        .route("/sessions/{session}/questionnaire", post(post_questionnaire).fallback(method_not_allowed))
        .route("/sessions/{session}/finish", post(post_finish).fallback(method_not_allowed))
        .route("/study", get(study_info))
        .route("/export/sessions.csv", get(crate::export::sessions_csv))
        .route("/export/steps.csv", get(crate::export::steps_csv))
        .route("/export/sessions.json", get(crate::export::sessions_json))
        .route("/export/study.sqlite", get(crate::export::sqlite))
        .route("/researcher/overview", get(crate::pages::overview))
        .fallback(api_not_found);
    Router::new()
        .nest("/api", api)
        .route("/healthz", get(healthz))
        .route("/", get(index))
        .route("/index.html", get(index))
        .route("/researcher", get(|| async { Html(crate::pages::RESEARCHER_PAGE) }))
        .route("/tables/{file}", get(tables))
        .fallback_service(serve_dir)
        .layer(no_store)
        .with_state(state)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(value: &str) -> axum::http::HeaderMap {
        let mut h = axum::http::HeaderMap::new();
        h.insert(header::ACCEPT_ENCODING, HeaderValue::from_str(value).unwrap());
        h
    }

    #[test]
    fn gzip_is_sent_only_to_clients_that_take_it() {
        assert!(accepts_gzip(&with("gzip, deflate, br, zstd")));
        assert!(accepts_gzip(&with("br;q=1.0, gzip;q=0.5")));
        assert!(accepts_gzip(&with("*")));
        assert!(!accepts_gzip(&with("gzip;q=0")));
        assert!(!accepts_gzip(&with("br, identity")));
        assert!(!accepts_gzip(&axum::http::HeaderMap::new()));
    }
}

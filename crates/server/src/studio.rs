//! The studio behind the researcher token (`/studio/`): its files (built by
//! `cargo xtask web` into `studio/` beside the game) are served only with
//! the token, which a browser sends as a cookie. Without it, `/studio/`
//! answers a form for the token; `POST /studio/login` checks it and sets
//! the cookie (`HttpOnly`, `SameSite=Strict`, for the studio's path only),
//! and a wrong token changes nothing and says so (401).

use std::sync::Arc;

use axum::body::Body;
use axum::extract::{Form, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{Html, IntoResponse, Redirect, Response};
use serde::Deserialize;
use tower::ServiceExt;

use crate::app::AppState;
use crate::auth::Researcher;

/// The cookie that carries the token to the studio's files.
const COOKIE: &str = "adviser_studio";

/// The form for the token (no script: the page's policy allows none inline).
fn login_page(wrong: bool) -> Html<String> {
    let note = if wrong { "<p class=\"bad\">That is not the researcher token.</p>" } else { "" };
    Html(format!(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>adviser studio</title>\
         <link rel=\"icon\" href=\"data:,\"><style>body{{font:16px system-ui,sans-serif;margin:3rem auto;\
         max-width:34rem}}input{{font:inherit;width:100%}}.bad{{color:#cf222e}}</style></head><body>\
         <h1>adviser studio</h1><p>The studio is for the study's researchers: give the researcher token \
         (in <code>researcher-token</code> in the server's data folder).</p>{note}\
         <form method=\"post\" action=\"login\"><p><label>Researcher token <input name=\"token\" \
         type=\"password\" autocomplete=\"current-password\" required></label></p>\
         <p><button type=\"submit\">Open the studio</button></p></form></body></html>"
    ))
}

/// The token from the request's studio cookie, as an `Authorization` header would carry it.
fn cookie_as_bearer(headers: &HeaderMap) -> HeaderMap {
    let mut out = HeaderMap::new();
    let token = headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|c| c.trim().split_once('='))
        .find(|(k, _)| *k == COOKIE)
        .map(|(_, v)| v.to_string());
    if let Some(t) = token
        && let Ok(v) = HeaderValue::from_str(&format!("Bearer {t}"))
    {
        out.insert(header::AUTHORIZATION, v);
    }
    out
}

/// `GET /studio/...`: the studio's files with the token's cookie, else the form.
pub async fn files(State(state): State<Arc<AppState>>, req: Request) -> Response {
    if Researcher::check(&state, &cookie_as_bearer(req.headers())).await.is_err() {
        let mut r = login_page(false).into_response();
        *r.status_mut() = StatusCode::UNAUTHORIZED;
        return r;
    }
    let dir = tower_http::services::ServeDir::new(state.web.join("studio"))
        .append_index_html_on_directories(true)
        .precompressed_br()
        .precompressed_gzip();
    // `/studio/x` is `x` in the studio's folder.
    let (mut parts, body) = req.into_parts();
    let path = parts.uri.path().strip_prefix("/studio").unwrap_or("/").to_string();
    let path = if path.is_empty() { "/".to_string() } else { path };
    let query = parts.uri.query().map(|q| format!("?{q}")).unwrap_or_default();
    parts.uri = match format!("{path}{query}").parse() {
        Ok(u) => u,
        Err(_) => return StatusCode::BAD_REQUEST.into_response(),
    };
    match dir.oneshot(Request::from_parts(parts, body)).await {
        Ok(r) => r.map(Body::new).into_response(),
        Err(e) => crate::error::AppError::internal(e).into_response(),
    }
}

/// The token form's fields.
#[derive(Deserialize)]
pub struct Login {
    /// The token as typed.
    pub token: String,
}

/// `POST /studio/login`: a right token sets the cookie and goes to the
/// studio; a wrong one gets the form again (401).
pub async fn login(State(state): State<Arc<AppState>>, Form(f): Form<Login>) -> Response {
    let token = f.token.trim();
    let mut h = HeaderMap::new();
    let ok = HeaderValue::from_str(&format!("Bearer {token}"))
        .map(|v| {
            h.insert(header::AUTHORIZATION, v);
        })
        .is_ok();
    let right = ok && token.bytes().all(|b| b.is_ascii_graphic()) && Researcher::check(&state, &h).await.is_ok();
    if !right {
        let mut r = login_page(true).into_response();
        *r.status_mut() = StatusCode::UNAUTHORIZED;
        return r;
    }
    // Under a base path the studio is at `/base/studio`.
    let cookie = format!("{COOKIE}={token}; Path={}/studio; HttpOnly; SameSite=Strict", state.base_path);
    let mut r = Redirect::to("./").into_response();
    if let Ok(v) = HeaderValue::from_str(&cookie) {
        r.headers_mut().insert(header::SET_COOKIE, v);
    }
    r
}

/// Largest scenario the studio publishes (bytes of the request).
pub const MAX_PUBLISH_BODY: usize = 256 << 10;

/// The publish request's body.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PublishBody {
    /// The scenario file's text, as the studio exports it.
    pub scenario_toml: String,
    /// The file's name in messages (`scenario.toml` when not given).
    pub file: Option<String>,
}

/// `POST /studio/publish`: the researcher token (the studio's cookie, or
/// `Authorization: Bearer`) first, then the scenario, checked by the code
/// that checks the study file's at start; stored as a version of the
/// study's scenario that new sessions get from now on (201, or 200 when
/// the study had these tables already and they are current again). A
/// refusal changes nothing: 401 for the token, 422 `scenario_invalid` with
/// the `FILE:LINE:COL` message (a scenario for another number of humans
/// than the study's among them).
pub async fn publish(State(state): State<Arc<AppState>>, req: Request) -> Result<Response, crate::error::AppError> {
    let mut auth = cookie_as_bearer(req.headers());
    if let Some(a) = req.headers().get(header::AUTHORIZATION) {
        auth.insert(header::AUTHORIZATION, a.clone());
    }
    Researcher::check(&state, &auth).await?;
    let crate::body::JsonBody(body) =
        <crate::body::JsonBody<PublishBody, MAX_PUBLISH_BODY> as axum::extract::FromRequest<()>>::from_request(
            req,
            &(),
        )
        .await?;
    let file = body
        .file
        .filter(|f| !f.is_empty() && f.len() <= 200 && !f.chars().any(char::is_control))
        .unwrap_or_else(|| "scenario.toml".to_string());
    let p = state.versions.publish(&state.store, body.scenario_toml, &file).await?;
    let status = if p.new { StatusCode::CREATED } else { StatusCode::OK };
    let v = &p.row;
    let json = serde_json::json!({
        "number": v.number,
        "scenario": v.scenario,
        "tables_hash": v.tables_hash,
        "tables": format!("tables/{}.json", crate::versions::file_key(&v.tables_hash)),
        "new": p.new,
        "current_since": study::rows::iso8601(v.current_ms),
    });
    Ok((status, axum::Json(json)).into_response())
}

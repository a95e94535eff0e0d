//! The files the server serves besides the API: the game's page (marked as
//! the study server's, never cached), the study's tables (revalidated by
//! their hash, Brotli or gzip for clients that take it), and the built
//! game's static files (see `routes`).

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};

use crate::app::AppState;
use crate::encoding::{Encoding, best_encoding, negotiated};
use crate::error::{AppError, ErrorCode};

/// `GET /tables/{file}`: the study's tables, nothing else: `<scenario>.json`
/// the current version's, `<key>.json` any version's by its hash's digits
/// (what a session's page loads: its own version's). Revalidated by their
/// content hash (`ETag`), Brotli or gzip where the client takes it.
pub async fn tables(
    State(state): State<Arc<AppState>>,
    Path(file): Path<String>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    let not_found = || AppError::new(ErrorCode::NotFound, "this server serves its study's tables only");
    let key = file.strip_suffix(".json").ok_or_else(not_found)?;
    let current = state.versions.current();
    let v = if key == current.row.scenario || key == state.study.scenario {
        current
    } else {
        state.versions.find_by_key(&state.store, key).await?.ok_or_else(not_found)?
    };
    let etag = format!("\"{}\"", v.hash());
    let cache = [
        (header::CACHE_CONTROL, "no-cache".to_string()),
        (header::ETAG, etag.clone()),
        (header::VARY, "accept-encoding".to_string()),
    ];
    let matches = headers
        .get_all(header::IF_NONE_MATCH)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|t| t.trim() == etag || t.trim() == "*");
    if matches {
        return Ok((StatusCode::NOT_MODIFIED, cache).into_response());
    }
    let json = [(header::CONTENT_TYPE, "application/json")];
    Ok(match best_encoding(&headers) {
        Encoding::Brotli => (json, cache, [(header::CONTENT_ENCODING, "br")], v.served.br.clone()).into_response(),
        Encoding::Gzip => (json, cache, [(header::CONTENT_ENCODING, "gzip")], v.served.gz.clone()).into_response(),
        Encoding::Identity => (json, cache, v.served.json.clone()).into_response(),
    })
}

/// The game's page, marked as served by the study server (so the page runs
/// the study flow), its preloads the game build its sessions play: `game`
/// for one human, `seat` for a study of rooms; compressed as the client
/// takes it.
pub async fn index(State(state): State<Arc<AppState>>, headers: HeaderMap) -> Result<Response, AppError> {
    let path = state.web.join("index.html");
    let html = tokio::fs::read_to_string(&path).await.map_err(|_| {
        AppError::new(
            ErrorCode::NotBuilt,
            format!("{} is missing: build the game with `cargo xtask web`", path.display()),
        )
    })?;
    let mut marked = html.replacen("<head>", "<head>\n  <meta name=\"adviser-server\" content=\"study\">", 1);
    if state.study.rooms.is_some() {
        // A study of several humans plays the game's seat build: preload that one.
        marked = marked
            .replace("href=\"game_bg.wasm\"", "href=\"seat_bg.wasm\"")
            .replace("href=\"game.js\"", "href=\"seat.js\"");
    }
    Ok(negotiated(&headers, "text/html; charset=utf-8", marked))
}

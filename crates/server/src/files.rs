//! The files the server serves besides the API: the game's page (marked as
//! the study server's, never cached), the study's tables (revalidated by
//! their hash, Brotli or gzip for clients that take it), and the built
//! game's static files (see `routes`).

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};

use crate::app::AppState;
use crate::error::{AppError, ErrorCode};

/// A compressed body a client can take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Brotli (`br`).
    Brotli,
    /// gzip.
    Gzip,
    /// As it is.
    Identity,
}

/// Whether `Accept-Encoding` takes the coding `want` (with a q-value above 0, if any).
fn takes(headers: &HeaderMap, want: &str) -> bool {
    headers.get_all(header::ACCEPT_ENCODING).iter().filter_map(|v| v.to_str().ok()).flat_map(|v| v.split(',')).any(
        |e| {
            let mut parts = e.split(';');
            let name = parts.next().unwrap_or("").trim();
            let q = parts
                .filter_map(|p| p.trim().strip_prefix("q="))
                .next()
                .map_or(1.0, |q| q.trim().parse::<f32>().unwrap_or(0.0));
            (name.eq_ignore_ascii_case(want) || name == "*") && q > 0.0
        },
    )
}

/// The best encoding of ours that `Accept-Encoding` takes: Brotli, then gzip.
pub fn best_encoding(headers: &HeaderMap) -> Encoding {
    if takes(headers, "br") {
        Encoding::Brotli
    } else if takes(headers, "gzip") {
        Encoding::Gzip
    } else {
        Encoding::Identity
    }
}

/// `text` as gzip at `level` (0-9).
pub(crate) fn gzip(text: &[u8], level: u32) -> axum::body::Bytes {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::new(level));
    std::io::Write::write_all(&mut enc, text).expect("writing to memory");
    axum::body::Bytes::from(enc.finish().expect("writing to memory"))
}

/// `text` as Brotli at `quality` (0-11), with a 4 MB window.
pub(crate) fn brotli(text: &[u8], quality: i32) -> axum::body::Bytes {
    let mut out = Vec::new();
    let params = brotli::enc::BrotliEncoderParams { quality, lgwin: 22, ..Default::default() };
    brotli::BrotliCompress(&mut &text[..], &mut out, &params).expect("writing to memory");
    axum::body::Bytes::from(out)
}

/// How dense a body made for one request is compressed: Brotli's quality
/// 5 and gzip's level 6 take well under a millisecond for a study's page
/// and its `/api/study` (tens of KB), within a tenth of the densest size.
const PER_REQUEST_BROTLI: i32 = 5;
const PER_REQUEST_GZIP: u32 = 6;

/// A body made for this request (`content_type`), compressed as the
/// client takes it (Brotli, then gzip), never cached.
pub(crate) fn negotiated(headers: &HeaderMap, content_type: &'static str, body: String) -> Response {
    let head =
        [(header::CONTENT_TYPE, content_type), (header::CACHE_CONTROL, "no-store"), (header::VARY, "accept-encoding")];
    match best_encoding(headers) {
        Encoding::Brotli => {
            (head, [(header::CONTENT_ENCODING, "br")], brotli(body.as_bytes(), PER_REQUEST_BROTLI)).into_response()
        }
        Encoding::Gzip => {
            (head, [(header::CONTENT_ENCODING, "gzip")], gzip(body.as_bytes(), PER_REQUEST_GZIP)).into_response()
        }
        Encoding::Identity => (head, body).into_response(),
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    use axum::http::HeaderValue;

    fn takes_gzip(h: &HeaderMap) -> bool {
        takes(h, "gzip")
    }

    fn with(value: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(header::ACCEPT_ENCODING, HeaderValue::from_str(value).unwrap());
        h
    }

    #[test]
    fn gzip_is_sent_only_to_clients_that_take_it() {
        assert!(takes_gzip(&with("gzip, deflate, br, zstd")));
        assert!(takes_gzip(&with("br;q=1.0, gzip;q=0.5")));
        assert!(takes_gzip(&with("*")));
        assert!(!takes_gzip(&with("gzip;q=0")));
        assert!(!takes_gzip(&with("br, identity")));
        assert!(!takes_gzip(&HeaderMap::new()));
    }

    #[test]
    fn brotli_is_preferred_where_it_is_taken() {
        assert_eq!(best_encoding(&with("gzip, deflate, br, zstd")), Encoding::Brotli);
        assert_eq!(best_encoding(&with("br;q=0, gzip")), Encoding::Gzip);
        assert_eq!(best_encoding(&with("identity")), Encoding::Identity);
    }
}

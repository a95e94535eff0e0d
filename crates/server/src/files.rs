//! The files the server serves besides the API: the game's page (marked as
//! the study server's), the study's tables (gzipped for clients that take
//! it), and the built game's static files.

use std::sync::Arc;

use axum::extract::{Path, State};
use axum::http::{HeaderMap, header};
use axum::response::{IntoResponse, Response};

use crate::AppState;
use crate::error::{AppError, ErrorCode};

/// `GET /tables/{file}`: the study's tables, nothing else.
pub async fn tables(
    State(state): State<Arc<AppState>>,
    Path(file): Path<String>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    if file != format!("{}.json", state.study.scenario) {
        return Err(AppError::new(ErrorCode::NotFound, "this server serves its study's tables only"));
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
fn accepts_gzip(headers: &HeaderMap) -> bool {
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
pub async fn index(State(state): State<Arc<AppState>>) -> Result<Response, AppError> {
    let path = state.web.join("index.html");
    let html = tokio::fs::read_to_string(&path).await.map_err(|_| {
        AppError::new(
            ErrorCode::NotBuilt,
            format!("{} is missing: build the game with `cargo xtask web`", path.display()),
        )
    })?;
    let marked = html.replacen("<head>", "<head>\n  <meta name=\"adviser-server\" content=\"study\">", 1);
    Ok(([(header::CONTENT_TYPE, "text/html; charset=utf-8")], marked).into_response())
}

#[cfg(test)]
mod tests {
    use super::*;

    use axum::http::HeaderValue;

    fn with(value: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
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
        assert!(!accepts_gzip(&HeaderMap::new()));
    }
}

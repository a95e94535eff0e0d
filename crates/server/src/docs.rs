//! `/docs`: the book (`cargo xtask docs` builds it into `target/book`),
//! served as static files beside the study, open to everyone.

use std::sync::Arc;

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use tower::ServiceExt;

use crate::app::AppState;
use crate::error::{AppError, ErrorCode};

/// The book's policy: mdBook's pages run small inline scripts (the theme
/// and the sidebar), so they may; nothing else differs from the page's.
pub const DOCS_CSP: &str = "default-src 'self'; script-src 'self' 'unsafe-inline'; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data:; font-src 'self' data:; connect-src 'self'; \
     object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

/// `GET /docs/...`: a file of the book, or `not_built` when there is no book.
pub async fn files(State(state): State<Arc<AppState>>, req: Request) -> Response {
    if !state.docs.join("index.html").is_file() {
        return AppError::new(
            ErrorCode::NotBuilt,
            format!("{} has no book: build it with `cargo xtask docs`", state.docs.display()),
        )
        .into_response();
    }
    let dir = tower_http::services::ServeDir::new(&state.docs).append_index_html_on_directories(true);
    // `/docs/x` is `x` in the book's folder.
    let (mut parts, body) = req.into_parts();
    let path = parts.uri.path().strip_prefix("/docs").unwrap_or("/").to_string();
    let path = if path.is_empty() { "/".to_string() } else { path };
    parts.uri = match path.parse() {
        Ok(u) => u,
        Err(_) => return StatusCode::BAD_REQUEST.into_response(),
    };
    match dir.oneshot(Request::from_parts(parts, body)).await {
        Ok(r) => {
            let mut r = r.map(Body::new).into_response();
            if r.status() == StatusCode::NOT_FOUND {
                return AppError::new(ErrorCode::NotFound, "no such page in the book").into_response();
            }
            let h = r.headers_mut();
            h.insert(header::CONTENT_SECURITY_POLICY, HeaderValue::from_static(DOCS_CSP));
            h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
            r
        }
        Err(e) => AppError::internal(e).into_response(),
    }
}

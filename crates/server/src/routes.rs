//! The router: the participant API, the researcher's routes (exports, the
//! overview), the researcher page, the tables, the book, then the built game.

use std::sync::Arc;

use axum::Router;
use axum::http::{HeaderName, HeaderValue, header};
use axum::response::Html;
use axum::routing::{delete, get, post};
use tower_http::set_header::SetResponseHeaderLayer;

use crate::api::{
    create_session, delete_pilot_sessions, delete_session, get_log, get_session, healthz, post_finish, post_log,
    post_questionnaire, study_info,
};
use crate::app::AppState;
use crate::error::{AppError, ErrorCode};
use crate::{dashboard, docs, export, export_rooms, files, pages, studio};

async fn api_not_found() -> AppError {
    AppError::new(ErrorCode::NotFound, "no such API route")
}

async fn method_not_allowed() -> AppError {
    AppError::new(ErrorCode::MethodNotAllowed, "this route does not take that method")
}

/// The page's Content-Security-Policy: scripts from this server only (and
/// compiling its wasm), no inline script, no plugins; framing is left to
/// the study platform (some show the study in a frame).
pub const PAGE_CSP: &str = "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; \
     base-uri 'none'; form-action 'self'";

/// The researcher page's policy: the same, never in a frame.
pub const RESEARCHER_CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; \
     img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; \
     frame-ancestors 'none'";

fn header_layer(name: HeaderName, value: &'static str) -> SetResponseHeaderLayer<HeaderValue> {
    SetResponseHeaderLayer::if_not_present(name, HeaderValue::from_static(value))
}

/// The router: API, researcher page, tables, then the static game.
///
/// Caching: the page, the researcher page and every API answer are
/// `no-store`; the game's static files are `no-cache` with their
/// `Last-Modified` (a reload revalidates and gets 304), the tables
/// `no-cache` with their hash as `ETag`.
pub fn router(state: Arc<AppState>) -> Router {
    let proxies = state.proxies.clone();
    // `cargo xtask web` writes a `.br` and a `.gz` beside each file; browsers get the best they take.
    let serve_dir = tower_http::services::ServeDir::new(&state.web)
        .append_index_html_on_directories(true)
        .precompressed_br()
        .precompressed_gzip();
    let static_files = tower_http::set_header::SetResponseHeader::overriding(
        serve_dir,
        header::CACHE_CONTROL,
        HeaderValue::from_static("no-cache"),
    );
    let researcher = || async {
        (
            [(header::CONTENT_SECURITY_POLICY, RESEARCHER_CSP), (header::CACHE_CONTROL, "no-store")],
            Html(pages::RESEARCHER_PAGE),
        )
    };
    let researcher_js = || async {
        (
            [
                (header::CONTENT_TYPE, "text/javascript; charset=utf-8"),
                (header::CONTENT_SECURITY_POLICY, RESEARCHER_CSP),
                (header::CACHE_CONTROL, "no-store"),
            ],
            pages::RESEARCHER_JS,
        )
    };
    let api = Router::new()
        .route("/sessions", post(create_session).fallback(method_not_allowed))
        .route("/sessions/{session}", get(get_session).delete(delete_session).fallback(method_not_allowed))
        .route("/sessions/{session}/log", get(get_log).post(post_log).fallback(method_not_allowed))
        .route("/sessions/{session}/questionnaire", post(post_questionnaire).fallback(method_not_allowed))
        .route("/sessions/{session}/finish", post(post_finish).fallback(method_not_allowed))
        .route(
            "/sessions/{session}/check",
            get(crate::check::get_check).post(crate::check::post_check).fallback(method_not_allowed),
        )
        .route(
            "/sessions/{session}/sound-check",
            get(crate::sound_check::get_sound_check)
                .post(crate::sound_check::post_sound_check)
                .fallback(method_not_allowed),
        )
        .route("/declines", post(crate::ending::post_decline).fallback(method_not_allowed))
        .route("/pilot-sessions", delete(delete_pilot_sessions).fallback(method_not_allowed))
        .route("/study", get(study_info))
        .route("/room/socket", get(crate::rooms::socket::room_socket))
        .route("/export/rooms.csv", get(export_rooms::rooms_csv))
        .route("/export/rooms/{room}/log", get(export_rooms::room_log))
        .route("/export/sessions.csv", get(export_rooms::sessions_csv))
        .route("/export/steps.csv", get(export_rooms::steps_csv))
        .route("/export/sessions.json", get(export::sessions_json))
        .route("/export/questionnaire.toml", get(export::questionnaire_toml))
        .route("/export/bonuses.csv", get(export::bonuses_csv))
        .route("/export/declines.csv", get(export::declines_csv))
        .route("/export/study.sqlite", get(export::sqlite))
        .route("/researcher/overview", get(pages::overview))
        .route("/researcher/funnel", get(dashboard::get_funnel))
        .route("/researcher/sessions", get(dashboard::get_sessions))
        .route("/researcher/analysis", get(dashboard::get_analysis))
        .route("/researcher/versions/{number}", get(dashboard::get_version))
        .fallback(api_not_found)
        .layer(header_layer(header::CACHE_CONTROL, "no-store"));
    Router::new()
        .nest("/api", api)
        .route("/healthz", get(healthz))
        .route("/", get(files::index))
        .route("/index.html", get(files::index))
        .route("/researcher", get(researcher))
        .route("/researcher.js", get(researcher_js))
        .route("/tables/{file}", get(files::tables))
        .route("/studio", get(|| async { axum::response::Redirect::permanent("studio/") }))
        .route("/studio/", get(studio::files))
        .route("/studio/login", post(studio::login))
        .route("/studio/publish", post(studio::publish))
        .route("/studio/{*rest}", get(studio::files))
        .route("/docs", get(|| async { axum::response::Redirect::permanent("docs/") }))
        .route("/docs/", get(docs::files))
        .route("/docs/{*rest}", get(docs::files))
        .fallback_service(static_files)
        .layer(header_layer(header::CACHE_CONTROL, "no-store"))
        .layer(header_layer(header::CONTENT_SECURITY_POLICY, PAGE_CSP))
        .layer(header_layer(header::X_CONTENT_TYPE_OPTIONS, "nosniff"))
        .layer(header_layer(header::REFERRER_POLICY, "no-referrer"))
        // One span per request (method, path, the client's address as
        // `ClientAddr` gives it: behind a trusted proxy the forwarded one),
        // responses and failures as debug and error events:
        // `RUST_LOG=tower_http=debug` shows them.
        .layer(tower_http::trace::TraceLayer::new_for_http().make_span_with(move |req: &axum::http::Request<_>| {
            let client = crate::client::client_of(req.extensions(), req.headers(), &proxies);
            tracing::debug_span!("request", method = %req.method(), uri = %req.uri(), client = ?client)
        }))
        .with_state(state)
}

/// [`router`], under the study's base path when it has one: a request for
/// `/burger/...` is served as `/...` (so every route, asset and the room
/// socket move together), `/burger` redirects to `/burger/` (the page's
/// relative links need the slash), and nothing else answers but 404.
pub fn app(state: Arc<AppState>) -> Router {
    let base = state.base_path.clone();
    let inner = router(state);
    if base.is_empty() {
        return inner;
    }
    Router::new().fallback(move |req: axum::extract::Request| {
        let (inner, base) = (inner.clone(), base.clone());
        async move {
            use axum::response::IntoResponse;
            use tower::ServiceExt;
            let path = req.uri().path().to_string();
            let query = req.uri().query().map(|q| format!("?{q}")).unwrap_or_default();
            if path == base {
                return axum::response::Redirect::permanent(&format!("{base}/{query}")).into_response();
            }
            let Some(rest) = path.strip_prefix(base.as_str()).filter(|r| r.starts_with('/')).map(String::from) else {
                return outside_base().await.into_response();
            };
            let (mut parts, body) = req.into_parts();
            let mut uri = parts.uri.clone().into_parts();
            uri.path_and_query = format!("{rest}{query}").parse().ok();
            match axum::http::Uri::from_parts(uri) {
                Ok(u) => parts.uri = u,
                Err(_) => return outside_base().await.into_response(),
            }
            match inner.oneshot(axum::extract::Request::from_parts(parts, body)).await {
                Ok(r) => r,
                Err(never) => match never {},
            }
        }
    })
}

async fn outside_base() -> AppError {
    AppError::new(ErrorCode::NotFound, "not under the study's base path")
}

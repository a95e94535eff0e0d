//! The router: the participant API, the researcher's routes (exports, the
//! overview), the researcher page, the tables, then the built game.

use std::sync::Arc;

use axum::Router;
use axum::http::{HeaderValue, header};
use axum::response::Html;
use axum::routing::{get, post};

use crate::AppState;
use crate::api::{
    create_session, delete_session, get_log, get_session, healthz, post_finish, post_log, post_questionnaire,
    study_info,
};
use crate::error::{AppError, ErrorCode};
use crate::{export, files, pages};

async fn api_not_found() -> AppError {
    AppError::new(ErrorCode::NotFound, "no such API route")
}

async fn method_not_allowed() -> AppError {
    AppError::new(ErrorCode::MethodNotAllowed, "this route does not take that method")
}

/// The router: API, researcher page, tables, then the static game.
pub fn router(state: Arc<AppState>) -> Router {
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
        .route("/export/sessions.csv", get(export::sessions_csv))
        .route("/export/steps.csv", get(export::steps_csv))
        .route("/export/sessions.json", get(export::sessions_json))
        .route("/export/study.sqlite", get(export::sqlite))
        .route("/researcher/overview", get(pages::overview))
        .fallback(api_not_found);
    Router::new()
        .nest("/api", api)
        .route("/healthz", get(healthz))
        .route("/", get(files::index))
        .route("/index.html", get(files::index))
        .route("/researcher", get(|| async { Html(pages::RESEARCHER_PAGE) }))
        .route("/tables/{file}", get(files::tables))
        .fallback_service(serve_dir)
        .layer(no_store)
        .with_state(state)
}

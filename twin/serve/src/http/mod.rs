//! The HTTP server: the JSON API under `/api/`, the web page at `/`.

pub mod api;
pub mod auth;
pub mod error;
pub mod events;
pub mod files;
pub mod submit;
pub mod views;
pub mod web;

use std::sync::Arc;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post};

use crate::service::Service;

/// The routes (see docs/openapi.yaml).
pub fn router(svc: Arc<Service>) -> Router {
    let max_body = usize::try_from(svc.config.limits.max_request_bytes).unwrap_or(usize::MAX);
    let api = Router::new()
        .route("/login", post(api::login))
        .route("/logout", post(api::logout))
        .route("/me", get(api::me))
        .route(
            "/experiments",
            get(api::list)
                .post(submit::submit)
                .layer(DefaultBodyLimit::max(max_body)),
        )
        .route("/experiments/{id}", get(api::get))
        .route("/experiments/{id}/cancel", post(api::cancel))
        .route("/experiments/{id}/events", get(events::one))
        .route("/experiments/{id}/files", get(files::list))
        .route("/experiments/{id}/files/{*path}", get(files::download))
        .route("/experiments/{id}/archive", get(files::archive))
        .route("/events", get(events::all))
        .route("/queue", get(api::queue))
        .fallback(|| async { error::ApiError::not_found("such API route") })
        // Everything else has small bodies.
        .layer(DefaultBodyLimit::max(64 << 10));
    Router::new()
        .nest("/api", api)
        .merge(web::routes())
        .with_state(svc)
}

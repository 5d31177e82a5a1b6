//! The JSON API's handlers (but submission, in `submit`): session, the
//! caller's experiments, one experiment, cancel, the queue.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::IntoResponse;
use serde::{Deserialize, Serialize};

use super::auth::{COOKIE, Caller, authenticate};
use super::error::ApiError;
use super::views::{DetailView, ExperimentView};
use crate::experiments::{self, CancelOutcome, Experiment};
use crate::service::Service;
use crate::state::State as St;
use crate::users::User;

/// The experiment `id` if `user` may see it (their own; any for an
/// admin). Someone else's is "not found", as one that does not exist.
pub fn visible(svc: &Service, user: &User, id: &str) -> Result<Experiment, ApiError> {
    let valid = id.len() == 32 && id.chars().all(|c| c.is_ascii_hexdigit());
    let e = if valid {
        experiments::get(&svc.db, id)?
    } else {
        None
    };
    match e {
        Some(e) if e.user_id == user.id || user.is_admin() => Ok(e),
        _ => Err(ApiError::not_found("such experiment")),
    }
}

#[derive(Deserialize)]
pub struct Login {
    pub token: String,
}

/// `POST /api/login {"token"}`: checks the token and keeps it in an
/// HttpOnly, SameSite=Strict cookie for the web page.
pub async fn login(
    State(svc): State<Arc<Service>>,
    Json(body): Json<Login>,
) -> Result<impl IntoResponse, ApiError> {
    let token = body.token.trim().to_string();
    let user = authenticate(&svc, token.clone()).await?;
    let mut headers = HeaderMap::new();
    let cookie = format!("{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/");
    headers.insert(
        header::SET_COOKIE,
        HeaderValue::from_str(&cookie).map_err(|_| {
            ApiError::field("token", "the token has characters a token cannot have")
        })?,
    );
    Ok((headers, Json(user)))
}

/// `POST /api/logout`: forgets the cookie.
pub async fn logout() -> impl IntoResponse {
    (
        StatusCode::NO_CONTENT,
        [(
            header::SET_COOKIE,
            format!("{COOKIE}=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0"),
        )],
    )
}

/// `GET /api/me`.
pub async fn me(Caller(user): Caller) -> Json<User> {
    Json(user)
}

#[derive(Deserialize)]
pub struct ListQuery {
    /// At most this many, newest first (default 100, at most 1000).
    pub limit: Option<usize>,
}

#[derive(Serialize)]
pub struct List {
    pub experiments: Vec<ExperimentView>,
}

/// `GET /api/experiments`: the caller's experiments (an admin's: all).
pub async fn list(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
    Query(q): Query<ListQuery>,
) -> Result<Json<List>, ApiError> {
    let limit = q.limit.unwrap_or(100).clamp(1, 1000);
    let rows = experiments::list(&svc.db, (!user.is_admin()).then_some(user.id), limit)?;
    let experiments = rows
        .iter()
        .map(|e| ExperimentView::of(&svc, e))
        .collect::<Result<_, _>>()?;
    Ok(Json(List { experiments }))
}

/// `GET /api/experiments/{id}`: settings, state, history, files.
pub async fn get(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
    Path(id): Path<String>,
) -> Result<Json<DetailView>, ApiError> {
    let e = visible(&svc, &user, &id)?;
    Ok(Json(DetailView::of(&svc, &e)?))
}

/// `POST /api/experiments/{id}/cancel`: by its owner or an admin.
pub async fn cancel(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
    Path(id): Path<String>,
) -> Result<impl IntoResponse, ApiError> {
    let e = visible(&svc, &user, &id)?;
    match experiments::request_cancel(&svc.db, svc.clock.as_ref(), e.seq, &user.name)? {
        CancelOutcome::Cancelled(_) => {
            svc.announce(
                &e,
                St::Cancelled,
                Some(format!("cancelled by {}", user.name)),
            );
        }
        CancelOutcome::Requested(_) => {}
        CancelOutcome::Final(s) => {
            return Err(ApiError::new(
                StatusCode::CONFLICT,
                "final",
                format!("the experiment is {s} already"),
            ));
        }
    }
    let e = visible(&svc, &user, &id)?;
    Ok((StatusCode::ACCEPTED, Json(ExperimentView::of(&svc, &e)?)))
}

#[derive(Serialize)]
pub struct Queue {
    /// Running, then queued (in order), then verifying and submitted.
    pub experiments: Vec<ExperimentView>,
    pub running: usize,
    pub queued: usize,
    pub verifying: usize,
    pub submitted: usize,
    pub workers: usize,
    pub verifiers: usize,
}

/// `GET /api/queue` (admins): everything not final, in the order it is
/// taken.
pub async fn queue(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
) -> Result<Json<Queue>, ApiError> {
    if !user.is_admin() {
        return Err(ApiError::forbidden("the queue is for admins"));
    }
    let rows = experiments::pending(&svc.db)?;
    let count = |s: St| rows.iter().filter(|e| e.state == s).count();
    Ok(Json(Queue {
        running: count(St::Running),
        queued: count(St::Queued),
        verifying: count(St::Verifying),
        submitted: count(St::Submitted),
        workers: svc.config.workers,
        verifiers: svc.config.verifiers,
        experiments: rows
            .iter()
            .map(|e| ExperimentView::of(&svc, e))
            .collect::<Result<_, _>>()?,
    }))
}

//! Live state changes as server-sent events: `GET /api/events` (every
//! experiment the caller may see) and `GET /api/experiments/{id}/events`
//! (one, starting with its current state and ending at a final one). Each
//! event is `event: state`, `data: {"id", "state", "at", "reason"}`; a
//! client that fell behind gets `event: resync` and should re-read.

use std::convert::Infallible;
use std::sync::Arc;

use axum::extract::{Path, State};
use axum::response::Sse as SseResponse;
use axum::response::sse::{Event as Sse, KeepAlive};
use futures_util::Stream;
use tokio::sync::broadcast::error::RecvError;

use super::api::visible;
use super::auth::Caller;
use super::error::ApiError;
use crate::service::{Event, Service};
use crate::users::User;

struct Follow {
    svc: Arc<Service>,
    rx: tokio::sync::broadcast::Receiver<Event>,
    user: User,
    /// Only this experiment, and stop after its final state.
    only: Option<String>,
    first: Option<Event>,
    done: bool,
}

impl Follow {
    fn admits(&self, e: &Event) -> bool {
        match &self.only {
            Some(id) => *id == e.id,
            None => self.user.is_admin() || e.user_id == self.user.id,
        }
    }

    fn send(&mut self, e: &Event) -> Sse {
        if self.only.is_some() && e.state.is_final() {
            self.done = true;
        }
        Sse::default()
            .event("state")
            .json_data(e)
            .unwrap_or_else(|_| Sse::default().event("resync").data("{}"))
    }
}

fn stream(f: Follow) -> impl Stream<Item = Result<Sse, Infallible>> {
    futures_util::stream::unfold(Some(f), |f| async move {
        let mut f = f?;
        if f.done {
            return None;
        }
        if let Some(e) = f.first.take() {
            let ev = f.send(&e);
            return Some((Ok(ev), Some(f)));
        }
        let mut stop = f.svc.shutdown_signal();
        loop {
            tokio::select! {
                r = f.rx.recv() => match r {
                    Ok(e) if f.admits(&e) => {
                        let ev = f.send(&e);
                        return Some((Ok(ev), Some(f)));
                    }
                    Ok(_) => {}
                    Err(RecvError::Lagged(_)) => {
                        return Some((Ok(Sse::default().event("resync").data("{}")), Some(f)));
                    }
                    Err(RecvError::Closed) => return None,
                },
                _ = stop.wait_for(|s| *s) => return None,
            }
        }
    })
}

/// `GET /api/events`.
pub async fn all(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
) -> SseResponse<impl Stream<Item = Result<Sse, Infallible>>> {
    let rx = svc.events.subscribe();
    SseResponse::new(stream(Follow {
        svc,
        rx,
        user,
        only: None,
        first: None,
        done: false,
    }))
    .keep_alive(KeepAlive::default())
}

/// `GET /api/experiments/{id}/events`.
pub async fn one(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
    Path(id): Path<String>,
) -> Result<SseResponse<impl Stream<Item = Result<Sse, Infallible>>>, ApiError> {
    // Subscribe before reading the state, so no change falls in between.
    let rx = svc.events.subscribe();
    let e = visible(&svc, &user, &id)?;
    let first = Event {
        id: e.id.clone(),
        user_id: e.user_id,
        state: e.state,
        at: e.updated.rfc3339(),
        reason: e.reason.clone(),
    };
    Ok(SseResponse::new(stream(Follow {
        svc,
        rx,
        user,
        only: Some(e.id),
        first: Some(first),
        done: false,
    }))
    .keep_alive(KeepAlive::default()))
}

//! What the API shows of an experiment (JSON).

use serde::Serialize;

use super::error::ApiError;
use crate::blobs::FileEntry;
use crate::experiments::{self, Experiment, Settings};
use crate::service::Service;
use crate::state::State;

#[derive(Debug, Serialize)]
pub struct Links {
    #[serde(rename = "self")]
    pub this: String,
    pub files: String,
    pub archive: String,
    pub events: String,
    pub cancel: String,
}

/// An experiment in a list.
#[derive(Debug, Serialize)]
pub struct ExperimentView {
    pub id: String,
    pub name: String,
    pub owner: String,
    pub state: State,
    pub reason: Option<String>,
    pub submitted_at: String,
    pub updated_at: String,
    pub settings: Settings,
    /// Place in the run queue while queued (1: next).
    pub queue_position: Option<u64>,
    pub attempts: u32,
    pub cancel_requested: bool,
    /// The service's decision on the verification.
    pub verdict: Option<serde_json::Value>,
    /// The run's digest: damage, S, s_i, checks, the script's ending.
    pub outcome: Option<serde_json::Value>,
    pub links: Links,
}

impl ExperimentView {
    pub fn of(svc: &Service, e: &Experiment) -> Result<Self, ApiError> {
        let base = format!("/api/experiments/{}", e.id);
        Ok(Self {
            id: e.id.clone(),
            name: e.name.clone(),
            owner: e.owner.clone(),
            state: e.state,
            reason: e.reason.clone(),
            submitted_at: e.submitted.rfc3339(),
            updated_at: e.updated.rfc3339(),
            settings: e.settings.clone(),
            queue_position: experiments::queue_position(&svc.db, e)?,
            attempts: e.attempts,
            cancel_requested: e.cancel_requested,
            verdict: e.verdict.clone(),
            outcome: e.outcome.clone(),
            links: Links {
                files: format!("{base}/files"),
                archive: format!("{base}/archive"),
                events: format!("{base}/events"),
                cancel: format!("{base}/cancel"),
                this: base,
            },
        })
    }
}

#[derive(Debug, Serialize)]
pub struct TransitionView {
    pub from: Option<State>,
    pub to: State,
    pub at: String,
    pub reason: Option<String>,
}

/// One experiment with its history and files.
#[derive(Debug, Serialize)]
pub struct DetailView {
    #[serde(flatten)]
    pub experiment: ExperimentView,
    pub transitions: Vec<TransitionView>,
    pub files: Vec<FileView>,
}

#[derive(Debug, Serialize)]
pub struct FileView {
    pub path: String,
    pub bytes: u64,
    pub url: String,
}

impl FileView {
    #[must_use]
    pub fn of(id: &str, f: FileEntry) -> Self {
        Self {
            url: format!("/api/experiments/{id}/files/{}", f.path),
            path: f.path,
            bytes: f.bytes,
        }
    }
}

impl DetailView {
    pub fn of(svc: &Service, e: &Experiment) -> Result<Self, ApiError> {
        Ok(Self {
            experiment: ExperimentView::of(svc, e)?,
            transitions: experiments::transitions(&svc.db, e.seq)?
                .into_iter()
                .map(|t| TransitionView {
                    from: t.from,
                    to: t.to,
                    at: t.at.rfc3339(),
                    reason: t.reason,
                })
                .collect(),
            files: svc
                .blobs
                .files(&e.id)
                .into_iter()
                .map(|f| FileView::of(&e.id, f))
                .collect(),
        })
    }
}

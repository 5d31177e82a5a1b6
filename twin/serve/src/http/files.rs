//! Downloads: an experiment's files one by one (with ranges, so the page's
//! video can seek) and all of them as one zip.

use std::sync::Arc;

use axum::Json;
use axum::body::Body;
use axum::extract::{Path, Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use tower::ServiceExt;
use tower_http::services::ServeFile;

use super::api::visible;
use super::auth::Caller;
use super::error::ApiError;
use super::views::FileView;
use crate::service::Service;

#[derive(Serialize)]
pub struct Files {
    pub files: Vec<FileView>,
    pub archive: String,
}

/// `GET /api/experiments/{id}/files`.
pub async fn list(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
    Path(id): Path<String>,
) -> Result<Json<Files>, ApiError> {
    let e = visible(&svc, &user, &id)?;
    Ok(Json(Files {
        files: svc
            .blobs
            .files(&e.id)
            .into_iter()
            .map(|f| FileView::of(&e.id, f))
            .collect(),
        archive: format!("/api/experiments/{}/archive", e.id),
    }))
}

/// Uploaded files are served as data, never as a page of this site.
fn harden(r: &mut Response) {
    let h = r.headers_mut();
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("sandbox; default-src 'none'"),
    );
}

/// `GET /api/experiments/{id}/files/{*path}`: a file the store lists.
pub async fn download(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
    Path((id, path)): Path<(String, String)>,
    req: Request,
) -> Result<Response, ApiError> {
    let e = visible(&svc, &user, &id)?;
    let Some((file, _)) = svc.blobs.file(&e.id, &path) else {
        return Err(ApiError::not_found("such file"));
    };
    let mut r = ServeFile::new(file)
        .oneshot(req)
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?
        .map(Body::new);
    let name = path.rsplit('/').next().unwrap_or("file");
    let inline = [".mp4", ".png", ".txt", ".json", ".log"]
        .iter()
        .any(|x| name.ends_with(x));
    if !inline && let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}\"")) {
        r.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    if name.ends_with(".py")
        || name.ends_with(".toml")
        || name.ends_with(".log")
        || name.ends_with(".txt")
    {
        r.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/plain; charset=utf-8"),
        );
    }
    harden(&mut r);
    Ok(r)
}

/// `GET /api/experiments/{id}/archive`: every file in one zip, written to
/// a temporary file (unlinked once open) and streamed.
pub async fn archive(
    State(svc): State<Arc<Service>>,
    Caller(user): Caller,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let e = visible(&svc, &user, &id)?;
    let svc2 = Arc::clone(&svc);
    let eid = e.id.clone();
    let file = tokio::task::spawn_blocking(move || -> Result<std::fs::File, ApiError> {
        let path = svc2.blobs.archive(&eid)?;
        let f = std::fs::File::open(&path).map_err(|e| ApiError::internal(e.to_string()))?;
        let _ = std::fs::remove_file(&path);
        Ok(f)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))??;
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    let stream = tokio_util::io::ReaderStream::new(tokio::fs::File::from_std(file));
    let mut r = Response::new(Body::from_stream(stream));
    *r.status_mut() = StatusCode::OK;
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/zip"),
    );
    h.insert(header::CONTENT_LENGTH, HeaderValue::from(len));
    if let Ok(v) =
        HeaderValue::from_str(&format!("attachment; filename=\"experiment-{}.zip\"", e.id))
    {
        h.insert(header::CONTENT_DISPOSITION, v);
    }
    harden(&mut r);
    Ok(r.into_response())
}

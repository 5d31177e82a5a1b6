//! `POST /api/experiments`: the multipart form of a submission, streamed to
//! the staging folder with its limits, then validated and stored.
//!
//! Whatever is wrong, the rest of the request body is read (up to the
//! request limit) before the answer goes out, so the client reads the
//! answer instead of a reset connection. A request that declares more than
//! the limit in its `Content-Length` is refused at once, before any of its
//! body is read.

use std::io::Write;
use std::sync::Arc;

use axum::Json;
use axum::extract::multipart::Field;
use axum::extract::{Multipart, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::IntoResponse;

use super::auth::Caller;
use super::error::ApiError;
use super::views::ExperimentView;
use crate::blobs::{Staged, safe_name};
use crate::experiments::{self, Kind};
use crate::service::Service;
use crate::state::State as St;
use crate::submit::{BUNDLE_FILE, Received, validate};

/// Text fields are short.
const MAX_TEXT_BYTES: usize = 1024;

pub async fn submit(
    State(svc): State<Arc<Service>>,
    headers: HeaderMap,
    caller: Result<Caller, ApiError>,
    mut form: Multipart,
) -> Result<impl IntoResponse, ApiError> {
    let max = svc.config.limits.max_request_bytes;
    let declared = headers
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.trim().parse::<u64>().ok());
    if let Some(n) = declared.filter(|n| *n > max) {
        return Err(ApiError::too_large(
            "request",
            format!("the request declares {n} bytes; a submission may have at most {max}"),
        ));
    }
    let caller = match caller {
        Ok(c) => c,
        Err(e) => return Err(drain(&mut form, e).await),
    };
    let user = caller.0;
    if let Err(retry) = svc.rate.take(user.id) {
        let mut e = ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "rate_limited",
            format!(
                "too many submissions: at most {} at once and {} a minute; try again in {} s",
                svc.config.limits.submission_burst,
                svc.config.limits.submissions_per_minute,
                retry.seconds()
            ),
        );
        e.retry_after_s = Some(retry.seconds());
        return Err(drain(&mut form, e).await);
    }
    let staged = match svc.blobs.stage() {
        Ok(s) => s,
        Err(e) => return Err(drain(&mut form, e.into()).await),
    };
    let received = match receive(&svc, &staged, &mut form).await {
        Ok(r) => r,
        Err(e) => return Err(drain(&mut form, e).await),
    };
    let active = experiments::active_count(&svc.db, user.id)?;
    if active >= u64::from(svc.config.limits.max_active_per_user) {
        return Err(ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "too_many_active",
            format!(
                "you have {active} experiments waiting or running (the limit is {}); wait for some to finish",
                svc.config.limits.max_active_per_user
            ),
        ));
    }
    let svc2 = Arc::clone(&svc);
    let user_id = user.id;
    let e = tokio::task::spawn_blocking(move || -> Result<experiments::Experiment, ApiError> {
        let v = validate(&svc2.config, &svc2.python, staged.path(), received)?;
        let id = crate::users::random_id(16);
        let settings = serde_json::to_string_pretty(&v.settings).expect("settings serialize");
        svc2.blobs.commit_upload(staged, &id, &settings)?;
        if let Some(world) = &v.world {
            crate::blobs::write_atomic(&svc2.blobs.dir(&id).join("world.toml"), world.as_bytes())?;
        }
        let e = experiments::insert(
            &svc2.db,
            svc2.clock.as_ref(),
            &id,
            user_id,
            &v.name,
            &v.settings,
        )?;
        svc2.announce(&e, St::Submitted, None);
        Ok(e)
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))??;
    let view = ExperimentView::of(&svc, &e)?;
    let mut headers = HeaderMap::new();
    if let Ok(v) = HeaderValue::from_str(&format!("/api/experiments/{}", e.id)) {
        headers.insert(header::LOCATION, v);
    }
    Ok((StatusCode::CREATED, headers, Json(view)))
}

/// Reads the rest of the form, throwing it away, and returns `e`.
async fn drain(form: &mut Multipart, e: ApiError) -> ApiError {
    while let Ok(Some(mut f)) = form.next_field().await {
        while let Ok(Some(_)) = f.chunk().await {}
    }
    e
}

fn multipart_error(e: axum::extract::multipart::MultipartError) -> ApiError {
    if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
        ApiError::new(StatusCode::PAYLOAD_TOO_LARGE, "too_large", e.body_text())
    } else {
        ApiError::field(
            "form",
            format!("the form is not readable multipart data: {}", e.body_text()),
        )
    }
}

async fn receive(
    svc: &Service,
    staged: &Staged,
    form: &mut Multipart,
) -> Result<Received, ApiError> {
    let limits = &svc.config.limits;
    let mut r = Received::default();
    while let Some(mut field) = form.next_field().await.map_err(multipart_error)? {
        let name = field.name().unwrap_or_default().to_string();
        match name.as_str() {
            "script" | "scene" => {
                if r.main.is_some() {
                    return Err(ApiError::field(
                        &name,
                        "one main file only (`script` or `scene`)",
                    ));
                }
                let (kind, ext) = if name == "script" {
                    (Kind::Script, ".py")
                } else {
                    (Kind::Scene, ".toml")
                };
                let file = file_name(&field, &name)?;
                if !file.ends_with(ext) {
                    return Err(ApiError::field(
                        &name,
                        format!("the {name} must be a {ext} file, not {file:?}"),
                    ));
                }
                save(&mut field, &name, staged, &file, limits.max_file_bytes).await?;
                r.main = Some((kind, file));
            }
            "files" => {
                let file = file_name(&field, &name)?;
                if r.files.contains(&file) {
                    return Err(ApiError::field(
                        "files",
                        format!("the file {file:?} is given twice"),
                    ));
                }
                if r.files.len() >= limits.max_files {
                    return Err(ApiError::too_large(
                        "files",
                        format!("more than {} extra files", limits.max_files),
                    ));
                }
                save(&mut field, &name, staged, &file, limits.max_file_bytes).await?;
                r.files.push(file);
            }
            "bundle" => {
                if r.bundle {
                    return Err(ApiError::field("bundle", "one bundle only"));
                }
                save(
                    &mut field,
                    &name,
                    staged,
                    BUNDLE_FILE,
                    limits.max_file_bytes,
                )
                .await?;
                r.bundle = true;
            }
            _ => {
                let mut value = Vec::new();
                while let Some(chunk) = field.chunk().await.map_err(multipart_error)? {
                    value.extend_from_slice(&chunk);
                    if value.len() > MAX_TEXT_BYTES {
                        return Err(ApiError::field(
                            &name,
                            format!("{name} is longer than {MAX_TEXT_BYTES} bytes"),
                        ));
                    }
                }
                let value = String::from_utf8(value)
                    .map_err(|_| ApiError::field(&name, format!("{name} is not UTF-8 text")))?;
                if r.text.insert(name.clone(), value).is_some() {
                    return Err(ApiError::field(&name, format!("{name} is given twice")));
                }
            }
        }
    }
    if let Some((_, main)) = &r.main
        && r.files.contains(main)
    {
        return Err(ApiError::field(
            "files",
            format!("an extra file has the main file's name {main:?}"),
        ));
    }
    Ok(r)
}

/// The field's file name, if it is a plain, safe one.
fn file_name(field: &Field<'_>, name: &str) -> Result<String, ApiError> {
    let file = field.file_name().ok_or_else(|| {
        ApiError::field(name, format!("{name} must be a file (with a file name)"))
    })?;
    safe_name(file)
        .map(str::to_string)
        .map_err(|m| ApiError::field(name, m))
}

/// Streams a file field to `staged/<file>`, at most `max` bytes.
async fn save(
    field: &mut Field<'_>,
    name: &str,
    staged: &Staged,
    file: &str,
    max: u64,
) -> Result<(), ApiError> {
    let path = staged.path().join(file);
    let mut out = std::fs::File::create(&path).map_err(|e| ApiError::internal(e.to_string()))?;
    let mut n = 0u64;
    while let Some(chunk) = field.chunk().await.map_err(multipart_error)? {
        n += chunk.len() as u64;
        if n > max {
            drop(out);
            let _ = std::fs::remove_file(&path);
            return Err(ApiError::too_large(
                name,
                format!("{file:?} is larger than {max} bytes (the limit for one file)"),
            ));
        }
        out.write_all(&chunk)
            .map_err(|e| ApiError::internal(e.to_string()))?;
    }
    Ok(())
}

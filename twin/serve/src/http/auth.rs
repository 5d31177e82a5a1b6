//! Who is asking: every API request but `POST /api/login` carries a token,
//! as `Authorization: Bearer <token>` (scripts, CI) or as the `twin_token`
//! cookie `POST /api/login` sets (the web page). A request authenticated by
//! the cookie that changes something must also carry `X-Twin-Request: 1`,
//! which a page of another site cannot send (no cross-site request forgery).

use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::http::{Method, header};

use super::error::ApiError;
use crate::service::Service;
use crate::users::User;

/// The cookie the web page's session is in.
pub const COOKIE: &str = "twin_token";
/// The header cookie-authenticated requests that change something carry.
pub const REQUEST_HEADER: &str = "x-twin-request";

/// The authenticated caller.
pub struct Caller(pub User);

/// The token of a request and whether it came in the cookie.
fn token(parts: &Parts) -> Option<(String, bool)> {
    if let Some(v) = parts.headers.get(header::AUTHORIZATION) {
        let v = v.to_str().ok()?;
        let t = v
            .strip_prefix("Bearer ")
            .or_else(|| v.strip_prefix("bearer "))?;
        return Some((t.trim().to_string(), false));
    }
    for v in parts.headers.get_all(header::COOKIE) {
        let Ok(v) = v.to_str() else { continue };
        for pair in v.split(';') {
            if let Some((k, val)) = pair.trim().split_once('=')
                && k == COOKIE
            {
                return Some((val.to_string(), true));
            }
        }
    }
    None
}

/// The user of `token`, checked off the async runtime (Argon2 is slow on
/// purpose).
pub async fn authenticate(svc: &Arc<Service>, token: String) -> Result<User, ApiError> {
    let svc = Arc::clone(svc);
    let user = tokio::task::spawn_blocking(move || svc.auth.authenticate(&svc.db, &token))
        .await
        .map_err(|e| ApiError::internal(e.to_string()))??;
    user.ok_or_else(|| ApiError::unauthorized("the token is not valid"))
}

impl FromRequestParts<Arc<Service>> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, svc: &Arc<Service>) -> Result<Self, ApiError> {
        let Some((token, from_cookie)) = token(parts) else {
            return Err(ApiError::unauthorized(
                "no token: send `Authorization: Bearer <token>` (or log in on the web page)",
            ));
        };
        let safe = matches!(parts.method, Method::GET | Method::HEAD);
        if from_cookie && !safe && !parts.headers.contains_key(REQUEST_HEADER) {
            return Err(ApiError::forbidden(
                "a request authenticated by the session cookie must carry `X-Twin-Request: 1`",
            ));
        }
        Ok(Caller(authenticate(svc, token).await?))
    }
}

//! The control token (Franka Desk's): one client at a time holds control of the robot; the
//! others watch. Every request that moves the robot or changes the cell — commands, recovery,
//! loading, demonstrations, augmentation, executions, recordings, cancelling a job — is
//! refused with 403 for a client that does not hold it while another does (it sends the token
//! it was given as `X-Control-Token`). The e-stop is never refused. While nobody holds
//! control, any client with the server's token may command (a single technician need not
//! take it). Taking it while another holds it is refused with 409 naming the holder.

use std::sync::Mutex;

use axum::Json;
use axum::extract::{Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};

use super::error::{ApiError, ErrorBody, parse_json};
use super::state::AppState;

/// The header a controlling client sends its control token in.
pub const CONTROL_HEADER: &str = "x-control-token";

#[derive(Debug, Clone)]
struct Holder {
    token: String,
    client: String,
    since_ms: f64,
}

/// Who holds control.
#[derive(Debug, Default)]
pub struct Control {
    holder: Mutex<Option<Holder>>,
}

/// Who holds control, as the API shows it (never the token).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct ControlState {
    /// The holder's name, when someone holds it.
    pub holder: Option<String>,
    /// Since when, ms since the Unix epoch.
    pub since_ms: Option<f64>,
}

/// The control token, to the client that took it.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Granted {
    pub client: String,
    /// Send as `X-Control-Token` with every command.
    pub control_token: String,
}

/// Who asks.
#[derive(Debug, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub(super) struct TakeRequest {
    /// A name for people ("bench 2", "alice"): 1–64 characters.
    client: String,
}

impl Control {
    fn lock(&self) -> std::sync::MutexGuard<'_, Option<Holder>> {
        self.holder.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn state(&self) -> ControlState {
        let h = self.lock();
        ControlState {
            holder: h.as_ref().map(|h| h.client.clone()),
            since_ms: h.as_ref().map(|h| h.since_ms),
        }
    }

    /// Whether a request carrying `token` may command: nobody holds control, or it does.
    fn allows(&self, token: Option<&str>) -> Result<(), String> {
        match self.lock().as_ref() {
            None => Ok(()),
            Some(h) if token == Some(h.token.as_str()) => Ok(()),
            Some(h) => Err(format!(
                "'{}' has control of the robot: watch, or ask them to release it (POST \
                 /api/v1/control/release); the e-stop works for everyone",
                h.client
            )),
        }
    }
}

fn now_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

/// The middleware on every controlled route.
pub(super) async fn require(State(s): State<AppState>, req: Request, next: Next) -> Response {
    let token = req
        .headers()
        .get(CONTROL_HEADER)
        .and_then(|v| v.to_str().ok());
    match s.control.allows(token) {
        Ok(()) => next.run(req).await,
        Err(message) => (
            axum::http::StatusCode::FORBIDDEN,
            Json(ErrorBody { error: message }),
        )
            .into_response(),
    }
}

/// Who holds control of the robot.
#[utoipa::path(get, path = "/api/v1/control", tag = "control",
    responses((status = 200, body = ControlState)))]
pub(super) async fn state(State(s): State<AppState>) -> Json<ControlState> {
    Json(s.control.state())
}

/// Takes control of the robot (409 while another client holds it).
#[utoipa::path(post, path = "/api/v1/control", tag = "control", request_body = TakeRequest,
    responses((status = 200, body = Granted), (status = 400, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn take(
    State(s): State<AppState>,
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<Json<Granted>, ApiError> {
    let req: TakeRequest = parse_json("control", body)?;
    let name = req.client.trim();
    if name.is_empty() || name.chars().count() > 64 {
        return Err(ApiError::BadRequest(
            "control: client must be a name of 1–64 characters".into(),
        ));
    }
    let mut h = s.control.lock();
    if let Some(holder) = h.as_ref() {
        return Err(ApiError::Conflict(format!(
            "'{}' has control of the robot: it must release it first",
            holder.client
        )));
    }
    let token = super::access::random_hex(16);
    *h = Some(Holder {
        token: token.clone(),
        client: name.to_string(),
        since_ms: now_ms(),
    });
    tracing::info!(client = name, "took control of the robot");
    Ok(Json(Granted {
        client: name.to_string(),
        control_token: token,
    }))
}

/// Releases control (the holder only: its `X-Control-Token`).
#[utoipa::path(post, path = "/api/v1/control/release", tag = "control",
    responses((status = 200, body = ControlState), (status = 403, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn release(
    State(s): State<AppState>,
    headers: axum::http::HeaderMap,
) -> Result<Json<ControlState>, ApiError> {
    let token = headers.get(CONTROL_HEADER).and_then(|v| v.to_str().ok());
    {
        let mut h = s.control.lock();
        match h.as_ref() {
            None => return Err(ApiError::Conflict("nobody holds control".into())),
            Some(holder) if Some(holder.token.as_str()) == token => {
                tracing::info!(client = %holder.client, "released control of the robot");
                *h = None;
            }
            Some(holder) => {
                return Err(ApiError::Forbidden(format!(
                    "'{}' has control of the robot: only it can release it",
                    holder.client
                )));
            }
        }
    }
    Ok(Json(s.control.state()))
}

//! The control token (Franka Desk's): one client at a time holds control of the robot; the
//! others watch. Every request that moves the robot, changes the cell or starts work —
//! commands, guiding, recovery, loading, demonstrations, augmentation, executions,
//! evaluations, recordings, cancelling a job — is refused with 403 for a client that does not
//! hold it while another does (it sends the token it was given as `X-Control-Token`). The
//! e-stop is never refused. While nobody holds control, any client with the server's token may
//! command (a single technician need not take it). Taking it while another holds it is
//! refused with 409 naming the holder.
//!
//! **Hand-over**: a client asks for control (`POST /api/v1/control/request`) and gets a control
//! token that is not valid yet; the holder sees the request (`GET /api/v1/control`, and a
//! `control` message on the stream) and hands over (`…/hand-over`: the requester's token
//! becomes the one, the holder's stops working) or declines (`…/decline`). One request waits
//! at a time, for at most [`REQUEST_TTL_SECS`].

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

/// How long a request for control waits for the holder's answer, s.
pub const REQUEST_TTL_SECS: f64 = 120.0;

#[derive(Debug, Default)]
struct Holders {
    holder: Option<Holder>,
    /// A client waiting for the holder to hand over (its token not valid yet).
    requested: Option<Holder>,
}

impl Holders {
    /// Drops a request older than [`REQUEST_TTL_SECS`], or one left with nobody to answer.
    fn expire(&mut self) {
        if self.requested.as_ref().is_some_and(|r| {
            now_ms() - r.since_ms > REQUEST_TTL_SECS * 1e3 || self.holder.is_none()
        }) {
            self.requested = None;
        }
    }
}

/// Who holds control, and who asked for it.
#[derive(Debug, Default)]
pub struct Control {
    holder: Mutex<Holders>,
}

/// Who holds control, as the API shows it (never the token).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct ControlState {
    /// The holder's name, when someone holds it.
    pub holder: Option<String>,
    /// Since when, ms since the Unix epoch.
    pub since_ms: Option<f64>,
    /// The client waiting for the holder to hand over, if any.
    pub requested_by: Option<String>,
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
    fn lock(&self) -> std::sync::MutexGuard<'_, Holders> {
        let mut h = self.holder.lock().unwrap_or_else(|p| p.into_inner());
        h.expire();
        h
    }

    fn state(&self) -> ControlState {
        let h = self.lock();
        ControlState {
            holder: h.holder.as_ref().map(|h| h.client.clone()),
            since_ms: h.holder.as_ref().map(|h| h.since_ms),
            requested_by: h.requested.as_ref().map(|r| r.client.clone()),
        }
    }

    /// Whether a request carrying `token` may command: nobody holds control, or it does.
    fn allows(&self, token: Option<&str>) -> Result<(), String> {
        match self.lock().holder.as_ref() {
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
    let name = client_name(&req)?;
    let mut h = s.control.lock();
    if let Some(holder) = h.holder.as_ref() {
        return Err(ApiError::Conflict(format!(
            "'{}' has control of the robot: it must release it first",
            holder.client
        )));
    }
    let token = super::access::random_hex(16);
    h.holder = Some(Holder {
        token: token.clone(),
        client: name.to_string(),
        since_ms: now_ms(),
    });
    drop(h);
    tracing::info!(client = name, "took control of the robot");
    publish(&s);
    Ok(Json(Granted {
        client: name.to_string(),
        control_token: token,
    }))
}

fn client_name(req: &TakeRequest) -> Result<&str, ApiError> {
    let name = req.client.trim();
    if name.is_empty() || name.chars().count() > 64 {
        return Err(ApiError::BadRequest(
            "control: client must be a name of 1–64 characters".into(),
        ));
    }
    Ok(name)
}

/// Tells the stream who holds control now.
fn publish(s: &AppState) {
    let state = s.control.state();
    s.hub.publish(crate::stream::Body::Control {
        holder: state.holder,
        requested_by: state.requested_by,
    });
}

/// Asks the holder for control: the token given is valid once the holder hands over (409
/// while nobody holds it — take it — or another request waits).
#[utoipa::path(post, path = "/api/v1/control/request", tag = "control",
    request_body = TakeRequest,
    responses((status = 202, body = Granted), (status = 400, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn request(
    State(s): State<AppState>,
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<(axum::http::StatusCode, Json<Granted>), ApiError> {
    let req: TakeRequest = parse_json("control request", body)?;
    let name = client_name(&req)?;
    let mut h = s.control.lock();
    let Some(holder) = h.holder.as_ref() else {
        return Err(ApiError::Conflict(
            "nobody holds control: take it (POST /api/v1/control)".into(),
        ));
    };
    if let Some(r) = h.requested.as_ref() {
        return Err(ApiError::Conflict(format!(
            "'{}' is already waiting for '{}' to hand over control",
            r.client, holder.client
        )));
    }
    let token = super::access::random_hex(16);
    tracing::info!(client = name, holder = %holder.client, "asked for control of the robot");
    h.requested = Some(Holder {
        token: token.clone(),
        client: name.to_string(),
        since_ms: now_ms(),
    });
    drop(h);
    publish(&s);
    Ok((
        axum::http::StatusCode::ACCEPTED,
        Json(Granted {
            client: name.to_string(),
            control_token: token,
        }),
    ))
}

/// The holder hands control to the client that asked (its `X-Control-Token`): the holder's
/// token stops working (403 for another client, 409 when nobody asked).
#[utoipa::path(post, path = "/api/v1/control/hand-over", tag = "control",
    responses((status = 200, body = ControlState), (status = 403, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn hand_over(
    State(s): State<AppState>,
    headers: axum::http::HeaderMap,
) -> Result<Json<ControlState>, ApiError> {
    answer(&s, &headers, true)
}

/// The holder declines the request for control (403 for another client, 409 when nobody
/// asked).
#[utoipa::path(post, path = "/api/v1/control/decline", tag = "control",
    responses((status = 200, body = ControlState), (status = 403, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn decline(
    State(s): State<AppState>,
    headers: axum::http::HeaderMap,
) -> Result<Json<ControlState>, ApiError> {
    answer(&s, &headers, false)
}

fn answer(
    s: &AppState,
    headers: &axum::http::HeaderMap,
    hand_over: bool,
) -> Result<Json<ControlState>, ApiError> {
    let token = headers.get(CONTROL_HEADER).and_then(|v| v.to_str().ok());
    {
        let mut h = s.control.lock();
        let Some(holder) = h.holder.clone() else {
            return Err(ApiError::Conflict("nobody holds control".into()));
        };
        if Some(holder.token.as_str()) != token {
            return Err(ApiError::Forbidden(format!(
                "'{}' has control of the robot: only it can answer a request for it",
                holder.client
            )));
        }
        let Some(mut requested) = h.requested.take() else {
            return Err(ApiError::Conflict("nobody asked for control".into()));
        };
        if hand_over {
            tracing::info!(from = %holder.client, to = %requested.client, "handed over control");
            requested.since_ms = now_ms();
            h.holder = Some(requested);
        } else {
            tracing::info!(holder = %holder.client, declined = %requested.client,
                "declined a request for control");
        }
    }
    publish(s);
    Ok(Json(s.control.state()))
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
        match h.holder.as_ref() {
            None => return Err(ApiError::Conflict("nobody holds control".into())),
            Some(holder) if Some(holder.token.as_str()) == token => {
                tracing::info!(client = %holder.client, "released control of the robot");
                h.holder = None;
                h.requested = None;
            }
            Some(holder) => {
                return Err(ApiError::Forbidden(format!(
                    "'{}' has control of the robot: only it can release it",
                    holder.client
                )));
            }
        }
    }
    publish(&s);
    Ok(Json(s.control.state()))
}

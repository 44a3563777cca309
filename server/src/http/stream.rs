//! `/api/v1/stream`: the studio's stream over a WebSocket (see [`crate::stream`]). The access
//! guard has checked the token and, for the upgrade, the Origin.

use std::sync::Arc;

use axum::extract::ws::{Message as WsMessage, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::response::Response;
use serde::Deserialize;

use super::error::ApiError;
use super::state::AppState;
use crate::stream::ClientQueue;

/// Where to start.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
pub(super) struct StreamQuery {
    /// The last event sequence number this client saw: the events after it come first.
    since: Option<u64>,
}

/// The stream (a WebSocket upgrade): JSON messages `{"v":1,"seq":…,"type":…}` — `telemetry`
/// (≤ 60 Hz, unsequenced), `event`, `job`, `correction_request`, `policy`, `gap`.
#[utoipa::path(get, path = "/api/v1/stream", tag = "stream", params(StreamQuery),
    responses((status = 101, description = "switching to the WebSocket protocol"),
        (status = 403, description = "another Origin")))]
pub(super) async fn stream(
    State(s): State<AppState>,
    q: Result<Query<StreamQuery>, axum::extract::rejection::QueryRejection>,
    ws: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(format!("stream: {}", e.body_text())))?;
    let ws = ws.map_err(|e| {
        ApiError::BadRequest(format!(
            "stream: a WebSocket upgrade is needed: {}",
            e.body_text()
        ))
    })?;
    let queue = s.hub.subscribe(q.since);
    Ok(ws.on_upgrade(move |socket| client(socket, queue)))
}

async fn client(mut socket: WebSocket, queue: Arc<ClientQueue>) {
    loop {
        tokio::select! {
            m = queue.pop() => {
                let Some(m) = m else {
                    let _ = socket
                        .send(WsMessage::Close(Some(axum::extract::ws::CloseFrame {
                            code: 1008,
                            reason: "too far behind: reconnect with ?since=<last seq>".into(),
                        })))
                        .await;
                    return;
                };
                if socket.send(WsMessage::Text(m.json.clone().into())).await.is_err() {
                    return;
                }
            }
            incoming = socket.recv() => match incoming {
                None | Some(Err(_)) | Some(Ok(WsMessage::Close(_))) => return,
                Some(Ok(_)) => {}
            },
        }
    }
}

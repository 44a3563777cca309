//! Commands to the live cell: any validated command, the e-stop and the recovery from a stop.

use axum::Json;
use axum::extract::State;
use robot_bridge::Command;

use super::error::ApiError;
use super::state::AppState;

pub(super) async fn command(
    State(s): State<AppState>,
    body: Result<Json<Command>, axum::extract::rejection::JsonRejection>,
) -> Result<Json<serde_json::Value>, ApiError> {
    let Json(cmd) = body.map_err(|e| ApiError::from_json("command", &e))?;
    s.cell.send(cmd)?;
    Ok(Json(serde_json::json!({ "queued": true })))
}

pub(super) async fn estop(State(s): State<AppState>) -> Result<Json<serde_json::Value>, ApiError> {
    s.cell.send(Command::EStop)?;
    Ok(Json(serde_json::json!({ "queued": true })))
}

pub(super) async fn recover(
    State(s): State<AppState>,
) -> Result<Json<serde_json::Value>, ApiError> {
    s.cell.send(Command::Recover)?;
    Ok(Json(serde_json::json!({ "queued": true })))
}

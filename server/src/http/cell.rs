//! Commands to the live cell: any validated command, the e-stop and the recovery from a stop.

use axum::Json;
use axum::extract::State;
use robot_bridge::{Command, ControlMode};

use super::error::{ApiError, parse_json};
use super::state::AppState;

pub(super) async fn command(
    State(s): State<AppState>,
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<Json<serde_json::Value>, ApiError> {
    let cmd: Command = parse_json("command", body)?;
    refuse_while_stopped(&s, &cmd)?;
    s.cell.send(cmd)?;
    Ok(Json(serde_json::json!({ "queued": true })))
}

/// A stopped robot ignores everything but `recover` and the e-stop: say so instead of
/// queueing a command it would drop (the tick would ignore it too, with an event).
fn refuse_while_stopped(s: &AppState, cmd: &Command) -> Result<(), ApiError> {
    let stopped = s
        .cell
        .latest()
        .is_some_and(|x| x.state.mode == ControlMode::Stopped);
    if stopped && !matches!(cmd, Command::Recover | Command::EStop) {
        return Err(ApiError::Conflict(
            "the robot is stopped: the command was not queued; recover first".into(),
        ));
    }
    Ok(())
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

//! Commands to the live cell: any validated command, the e-stop and the recovery from a stop.

use axum::Json;
use axum::extract::State;
use robot_bridge::{Command, ControlMode};

use super::error::{ApiError, ErrorBody, parse_json};
use super::state::AppState;

/// A command to the robot (JSON, tagged by `type`), e.g. `{"type":"gripper","g":0.5}`.
#[derive(utoipa::ToSchema)]
#[schema(example = json!({"type": "gripper", "g": 0.5}))]
#[allow(dead_code)]
pub(super) struct CommandDoc {
    /// `setpoint`, `guide`, `hold`, `gripper`, `e_stop`, `recover`, `tare`.
    r#type: String,
}

/// Whether a command was queued.
#[derive(serde::Serialize, utoipa::ToSchema)]
pub(super) struct Queued {
    queued: bool,
}

/// Validates and queues a command for the next tick (409 while the robot is stopped).
#[utoipa::path(post, path = "/api/v1/cell/command", tag = "cell",
    request_body = CommandDoc,
    responses((status = 200, body = Queued), (status = 400, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn command(
    State(s): State<AppState>,
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<Json<Queued>, ApiError> {
    let cmd: Command = parse_json("command", body)?;
    refuse_while_stopped(&s, &cmd)?;
    s.cell.send(cmd)?;
    Ok(Json(Queued { queued: true }))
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

/// Emergency stop: the robot holds where it is until recovered.
#[utoipa::path(post, path = "/api/v1/cell/estop", tag = "cell",
    responses((status = 200, body = Queued)))]
pub(super) async fn estop(State(s): State<AppState>) -> Result<Json<Queued>, ApiError> {
    s.cell.send(Command::EStop)?;
    Ok(Json(Queued { queued: true }))
}

/// Recovers from a stop: the robot holds where it is, accepting commands again.
#[utoipa::path(post, path = "/api/v1/cell/recover", tag = "cell",
    responses((status = 200, body = Queued)))]
pub(super) async fn recover(State(s): State<AppState>) -> Result<Json<Queued>, ApiError> {
    s.cell.send(Command::Recover)?;
    Ok(Json(Queued { queued: true }))
}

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
    let cmd = parse_command(body)?;
    refuse_while_stopped(&s, &cmd)?;
    s.cell.send(cmd)?;
    Ok(Json(Queued { queued: true }))
}

/// The names of [`Command`]'s variants on the wire.
const COMMAND_TYPES: &str = "setpoint, guide, hold, gripper, e_stop, recover, tare";

/// Reads a command, naming a bad field by its path inside the command
/// (`command: gains.k_trans: invalid type: string "x", expected f64`): serde loses the path
/// inside an internally tagged enum, so the tag is read first and the rest as the variant.
fn parse_command(
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<Command, ApiError> {
    use nalgebra::Isometry3;
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Guide {
        base_from_hand: Isometry3<f64>,
    }
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Gripper {
        g: f64,
    }
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Tare {
        window_secs: f64,
    }
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Empty {}
    let mut v: serde_json::Value = parse_json("command", body)?;
    let Some(obj) = v.as_object_mut() else {
        return Err(ApiError::BadRequest(format!(
            "command: must be a JSON object with a \"type\" ({COMMAND_TYPES})"
        )));
    };
    let kind = match obj.remove("type") {
        Some(serde_json::Value::String(s)) => s,
        Some(other) => {
            return Err(ApiError::BadRequest(format!(
                "command: type: {other} is not one of {COMMAND_TYPES}"
            )));
        }
        None => {
            return Err(ApiError::BadRequest(format!(
                "command: type: missing ({COMMAND_TYPES})"
            )));
        }
    };
    fn rest<T: serde::de::DeserializeOwned>(
        kind: &str,
        v: serde_json::Value,
    ) -> Result<T, ApiError> {
        serde_path_to_error::deserialize(v).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            if path.is_empty() || path == "." {
                ApiError::BadRequest(format!("command ({kind}): {inner}"))
            } else {
                ApiError::BadRequest(format!("command ({kind}): {path}: {inner}"))
            }
        })
    }
    Ok(match kind.as_str() {
        "setpoint" => Command::Setpoint(rest(&kind, v)?),
        "guide" => Command::Guide {
            base_from_hand: rest::<Guide>(&kind, v)?.base_from_hand,
        },
        "gripper" => Command::Gripper {
            g: rest::<Gripper>(&kind, v)?.g,
        },
        "tare" => Command::Tare {
            window_secs: rest::<Tare>(&kind, v)?.window_secs,
        },
        "hold" | "e_stop" | "recover" => {
            rest::<Empty>(&kind, v)?;
            match kind.as_str() {
                "hold" => Command::Hold,
                "e_stop" => Command::EStop,
                _ => Command::Recover,
            }
        }
        other => {
            return Err(ApiError::BadRequest(format!(
                "command: type: unknown variant `{other}`, expected one of {COMMAND_TYPES}"
            )));
        }
    })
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

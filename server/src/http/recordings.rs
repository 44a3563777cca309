//! Recordings of the live cell: start one under a name, stop it, list them.

use axum::Json;
use axum::extract::State;
use serde::Deserialize;

use super::error::{ApiError, parse_json};
use super::state::AppState;
use crate::recording::RecorderOptions;
use crate::session::FinishedRecording;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct StartRecording {
    /// File name (letters, digits, '-', '_'); `.mcap` is added.
    name: String,
}

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 100
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

pub(super) async fn start_recording(
    State(s): State<AppState>,
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<Json<serde_json::Value>, ApiError> {
    let req: StartRecording = parse_json("recording", body)?;
    if !valid_name(&req.name) {
        return Err(ApiError::BadRequest(format!(
            "recording name '{}' must be 1–100 letters, digits, '-' or '_'",
            req.name
        )));
    }
    let path = s.recordings_dir.join(format!("{}.mcap", req.name));
    std::fs::create_dir_all(&s.recordings_dir)
        .map_err(|e| ApiError::Internal(format!("creating {}: {e}", s.recordings_dir.display())))?;
    // One at a time, and never over an existing file: both checked by the session as it
    // creates the file (409 for either), so parallel starts cannot race.
    let mut options = RecorderOptions {
        overwrite: false,
        ..RecorderOptions::default()
    };
    options
        .metadata
        .insert("scene".into(), s.cell.scene().display().to_string());
    s.cell.start_recording(&path, options)?;
    Ok(Json(serde_json::json!({ "recording": path })))
}

pub(super) async fn stop_recording(
    State(s): State<AppState>,
) -> Result<Json<FinishedRecording>, ApiError> {
    s.cell
        .stop_recording()?
        .map(Json)
        .ok_or_else(|| ApiError::NotFound("no recording is running".into()))
}

pub(super) async fn list_recordings(State(s): State<AppState>) -> Json<Vec<String>> {
    let mut names: Vec<String> = std::fs::read_dir(&s.recordings_dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    names.sort();
    Json(names)
}

//! Recordings of the live cell: start one under a name, stop it, list them — all through the
//! catalogue, so that what is listed is what is on disk.

use axum::Json;
use axum::extract::State;
use serde::Deserialize;

use super::error::{ApiError, parse_json};
use super::state::AppState;
use crate::recording::RecorderOptions;
use crate::session::FinishedRecording;
use crate::store::{DataDir, Recording, RecordingKind, StoreError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct StartRecording {
    /// Its name (letters, digits, '-', '_'); the file is `recordings/NAME.mcap`.
    name: String,
}

pub(super) async fn start_recording(
    State(s): State<AppState>,
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<Json<Recording>, ApiError> {
    let req: StartRecording = parse_json("recording", body)?;
    let scene = s.cell.scene().display().to_string();
    let mut options = RecorderOptions {
        overwrite: false,
        ..RecorderOptions::default()
    };
    options.metadata.insert("scene".into(), scene.clone());
    // The catalogue row and the file are made together: the name checked and taken in the
    // catalogue's transaction, the file created (never over another, one recording at a time:
    // both checked by the session as it creates it, 409 for either) before it commits. A
    // refused start stores nothing.
    let root = s.data.root().to_path_buf();
    s.data.catalogue().begin_recording(
        &req.name,
        RecordingKind::Manual,
        Some(&scene),
        |file| -> Result<(), ApiError> {
            s.cell.start_recording(&root.join(file), options)?;
            Ok(())
        },
    )?;
    Ok(Json(s.data.catalogue().recording(&req.name)?))
}

pub(super) async fn stop_recording(State(s): State<AppState>) -> Result<Json<Recording>, ApiError> {
    let finished = s
        .cell
        .stop_recording()?
        .ok_or_else(|| ApiError::NotFound("no recording is running".into()))?;
    Ok(Json(finish_in_catalogue(&s.data, &finished)?))
}

/// Marks a recording the session closed as complete in the catalogue; returns its row.
pub(crate) fn finish_in_catalogue(
    data: &DataDir,
    finished: &FinishedRecording,
) -> Result<Recording, StoreError> {
    let file = finished
        .path
        .strip_prefix(data.root())
        .unwrap_or(&finished.path)
        .to_string_lossy()
        .into_owned();
    data.catalogue()
        .finish_recording(&file, finished.samples, finished.events)?;
    let name = file
        .trim_start_matches("recordings/")
        .trim_end_matches(".mcap");
    data.catalogue().recording(name)
}

/// The catalogue's recordings, oldest first, each with its status (recording, complete,
/// interrupted) and what it holds.
pub(super) async fn list_recordings(
    State(s): State<AppState>,
) -> Result<Json<Vec<Recording>>, ApiError> {
    Ok(Json(s.data.catalogue().recordings()?))
}

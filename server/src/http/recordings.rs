//! Recordings of the live cell: start one under a name, stop it, list them — all through the
//! catalogue, so that what is listed is what is on disk.

use axum::Json;
use axum::extract::{Path, State};
use serde::Deserialize;

use super::error::{ApiError, ErrorBody, parse_json};
use super::state::AppState;
use crate::recording::RecorderOptions;
use crate::store::{Recording, RecordingKind};

#[derive(Debug, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub(super) struct StartRecording {
    /// Its name (letters, digits, '-', '_'); the file is `recordings/NAME.mcap`.
    name: String,
}

/// Starts recording the live cell under a name (409 for a taken name or while one runs).
#[utoipa::path(post, path = "/api/v1/recordings", tag = "recordings",
    request_body = StartRecording,
    responses((status = 200, body = Recording), (status = 400, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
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

/// Closes the running recording; its catalogue row (404 when none runs).
#[utoipa::path(post, path = "/api/v1/recordings/stop", tag = "recordings",
    responses((status = 200, body = Recording), (status = 404, body = ErrorBody)))]
pub(super) async fn stop_recording(State(s): State<AppState>) -> Result<Json<Recording>, ApiError> {
    let finished = s
        .cell
        .stop_recording()?
        .ok_or_else(|| ApiError::NotFound("no recording is running".into()))?;
    Ok(Json(s.data.finish_recording(
        &finished.path,
        finished.samples,
        finished.events,
    )?))
}

/// The catalogue's recordings, oldest first, each with its status (recording, complete,
/// interrupted) and what it holds.
#[utoipa::path(get, path = "/api/v1/recordings", tag = "recordings",
    responses((status = 200, body = [Recording])))]
pub(super) async fn list_recordings(
    State(s): State<AppState>,
) -> Result<Json<Vec<Recording>>, ApiError> {
    Ok(Json(s.data.catalogue().recordings()?))
}

/// One recording's catalogue row.
#[utoipa::path(get, path = "/api/v1/recordings/{name}", tag = "recordings",
    params(("name" = String, Path, description = "the recording's name")),
    responses((status = 200, body = Recording), (status = 404, body = ErrorBody)))]
pub(super) async fn recording(
    State(s): State<AppState>,
    Path(name): Path<String>,
) -> Result<Json<Recording>, ApiError> {
    Ok(Json(s.data.catalogue().recording(&name)?))
}

/// A recording's MCAP file, for Foxglove or the official readers (a running one reads back to
/// its last flush).
#[utoipa::path(get, path = "/api/v1/recordings/{name}/mcap", tag = "recordings",
    params(("name" = String, Path, description = "the recording's name")),
    responses((status = 200, content_type = "application/octet-stream", body = Vec<u8>),
        (status = 404, body = ErrorBody)))]
pub(super) async fn download(
    State(s): State<AppState>,
    Path(name): Path<String>,
) -> Result<axum::response::Response, ApiError> {
    use axum::response::IntoResponse;
    let row = s.data.catalogue().recording(&name)?;
    let path = s.data.root().join(&row.file);
    let bytes = tokio::fs::read(&path)
        .await
        .map_err(|e| ApiError::Internal(format!("reading {}: {e}", path.display())))?;
    Ok((
        [
            (
                axum::http::header::CONTENT_TYPE,
                "application/octet-stream".to_string(),
            ),
            (
                axum::http::header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{name}.mcap\""),
            ),
        ],
        bytes,
    )
        .into_response())
}

//! The HTTP app: `router(state)` builds it (tests drive it without a socket), `serve` runs it.
//!
//! Until the Studio UI lands, `/` is a status page of the live cell; everything it shows and
//! does is also JSON under `/api`.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use axum::extract::{Query, State};
use axum::response::Html;
use axum::routing::{get, post};
use axum::{Json, Router};
use robot_bridge::{CellConfig, Command, Pacing};
use serde::{Deserialize, Serialize};

use crate::api_error::ApiError;
use crate::cell_service::{CellService, FinishedRecording, LoopStatus};
use crate::recording::RecorderOptions;

/// Everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    pub cell: Arc<CellService>,
    pub recordings_dir: PathBuf,
}

/// The app's routes.
pub fn router(state: AppState) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/api/health", get(|| async { "ok" }))
        .route("/api/status", get(status))
        .route("/api/events", get(events))
        .route("/api/cell/command", post(command))
        .route("/api/cell/estop", post(estop))
        .route("/api/cell/recover", post(recover))
        .route(
            "/api/recordings",
            get(list_recordings).post(start_recording),
        )
        .route("/api/recordings/stop", post(stop_recording))
        .with_state(state)
}

async fn index() -> Html<&'static str> {
    Html(include_str!("../../web/index.html"))
}

/// The live cell, as `/api/status` reports it.
#[derive(Debug, Serialize)]
pub struct Status {
    pub scene: String,
    pub time_secs: f64,
    pub mode: Option<robot_bridge::ControlMode>,
    pub stop: Option<robot_bridge::StopReason>,
    pub stop_text: Option<String>,
    /// TCP position, base frame, m.
    pub ee_position_m: [f64; 3],
    /// TCP orientation as a quaternion [x y z w].
    pub ee_orientation_xyzw: [f64; 4],
    pub wrench_ee: [f64; 6],
    pub gripper: Option<robot_bridge::GripperReading>,
    pub q: [f64; 7],
    #[serde(rename = "loop")]
    pub loop_status: LoopStatus,
    pub recording: Option<String>,
}

async fn status(State(s): State<AppState>) -> Json<Status> {
    let latest = s.cell.latest();
    let st = latest.map(|x| x.state);
    let (p, q) = st
        .map(|x| {
            let t = x.base_from_ee.translation.vector;
            let r = x.base_from_ee.rotation.quaternion();
            ([t.x, t.y, t.z], [r.i, r.j, r.k, r.w])
        })
        .unwrap_or(([0.0; 3], [0.0, 0.0, 0.0, 1.0]));
    Json(Status {
        scene: s.cell.scene().display().to_string(),
        time_secs: st.map_or(0.0, |x| x.time_secs),
        mode: st.map(|x| x.mode),
        stop: st.and_then(|x| x.stop),
        stop_text: st.and_then(|x| x.stop).map(|r| r.to_string()),
        ee_position_m: p,
        ee_orientation_xyzw: q,
        wrench_ee: st.map_or([0.0; 6], |x| x.wrench_ee),
        gripper: st.map(|x| x.gripper),
        q: st.map_or([0.0; 7], |x| x.q),
        loop_status: s.cell.loop_status(),
        recording: s.cell.recording_path().map(|p| p.display().to_string()),
    })
}

#[derive(Debug, Deserialize)]
struct EventsQuery {
    #[serde(default)]
    since: u64,
}

#[derive(Debug, Serialize)]
struct EventOut {
    id: u64,
    #[serde(flatten)]
    event: robot_bridge::CellEvent,
    /// The event in words, for people.
    text: String,
}

async fn events(State(s): State<AppState>, Query(q): Query<EventsQuery>) -> Json<Vec<EventOut>> {
    Json(
        s.cell
            .events_since(q.since)
            .into_iter()
            .map(|(id, event)| EventOut {
                id,
                text: event.kind.to_string(),
                event,
            })
            .collect(),
    )
}

async fn command(
    State(s): State<AppState>,
    body: Result<Json<Command>, axum::extract::rejection::JsonRejection>,
) -> Result<Json<serde_json::Value>, ApiError> {
    let Json(cmd) =
        body.map_err(|e| ApiError::BadRequest(format!("command: {}", e.body_text())))?;
    s.cell.send(cmd)?;
    Ok(Json(serde_json::json!({ "queued": true })))
}

async fn estop(State(s): State<AppState>) -> Result<Json<serde_json::Value>, ApiError> {
    s.cell.send(Command::EStop)?;
    Ok(Json(serde_json::json!({ "queued": true })))
}

async fn recover(State(s): State<AppState>) -> Result<Json<serde_json::Value>, ApiError> {
    s.cell.send(Command::Recover)?;
    Ok(Json(serde_json::json!({ "queued": true })))
}

#[derive(Debug, Deserialize)]
struct StartRecording {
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

async fn start_recording(
    State(s): State<AppState>,
    body: Result<Json<StartRecording>, axum::extract::rejection::JsonRejection>,
) -> Result<Json<serde_json::Value>, ApiError> {
    let Json(req) =
        body.map_err(|e| ApiError::BadRequest(format!("recording: {}", e.body_text())))?;
    if !valid_name(&req.name) {
        return Err(ApiError::BadRequest(format!(
            "recording name '{}' must be 1–100 letters, digits, '-' or '_'",
            req.name
        )));
    }
    if let Some(p) = s.cell.recording_path() {
        return Err(ApiError::Conflict(format!(
            "a recording is already running: {}",
            p.display()
        )));
    }
    let path = s.recordings_dir.join(format!("{}.mcap", req.name));
    if path.exists() {
        return Err(ApiError::Conflict(format!(
            "recording {} exists; choose another name",
            path.display()
        )));
    }
    std::fs::create_dir_all(&s.recordings_dir)
        .map_err(|e| ApiError::Internal(format!("creating {}: {e}", s.recordings_dir.display())))?;
    let mut options = RecorderOptions::default();
    options
        .metadata
        .insert("scene".into(), s.cell.scene().display().to_string());
    s.cell.start_recording(&path, options)?;
    Ok(Json(serde_json::json!({ "recording": path })))
}

async fn stop_recording(State(s): State<AppState>) -> Result<Json<FinishedRecording>, ApiError> {
    s.cell
        .stop_recording()?
        .map(Json)
        .ok_or_else(|| ApiError::NotFound("no recording is running".into()))
}

async fn list_recordings(State(s): State<AppState>) -> Json<Vec<String>> {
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

/// Starts the cell on `scene`, paced to the wall clock, and serves the app on `addr`.
pub async fn serve(
    addr: SocketAddr,
    scene: PathBuf,
    recordings_dir: PathBuf,
) -> anyhow::Result<()> {
    let cell = start_cell(&scene)?;
    let state = AppState {
        cell: Arc::clone(&cell),
        recordings_dir,
    };
    let listener = tokio::net::TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    println!("EC Studio is running: open http://{local}/");
    axum::serve(listener, router(state))
        .with_graceful_shutdown(async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await?;
    cell.shutdown();
    Ok(())
}

/// The live cell on `scene`, paced to the wall clock.
pub fn start_cell(scene: &Path) -> robot_bridge::Result<Arc<CellService>> {
    Ok(Arc::new(CellService::start(
        CellConfig::new(scene),
        Pacing::RealTime,
    )?))
}

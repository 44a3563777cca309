//! The app's routes, and serving them with the live cell.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context;
use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post};
use robot_bridge::{CellConfig, Pacing};

use super::access::{self, Access, BODY_LIMIT_BYTES};
use super::state::AppState;
use super::{cell, control, events, openapi, recordings, status, stream, studio, web};
use crate::session::{Live, Session};
use crate::store::DataDir;
use crate::studio::Studio;

/// Every route, as `(method, path)`: what the access tests walk (each must refuse a request
/// without the token). A route added to [`router`] is added here.
pub const ROUTES: &[(&str, &str)] = &[
    ("GET", "/"),
    ("GET", "/assets/{file}"),
    ("GET", "/api/openapi.json"),
    ("GET", "/api/v1/health"),
    ("GET", "/api/v1/status"),
    ("GET", "/api/v1/events"),
    ("GET", "/api/v1/control"),
    ("POST", "/api/v1/control"),
    ("POST", "/api/v1/control/release"),
    ("POST", "/api/v1/control/request"),
    ("POST", "/api/v1/control/hand-over"),
    ("POST", "/api/v1/control/decline"),
    ("POST", "/api/v1/cell/command"),
    ("POST", "/api/v1/cell/estop"),
    ("POST", "/api/v1/cell/recover"),
    ("POST", "/api/v1/cell/load"),
    ("POST", "/api/v1/cell/reset"),
    ("POST", "/api/v1/cell/perturb"),
    ("POST", "/api/v1/cell/guide"),
    ("GET", "/api/v1/cell/snapshot"),
    ("GET", "/api/v1/tasks"),
    ("GET", "/api/v1/recordings"),
    ("POST", "/api/v1/recordings"),
    ("POST", "/api/v1/recordings/stop"),
    ("GET", "/api/v1/recordings/{name}"),
    ("GET", "/api/v1/recordings/{name}/mcap"),
    ("GET", "/api/v1/demonstrations"),
    ("POST", "/api/v1/demonstrations"),
    ("POST", "/api/v1/demonstrations/guided"),
    ("POST", "/api/v1/demonstrations/guided/finish"),
    ("GET", "/api/v1/demonstrations/{id}/segmentation"),
    ("POST", "/api/v1/demonstrations/{id}/segmentation/edits"),
    ("POST", "/api/v1/demonstrations/{id}/segmentation/undo"),
    ("POST", "/api/v1/demonstrations/{id}/segmentation/approve"),
    ("POST", "/api/v1/demonstrations/{id}/augment"),
    ("GET", "/api/v1/policies"),
    ("POST", "/api/v1/policies"),
    ("GET", "/api/v1/policies/{id}"),
    ("GET", "/api/v1/policies/{id}/export"),
    ("GET", "/api/v1/policies/{id}/diff/{other}"),
    ("GET", "/api/v1/evaluations"),
    ("POST", "/api/v1/evaluations"),
    ("GET", "/api/v1/evaluations/{id}"),
    ("POST", "/api/v1/evaluations/{id}/cancel"),
    ("GET", "/api/v1/executions"),
    ("POST", "/api/v1/executions"),
    ("GET", "/api/v1/executions/{id}"),
    ("GET", "/api/v1/corrections"),
    ("POST", "/api/v1/corrections/{id}/recording"),
    ("POST", "/api/v1/corrections/{id}/recording/finish"),
    ("POST", "/api/v1/corrections/{id}/accept"),
    ("GET", "/api/v1/stream"),
    ("GET", "/api/v1/jobs"),
    ("GET", "/api/v1/jobs/{id}"),
    ("POST", "/api/v1/jobs/{id}/cancel"),
];

/// The app's routes, every one behind [`access::guard`] and a body limit; those that move the
/// robot or change the cell behind [`control::require`] too.
pub fn router(state: AppState) -> Router {
    let controlled = axum::middleware::from_fn_with_state(state.clone(), control::require);
    let c = |m: axum::routing::MethodRouter<AppState>| m.route_layer(controlled.clone());
    Router::new()
        .route("/", get(web::index))
        .route("/assets/{file}", get(web::asset))
        .route("/api/openapi.json", get(openapi::document))
        .route("/api/v1/health", get(openapi::health))
        .route("/api/v1/status", get(status::status))
        .route("/api/v1/events", get(events::events))
        .route("/api/v1/control", get(control::state).post(control::take))
        .route("/api/v1/control/release", post(control::release))
        .route("/api/v1/control/request", post(control::request))
        .route("/api/v1/control/hand-over", post(control::hand_over))
        .route("/api/v1/control/decline", post(control::decline))
        .route("/api/v1/cell/command", c(post(cell::command)))
        .route("/api/v1/cell/estop", post(cell::estop))
        .route("/api/v1/cell/recover", c(post(cell::recover)))
        .route("/api/v1/cell/load", c(post(studio::load)))
        .route("/api/v1/cell/reset", c(post(studio::reset)))
        .route("/api/v1/cell/perturb", c(post(studio::perturb)))
        .route("/api/v1/cell/guide", c(post(studio::guide)))
        .route("/api/v1/cell/snapshot", get(studio::snapshot))
        .route("/api/v1/tasks", get(studio::tasks))
        .route("/api/v1/recordings", get(recordings::list_recordings))
        .route("/api/v1/recordings", c(post(recordings::start_recording)))
        .route(
            "/api/v1/recordings/stop",
            c(post(recordings::stop_recording)),
        )
        .route("/api/v1/recordings/{name}", get(recordings::recording))
        .route("/api/v1/recordings/{name}/mcap", get(recordings::download))
        .route("/api/v1/demonstrations", get(studio::list_demonstrations))
        .route(
            "/api/v1/demonstrations",
            c(post(studio::start_demonstration)),
        )
        .route(
            "/api/v1/demonstrations/guided",
            c(post(studio::start_guided)),
        )
        .route(
            "/api/v1/demonstrations/guided/finish",
            c(post(studio::finish_guided)),
        )
        .route(
            "/api/v1/demonstrations/{id}/segmentation",
            get(studio::segmentation),
        )
        .route(
            "/api/v1/demonstrations/{id}/segmentation/edits",
            post(studio::edit_segmentation),
        )
        .route(
            "/api/v1/demonstrations/{id}/segmentation/undo",
            post(studio::undo_segmentation),
        )
        .route(
            "/api/v1/demonstrations/{id}/segmentation/approve",
            post(studio::approve_segmentation),
        )
        .route(
            "/api/v1/demonstrations/{id}/augment",
            c(post(studio::augment)),
        )
        .route("/api/v1/policies", get(studio::policies))
        .route(
            "/api/v1/policies",
            post(studio::import_policy)
                .layer(DefaultBodyLimit::max(studio::POLICY_UPLOAD_LIMIT_BYTES)),
        )
        .route("/api/v1/policies/{id}", get(studio::policy))
        .route("/api/v1/policies/{id}/export", get(studio::export_policy))
        .route(
            "/api/v1/policies/{id}/diff/{other}",
            get(studio::diff_policies),
        )
        .route("/api/v1/evaluations", get(studio::evaluations))
        .route("/api/v1/evaluations", c(post(studio::start_evaluation)))
        .route("/api/v1/evaluations/{id}", get(studio::evaluation))
        .route(
            "/api/v1/evaluations/{id}/cancel",
            c(post(studio::cancel_evaluation)),
        )
        .route("/api/v1/executions", get(studio::executions))
        .route("/api/v1/executions", c(post(studio::start_execution)))
        .route("/api/v1/executions/{id}", get(studio::execution))
        .route("/api/v1/corrections", get(studio::corrections))
        .route(
            "/api/v1/corrections/{id}/recording",
            c(post(studio::record_correction)),
        )
        .route(
            "/api/v1/corrections/{id}/recording/finish",
            c(post(studio::finish_correction)),
        )
        .route(
            "/api/v1/corrections/{id}/accept",
            c(post(studio::accept_correction)),
        )
        .route("/api/v1/stream", get(stream::stream))
        .route("/api/v1/jobs", get(studio::jobs))
        .route("/api/v1/jobs/{id}", get(studio::job))
        .route("/api/v1/jobs/{id}/cancel", c(post(studio::cancel_job)))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            access::guard,
        ))
        .layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
        .with_state(state)
}

/// What `studio serve` starts with: a task variant loaded, or a bare scene.
#[derive(Debug, Clone)]
pub enum StartWith {
    /// A task variant's episode (the default: the puzzle's demonstration variant).
    Task(crate::studio::LoadRequest),
    /// A scene file with nothing loaded.
    Scene(PathBuf),
}

/// Starts the live cell as `start` says, paced to the wall clock, and serves the app on
/// `addr`; prints the URL to open, with a token made for this start.
pub async fn serve(
    addr: SocketAddr,
    start: StartWith,
    tasks_dir: PathBuf,
    data_dir: PathBuf,
    pacing: Pacing,
) -> anyhow::Result<()> {
    let (data, recovered) = DataDir::open(&data_dir)?;
    for name in &recovered.interrupted {
        println!("recording '{name}' was interrupted by the last stop: kept to its last flush");
    }
    for name in &recovered.adopted {
        println!("recording '{name}' had no catalogue entry: listed as interrupted");
    }
    let data = Arc::new(data);
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .with_context(|| format!("--addr: listening on {addr}"))?;
    let scene = match &start {
        StartWith::Scene(s) => s.clone(),
        StartWith::Task(_) => crate::paths::scene("cell.xml"),
    };
    let cell = start_cell_paced(&scene, pacing)?;
    let studio = Arc::new(Studio::new(
        Arc::clone(&cell),
        Arc::clone(&data),
        &tasks_dir,
    ));
    if let StartWith::Task(req) = &start {
        let studio = Arc::clone(&studio);
        let req = req.clone();
        let loaded = tokio::task::spawn_blocking(move || studio.load(&req)).await??;
        println!("loaded {} / {}", loaded.task, loaded.variant);
    }
    let local = listener.local_addr()?;
    let access = Arc::new(Access::random(local));
    let state = AppState::new(studio, Arc::clone(&access));
    state.start_stream();
    println!("data folder: {}", data.root().display());
    println!("EC Studio is running: open {}", access.url(local));
    axum::serve(listener, router(state))
        .with_graceful_shutdown(shutdown_signal())
        .await?;
    // Closes a running recording with its footer and lists it complete, then stops the loop.
    match cell.stop_recording() {
        Ok(Some(finished)) => {
            if let Err(e) = data.finish_recording(&finished.path, finished.samples, finished.events)
            {
                tracing::warn!("listing the closed recording: {e}");
            }
        }
        Ok(None) => {}
        Err(e) => tracing::warn!("closing the recording at shutdown: {e}"),
    }
    cell.shutdown();
    Ok(())
}

/// Ctrl-C, or SIGTERM (what systemd and docker send to stop a service).
async fn shutdown_signal() {
    #[cfg(unix)]
    {
        let mut term =
            tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = async {
                match term.as_mut() {
                    Some(t) => { t.recv().await; }
                    None => std::future::pending::<()>().await,
                }
            } => {}
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
    println!("EC Studio: stopping (the robot holds, a running recording is closed)");
}

/// The live cell on `scene`, paced to the wall clock.
pub fn start_cell(scene: &Path) -> robot_bridge::Result<Arc<Session<Live>>> {
    start_cell_paced(scene, Pacing::RealTime)
}

/// The live cell on `scene`, paced as `pacing` says.
pub fn start_cell_paced(scene: &Path, pacing: Pacing) -> robot_bridge::Result<Arc<Session<Live>>> {
    Ok(Arc::new(Session::live(CellConfig::new(scene), pacing)?))
}

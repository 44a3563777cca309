//! The app's routes, and serving them with the live cell.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use axum::Router;
use axum::routing::{get, post};
use robot_bridge::{CellConfig, Pacing};

use super::state::AppState;
use super::{cell, events, recordings, status};
use crate::session::{Live, Session};

/// The app's routes.
pub fn router(state: AppState) -> Router {
    Router::new()
        .route("/", get(status::index))
        .route("/api/health", get(|| async { "ok" }))
        .route("/api/status", get(status::status))
        .route("/api/events", get(events::events))
        .route("/api/cell/command", post(cell::command))
        .route("/api/cell/estop", post(cell::estop))
        .route("/api/cell/recover", post(cell::recover))
        .route(
            "/api/recordings",
            get(recordings::list_recordings).post(recordings::start_recording),
        )
        .route("/api/recordings/stop", post(recordings::stop_recording))
        .with_state(state)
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
pub fn start_cell(scene: &Path) -> robot_bridge::Result<Arc<Session<Live>>> {
    Ok(Arc::new(Session::live(
        CellConfig::new(scene),
        Pacing::RealTime,
    )?))
}

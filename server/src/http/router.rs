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
use super::{cell, events, recordings, status};
use crate::session::{Live, Session};
use crate::store::DataDir;

/// Every route, as `(method, path)`: what the access tests walk (each must refuse a request
/// without the token). A route added to [`router`] is added here.
pub const ROUTES: &[(&str, &str)] = &[
    ("GET", "/"),
    ("GET", "/api/health"),
    ("GET", "/api/status"),
    ("GET", "/api/events"),
    ("POST", "/api/cell/command"),
    ("POST", "/api/cell/estop"),
    ("POST", "/api/cell/recover"),
    ("GET", "/api/recordings"),
    ("POST", "/api/recordings"),
    ("POST", "/api/recordings/stop"),
];

/// The app's routes, every one behind [`access::guard`] and a body limit.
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
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            access::guard,
        ))
        .layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
        .with_state(state)
}

/// Starts the cell on `scene`, paced to the wall clock, and serves the app on `addr`; prints
/// the URL to open, with a token made for this start.
pub async fn serve(addr: SocketAddr, scene: PathBuf, data_dir: PathBuf) -> anyhow::Result<()> {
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
    let cell = start_cell(&scene)?;
    let local = listener.local_addr()?;
    let access = Arc::new(Access::random(local));
    let state = AppState {
        cell: Arc::clone(&cell),
        data: Arc::clone(&data),
        access: Arc::clone(&access),
    };
    println!("data folder: {}", data.root().display());
    println!("EC Studio is running: open {}", access.url(local));
    axum::serve(listener, router(state))
        .with_graceful_shutdown(shutdown_signal())
        .await?;
    // Closes a running recording with its footer and lists it complete, then stops the loop.
    match cell.stop_recording() {
        Ok(Some(finished)) => {
            if let Err(e) = recordings::finish_in_catalogue(&data, &finished) {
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
    Ok(Arc::new(Session::live(
        CellConfig::new(scene),
        Pacing::RealTime,
    )?))
}

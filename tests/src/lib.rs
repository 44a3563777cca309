//! Shared helpers of the end-to-end tests: scenes, sources and short headless runs.

use std::path::PathBuf;

use nalgebra::Isometry3;
use robot_bridge::{
    CellConfig, Command, Flow, Gains, LoopConfig, LoopIo, RobotState, Setpoint, SetpointSource,
    SimCell, TelemetryRing, runtime,
};

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// A scene under `assets/scenes`.
pub fn scene(name: &str) -> PathBuf {
    repo_root().join("assets/scenes").join(name)
}

/// A fresh cell on a scene with the default profile.
pub fn cell(name: &str) -> SimCell {
    SimCell::new(CellConfig::new(scene(name))).expect("the shipped scenes load")
}

/// Where tests write pictures for people to look at (`target/figures`).
pub fn figures_dir() -> PathBuf {
    let d = repo_root().join("target/figures");
    std::fs::create_dir_all(&d).expect("target/ is writable");
    d
}

/// Sends one setpoint every poll, forever.
#[derive(Debug, Clone, Copy)]
pub struct HoldGoal(pub Setpoint);

impl SetpointSource for HoldGoal {
    fn poll(
        &mut self,
        _: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let _ = send(Command::Setpoint(self.0));
        Flow::Continue
    }
}

/// A setpoint to `goal` with the given gains.
pub fn goal(goal: Isometry3<f64>, gains: Gains) -> HoldGoal {
    HoldGoal(Setpoint {
        base_from_goal: goal,
        gains,
    })
}

/// Runs `ticks` ticks headless with an optional source; returns every tick's sample.
pub fn run<S: SetpointSource>(
    cell: &mut SimCell,
    source: Option<&mut S>,
    ticks: u64,
) -> Vec<robot_bridge::Sample> {
    let ring = TelemetryRing::new(ticks as usize);
    let cfg = LoopConfig {
        max_ticks: Some(ticks),
        ..LoopConfig::default()
    };
    runtime::run(
        cell,
        source,
        &cfg,
        LoopIo {
            telemetry: Some(&ring),
            ..LoopIo::default()
        },
    );
    std::iter::from_fn(|| ring.pop()).collect()
}

/// Runs `ticks` ticks with no source.
pub fn idle(cell: &mut SimCell, ticks: u64) -> Vec<robot_bridge::Sample> {
    run::<HoldGoal>(cell, None, ticks)
}

/// Distance between two positions, m.
pub fn dist(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

/// The state of a server on a live cell of `scene_name` (nothing loaded; the repository's
/// tasks), its data folder at `data_dir`, answering to `token` on `host`. Returns the live
/// session too, for its shutdown.
pub fn app_state(
    data_dir: &std::path::Path,
    scene_name: &str,
    token: &str,
    host: &str,
) -> (
    studio_server::http::AppState,
    std::sync::Arc<studio_server::session::Session<studio_server::session::Live>>,
) {
    app_state_paced(
        data_dir,
        scene_name,
        token,
        host,
        robot_bridge::Pacing::RealTime,
    )
}

/// [`app_state`] with the live cell paced as `pacing` says (fast-forward for tests of jobs).
pub fn app_state_paced(
    data_dir: &std::path::Path,
    scene_name: &str,
    token: &str,
    host: &str,
    pacing: robot_bridge::Pacing,
) -> (
    studio_server::http::AppState,
    std::sync::Arc<studio_server::session::Session<studio_server::session::Live>>,
) {
    use std::sync::Arc;
    let cell =
        studio_server::http::start_cell_paced(&scene(scene_name), pacing).expect("the cell starts");
    let data = Arc::new(
        studio_server::store::DataDir::open(data_dir)
            .expect("data folder")
            .0,
    );
    let studio = Arc::new(studio_server::studio::Studio::new(
        Arc::clone(&cell),
        data,
        &repo_root().join("assets/tasks"),
    ));
    let access = Arc::new(studio_server::http::Access::new(
        token,
        host.parse().expect("an address"),
    ));
    (studio_server::http::AppState::new(studio, access), cell)
}

/// Requests to the in-process router, as the tests of the HTTP API send them.
pub mod http {
    use axum::body::Body;
    use axum::http::{HeaderMap, Request, StatusCode};
    use http_body_util::BodyExt;
    use tower::ServiceExt;

    /// What the router answered.
    #[derive(Debug)]
    pub struct Answer {
        pub status: StatusCode,
        pub headers: HeaderMap,
        pub body: Vec<u8>,
    }

    impl Answer {
        /// The body as JSON (`Null` when it is not JSON).
        pub fn json(&self) -> serde_json::Value {
            serde_json::from_slice(&self.body).unwrap_or(serde_json::Value::Null)
        }
    }

    /// `method uri` with the server's `token` as a Bearer token, and for anything but GET a
    /// JSON content type and `body`.
    pub async fn call(
        app: &axum::Router,
        token: &str,
        method: &str,
        uri: &str,
        body: Option<&str>,
    ) -> Answer {
        let mut req = Request::builder()
            .method(method)
            .uri(uri)
            .header("authorization", format!("Bearer {token}"));
        if method != "GET" {
            req = req.header("content-type", "application/json");
        }
        let req = req
            .body(
                body.map(|b| Body::from(b.to_string()))
                    .unwrap_or_else(Body::empty),
            )
            .expect("a request");
        let resp = app.clone().oneshot(req).await.expect("the router answers");
        let status = resp.status();
        let headers = resp.headers().clone();
        let body = resp
            .into_body()
            .collect()
            .await
            .expect("a body")
            .to_bytes()
            .to_vec();
        Answer {
            status,
            headers,
            body,
        }
    }
}

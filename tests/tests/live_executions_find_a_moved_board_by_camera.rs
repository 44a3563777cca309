//! An execution in the live studio aligns by the wrist camera as `studio eval` does: a policy
//! taught with reference features, imported over the API, runs on the live cell with the puzzle
//! board moved 2 cm and 8° by the technician (`fixture_shift`) and completes.

use std::time::{Duration, Instant};

use axum::http::StatusCode;
use studio_server::http::router;

const TOKEN: &str = "live-vision-test-token";

async fn call(
    app: &axum::Router,
    method: &str,
    uri: &str,
    body: Option<&str>,
) -> (StatusCode, serde_json::Value) {
    let a = studio_tests::http::call(app, TOKEN, method, uri, body).await;
    (a.status, a.json())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_live_execution_finds_the_moved_board() {
    let puzzle = studio_server::tasks::load_task(
        &studio_tests::repo_root().join("assets/tasks/insertion_puzzle"),
    )
    .expect("the task loads");
    let taught = tempfile::tempdir().expect("temp dir");
    let policy = studio_server::teach::teach(
        &puzzle,
        &puzzle.file.demo.variant,
        None,
        &studio_server::teach::DemoOptions::seeded(0),
        taught.path(),
    )
    .expect("teaching runs")
    .policy;
    assert!(!studio_server::vision::reference_sizes(&policy).is_empty());

    let dir = tempfile::tempdir().expect("temp dir");
    let (state, _cell) = studio_tests::app_state_paced(
        dir.path(),
        "cell.xml",
        TOKEN,
        "127.0.0.1:8080",
        robot_bridge::Pacing::Accelerated { factor: 4 },
    );
    let app = router(state);
    let body = format!(r#"{{"name":"seen","policy":{}}}"#, policy.to_json());
    let (code, v) = call(&app, "POST", "/api/v1/policies", Some(&body)).await;
    assert_eq!(code, StatusCode::OK, "{v}");
    let id = v["id"].as_i64().expect("id");

    let req = format!(
        r#"{{"policy_id":{id},"variant":"orange","seed":5,"fixture_shift":[0.02,-0.01,8.0]}}"#
    );
    let (code, job) = call(&app, "POST", "/api/v1/executions", Some(&req)).await;
    assert_eq!(code, StatusCode::ACCEPTED, "{job}");
    let job_id = job["id"].as_u64().expect("a job");
    let t0 = Instant::now();
    let job = loop {
        let (_, j) = call(&app, "GET", &format!("/api/v1/jobs/{job_id}"), None).await;
        if ["succeeded", "failed", "cancelled"].contains(&j["state"].as_str().unwrap_or("")) {
            break j;
        }
        assert!(t0.elapsed() < Duration::from_secs(240), "never ended: {j}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let exec = &job["result"]["execution"];
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(exec["outcome"]["success"], true, "{exec}");
    // The board's turn, as the camera found it.
    let turn = exec["outcome"]["aligned"]["turn_deg"]
        .as_f64()
        .expect("aligned");
    assert!((turn - 8.0).abs() < 0.5, "{exec}");
}

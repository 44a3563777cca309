//! The live studio over its HTTP API: a task variant loaded into the running cell, the task's
//! scripted demonstration run on it as a job (progress, one at a time, cancellation), recorded
//! and listed in the catalogue — and every refused request changes nothing stored. The cell
//! runs 4× faster than real time so that the demonstration takes seconds.

use std::time::{Duration, Instant};

use axum::http::StatusCode;
use studio_server::http::router;

const TOKEN: &str = "live-studio-test-token";

async fn call(
    app: &axum::Router,
    method: &str,
    uri: &str,
    body: Option<&str>,
) -> (StatusCode, serde_json::Value, Vec<u8>) {
    let a = studio_tests::http::call(app, TOKEN, method, uri, body).await;
    (a.status, a.json(), a.body)
}

/// Polls job `id` until it has ended; its final state.
async fn wait_job(app: &axum::Router, id: u64) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (code, job, _) = call(app, "GET", &format!("/api/v1/jobs/{id}"), None).await;
        assert_eq!(code, StatusCode::OK, "{job}");
        if ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap_or("")) {
            return job;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "job {id} never ended: {job}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

fn error_of(v: &serde_json::Value) -> &str {
    v["error"].as_str().unwrap_or("")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_demonstration_runs_as_a_job_on_the_live_cell_and_is_catalogued() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state_paced(
        dir.path(),
        "cell.xml",
        TOKEN,
        "127.0.0.1:8080",
        robot_bridge::Pacing::Accelerated { factor: 4 },
    );
    let app = router(state);

    // Nothing loaded: a demonstration has nothing to run on.
    let (code, e, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"d0"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{e}");
    assert!(error_of(&e).contains("no task is loaded"), "{e}");
    // Bad loads are named, and change nothing.
    for (body, want, says) in [
        (
            r#"{"task":"nosuch"}"#,
            StatusCode::NOT_FOUND,
            "no task 'nosuch'",
        ),
        (
            r#"{"task":"insertion_puzzle","variant":"purple"}"#,
            StatusCode::NOT_FOUND,
            "no variant 'purple'",
        ),
        (
            r#"{"task":"insertion_puzzle","bogus":1}"#,
            StatusCode::BAD_REQUEST,
            "bogus",
        ),
        (
            r#"{"task":"insertion_puzzle","seed":"x"}"#,
            StatusCode::BAD_REQUEST,
            "seed",
        ),
    ] {
        let (code, e, _) = call(&app, "POST", "/api/v1/cell/load", Some(body)).await;
        assert_eq!(code, want, "{body}: {e}");
        assert!(error_of(&e).contains(says), "{body}: {e}");
    }
    let (_, status, _) = call(&app, "GET", "/api/v1/status", None).await;
    assert!(status["task"].is_null(), "{status}");

    let (code, tasks, _) = call(&app, "GET", "/api/v1/tasks", None).await;
    assert_eq!(code, StatusCode::OK);
    let names: Vec<&str> = tasks["tasks"]
        .as_array()
        .map(|a| a.iter().filter_map(|t| t["name"].as_str()).collect())
        .unwrap_or_default();
    assert!(
        names.contains(&"insertion_puzzle") && names.contains(&"drawer"),
        "{tasks}"
    );

    let (code, loaded, _) = call(
        &app,
        "POST",
        "/api/v1/cell/load",
        Some(r#"{"task":"insertion_puzzle"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{loaded}");
    assert_eq!(
        loaded["variant"], "orange",
        "the demonstration's variant by default"
    );
    let (_, status, _) = call(&app, "GET", "/api/v1/status", None).await;
    assert_eq!(status["task"]["task"], "insertion_puzzle");
    assert!(
        status["scene"]
            .as_str()
            .unwrap_or("")
            .ends_with("scene_orange.xml"),
        "{status}"
    );

    // The fixtures move by a given shift, or by one drawn from the task's distribution.
    let (code, moved, _) = call(
        &app,
        "POST",
        "/api/v1/cell/perturb",
        Some(r#"{"fixture_shift":[0.01,0.0,0.0]}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{moved}");
    assert!(
        (moved["translation_m"][0].as_f64().unwrap_or(0.0) - 0.01).abs() < 1e-9,
        "{moved}"
    );
    for body in [
        r#"{}"#,
        r#"{"fixture_shift":[0,0,0],"seed":1}"#,
        r#"{"seed":"x"}"#,
    ] {
        let (code, e, _) = call(&app, "POST", "/api/v1/cell/perturb", Some(body)).await;
        assert_eq!(code, StatusCode::BAD_REQUEST, "{body}: {e}");
    }

    // The demonstration starts as a job.
    let (code, job, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"d1","seed":3}"#),
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{job}");
    let id = job["id"].as_u64().expect("a job id");
    assert_eq!(job["state"], "running");
    // One robot job at a time: another demonstration, a load, a reset are refused, naming it,
    // and nothing of theirs is stored.
    for (path, body) in [
        ("/api/v1/demonstrations", Some(r#"{"name":"d2"}"#)),
        ("/api/v1/cell/load", Some(r#"{"task":"drawer"}"#)),
        ("/api/v1/cell/reset", None),
        ("/api/v1/cell/perturb", Some(r#"{"seed":1}"#)),
    ] {
        let (code, e, _) = call(&app, "POST", path, body).await;
        assert_eq!(code, StatusCode::CONFLICT, "{path}: {e}");
        assert!(
            error_of(&e).contains(&format!("job {id} is running")),
            "{path}: {e}"
        );
    }
    let (_, recs, _) = call(&app, "GET", "/api/v1/recordings", None).await;
    assert_eq!(recs.as_array().map(Vec::len), Some(1), "{recs}");
    assert_eq!(recs[0]["status"], "recording");
    // Progress moves while it runs.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let (_, mid, _) = call(&app, "GET", &format!("/api/v1/jobs/{id}"), None).await;
    let (done, total) = (
        mid["done"].as_u64().unwrap_or(0),
        mid["total"].as_u64().unwrap_or(0),
    );
    assert!(
        total > 5 && done > 0 && done < total,
        "progress {done}/{total}: {mid}"
    );

    let job = wait_job(&app, id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["done"], job["total"]);
    let demo = &job["result"]["demonstration"];
    assert_eq!(demo["stages"]["completed"], true, "{job}");
    assert_eq!(
        (demo["task"].as_str(), demo["seed"].as_u64()),
        (Some("insertion_puzzle"), Some(3))
    );
    let rec = &job["result"]["recording"];
    assert_eq!(
        (rec["status"].as_str(), rec["kind"].as_str()),
        (Some("complete"), Some("demonstration"))
    );

    // Listed, downloadable, and it segments into the paper's seven phases.
    let (_, demos, _) = call(&app, "GET", "/api/v1/demonstrations", None).await;
    assert_eq!(demos.as_array().map(Vec::len), Some(1), "{demos}");
    assert_eq!(demos[0]["recording"], "d1");
    let (code, _, mcap) = call(&app, "GET", "/api/v1/recordings/d1/mcap", None).await;
    assert_eq!(code, StatusCode::OK);
    let file = dir.path().join("recordings/d1.mcap");
    assert_eq!(
        mcap,
        std::fs::read(&file).expect("the file"),
        "the download is the file"
    );
    let report =
        studio_server::teach::segment_recording(&file, &Default::default()).expect("segments");
    assert_eq!(report.segmentation.segments.len(), 7);
    assert_eq!(
        rec["samples"].as_u64(),
        Some(
            studio_server::recording::read_recording(&file)
                .expect("reads")
                .demonstration
                .len() as u64
        )
    );
    let (code, e, _) = call(&app, "GET", "/api/v1/recordings/nosuch/mcap", None).await;
    assert_eq!(code, StatusCode::NOT_FOUND, "{e}");
    // The name is taken now.
    let (code, e, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"d1"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{e}");
    assert!(error_of(&e).contains("exists"), "{e}");
    let (code, e, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"d9","style":"sloppy"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::BAD_REQUEST, "{e}");
    assert!(error_of(&e).contains("sloppy"), "{e}");

    // A demonstration cancelled halfway: the robot holds, the job says so, the recording is
    // kept (nothing is lost).
    let (code, job, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"d3"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{job}");
    let id3 = job["id"].as_u64().expect("id");
    tokio::time::sleep(Duration::from_millis(800)).await;
    let (code, _, _) = call(&app, "POST", &format!("/api/v1/jobs/{id3}/cancel"), None).await;
    assert_eq!(code, StatusCode::OK);
    let job = wait_job(&app, id3).await;
    assert_eq!(job["state"], "cancelled", "{job}");
    tokio::time::sleep(Duration::from_millis(100)).await;
    let (_, status, _) = call(&app, "GET", "/api/v1/status", None).await;
    assert_eq!(status["mode"], "hold", "{status}");
    assert!(status["job"].is_null(), "{status}");
    let (_, r3, _) = call(&app, "GET", "/api/v1/recordings/d3", None).await;
    assert_eq!(r3["status"], "complete", "{r3}");

    // Unknown, ended and malformed job ids.
    for (path, want) in [
        ("/api/v1/jobs/99/cancel", StatusCode::NOT_FOUND),
        (
            &format!("/api/v1/jobs/{id}/cancel") as &str,
            StatusCode::CONFLICT,
        ),
        ("/api/v1/jobs/abc/cancel", StatusCode::BAD_REQUEST),
    ] {
        let (code, e, _) = call(&app, "POST", path, None).await;
        assert_eq!(code, want, "{path}: {e}");
    }
    let (_, jobs, _) = call(&app, "GET", "/api/v1/jobs", None).await;
    assert_eq!(jobs.as_array().map(Vec::len), Some(2), "{jobs}");
    cell.shutdown();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_demonstration_given_by_guiding_the_arm_is_recorded_until_finished() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state_paced(
        dir.path(),
        "cell.xml",
        TOKEN,
        "127.0.0.1:8080",
        // Real time, as a technician guides: the guiding watchdog's 100 ms is wall time here.
        robot_bridge::Pacing::RealTime,
    );
    let app = router(state);
    let (code, e, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations/guided",
        Some(r#"{"name":"g0"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "nothing loaded: {e}");
    let (code, _, _) = call(
        &app,
        "POST",
        "/api/v1/cell/load",
        Some(r#"{"task":"insertion_puzzle"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    let (code, e, _) = call(&app, "POST", "/api/v1/demonstrations/guided/finish", None).await;
    assert_eq!(code, StatusCode::CONFLICT, "none recording: {e}");

    let (code, job, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations/guided",
        Some(r#"{"name":"g1"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{job}");
    let id = job["id"].as_u64().expect("id");
    assert_eq!(job["kind"], "guided_demonstration");
    // Another job cannot start while the technician guides.
    let (code, e, _) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"s1"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{e}");

    // The technician's hand moves the arm 3 cm down and 2 cm aside, a pose every 10 ms (the
    // guiding watchdog holds the arm after 100 ms without one).
    let (_, status, _) = call(&app, "GET", "/api/v1/status", None).await;
    let p: Vec<f64> = serde_json::from_value(status["ee_position_m"].clone()).expect("position");
    let q: Vec<f64> =
        serde_json::from_value(status["ee_orientation_xyzw"].clone()).expect("quaternion");
    let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[3], q[0], q[1], q[2],
    ));
    for k in 1..=150 {
        let s = k as f64 / 150.0;
        let hand = nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(p[0], p[1] + 0.02 * s, p[2] - 0.03 * s),
            rotation,
        );
        let cmd = serde_json::to_string(&robot_bridge::Command::Guide {
            base_from_hand: hand,
        })
        .expect("JSON");
        let (code, e, _) = call(&app, "POST", "/api/v1/cell/command", Some(&cmd)).await;
        if code != StatusCode::OK {
            let (_, st, _) = call(&app, "GET", "/api/v1/status", None).await;
            panic!("step {k}: {e}; status {}", st["stop_text"]);
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let (_, status, _) = call(&app, "GET", "/api/v1/status", None).await;
    assert_eq!(status["mode"], "guided", "{status}");
    // The technician lets go, then finishes.
    let (code, _, _) = call(
        &app,
        "POST",
        "/api/v1/cell/command",
        Some(r#"{"type":"hold"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    tokio::time::sleep(Duration::from_millis(100)).await;
    let (_, status, _) = call(&app, "GET", "/api/v1/status", None).await;
    let z: f64 = status["ee_position_m"][2].as_f64().expect("z");
    assert!(
        p[2] - z > 0.02,
        "the arm followed the hand down: {:.3} → {z:.3}",
        p[2]
    );

    let (code, _, _) = call(&app, "POST", "/api/v1/demonstrations/guided/finish", None).await;
    assert_eq!(code, StatusCode::OK);
    let job = wait_job(&app, id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let demo = &job["result"]["demonstration"];
    assert_eq!(demo["style"], "guided by hand");
    assert_eq!(
        demo["stages"]["inserted"], false,
        "the part never went in: {demo}"
    );
    let rec = &job["result"]["recording"];
    assert_eq!(rec["status"], "complete");
    let file = dir.path().join("recordings/g1.mcap");
    let readout = studio_server::recording::read_recording(&file).expect("reads");
    let first = readout
        .demonstration
        .waypoints
        .first()
        .expect("samples")
        .base_from_ee
        .translation
        .z;
    let last = readout
        .demonstration
        .waypoints
        .last()
        .expect("samples")
        .base_from_ee
        .translation
        .z;
    assert!(
        first - last > 0.02,
        "the recording has the motion: {first:.3} → {last:.3}"
    );
    let (_, status, _) = call(&app, "GET", "/api/v1/status", None).await;
    assert_eq!(
        status["mode"], "hold",
        "the arm holds where it was let go: {status}"
    );
    cell.shutdown();
}

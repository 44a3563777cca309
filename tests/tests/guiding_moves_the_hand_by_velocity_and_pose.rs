//! Guiding over the HTTP API: the teaching hand moved by velocity targets (a keyboard's jog,
//! re-sent while the key is held, stopped by the dead-man when they stop) and pose targets;
//! the gripper opened by a target; a target out of bounds refused naming its field; guiding refused while another job drives
//! the robot; and a guided demonstration recorded from velocity targets alone. The cell runs
//! in real time: the dead-man is wall-clock.

use std::time::{Duration, Instant};

use axum::http::StatusCode;
use nalgebra::{Quaternion, UnitQuaternion};
use studio_server::http::router;

const TOKEN: &str = "guiding-test-token";

async fn call(
    app: &axum::Router,
    method: &str,
    uri: &str,
    body: Option<&str>,
) -> (StatusCode, serde_json::Value) {
    let a = studio_tests::http::call(app, TOKEN, method, uri, body).await;
    (a.status, a.json())
}

/// The TCP's position and orientation, as `/api/v1/status` reports them.
async fn pose(app: &axum::Router) -> ([f64; 3], UnitQuaternion<f64>, serde_json::Value) {
    let (code, st) = call(app, "GET", "/api/v1/status", None).await;
    assert_eq!(code, StatusCode::OK);
    let p: [f64; 3] = serde_json::from_value(st["ee_position_m"].clone()).expect("position");
    let q: [f64; 4] =
        serde_json::from_value(st["ee_orientation_xyzw"].clone()).expect("quaternion");
    let r = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    (p, r, st)
}

async fn wait_job(app: &axum::Router, id: u64) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (code, job) = call(app, "GET", &format!("/api/v1/jobs/{id}"), None).await;
        assert_eq!(code, StatusCode::OK, "{job}");
        if ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap_or("")) {
            return job;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "job {id}: {job}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Sends `body` every 100 ms for `secs` (a key held); every answer names job `id`.
async fn hold_key(app: &axum::Router, body: &str, secs: f64, id: u64) {
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < secs {
        let (code, job) = call(app, "POST", "/api/v1/cell/guide", Some(body)).await;
        assert_eq!(code, StatusCode::OK, "{job}");
        assert_eq!(job["id"].as_u64(), Some(id), "the same guiding job: {job}");

        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

fn error_of(v: &serde_json::Value) -> String {
    v["error"].as_str().unwrap_or("").to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_hand_follows_velocity_and_pose_targets_and_stops_when_they_stop() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state(dir.path(), "cell.xml", TOKEN, "127.0.0.1:8080");
    let app = router(state);
    let (before, _, _) = pose(&app).await;
    let (code, _) = call(
        &app,
        "POST",
        "/api/v1/cell/load",
        Some(r#"{"task":"insertion_puzzle"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK);

    // Refused, naming what is wrong, and nothing starts.
    for (body, says) in [
        (r#"{"linear_m_s":[1.0,0,0]}"#, "linear_m_s"),
        (r#"{"angular_deg_s":[0,0,400]}"#, "angular_deg_s"),
        (r#"{"linear_m_s":[0,0,0.01],"stop":true}"#, "exactly one"),
        (r#"{}"#, "exactly one"),
        (
            r#"{"pose":{"position_m":[5.0,0,0.3],"rpy_deg":[180,0,0]}}"#,
            "pose",
        ),
        (
            r#"{"pose":{"position_m":[0.5,0,0.3],"rpy_deg":[180,0,0]},"frame":"tool"}"#,
            "frame",
        ),
        (r#"{"linear_m_s":[0,0,0.01],"speed":1}"#, "speed"),
        (r#"{"gripper":1.5}"#, "gripper"),
        (r#"{"gripper":0.0,"stop":true}"#, "exactly one"),
        (r#"{"stop":true}"#, "nothing is being guided"),
    ] {
        let (code, e) = call(&app, "POST", "/api/v1/cell/guide", Some(body)).await;
        assert!(
            code == StatusCode::BAD_REQUEST || code == StatusCode::CONFLICT,
            "{body}: {code} {e}"
        );
        assert!(error_of(&e).contains(says), "{body}: {e}");
    }
    let (_, jobs) = call(&app, "GET", "/api/v1/jobs", None).await;
    assert_eq!(jobs.as_array().map(Vec::len), Some(0), "{jobs}");

    // Up at 4 cm/s for 1 s, the key re-sent every 100 ms — from where the new cell's telemetry
    // says the hand is: the staged start pose, far from the bare cell's (the status reports
    // the old cell's last sample until the new loop's first arrives).
    // Then until two readings 100 ms apart agree within 1 mm: the new loop's first samples can
    // be of the hand still settling into the start pose.
    let dist = |a: &[f64], b: &[f64]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let t0 = Instant::now();
    let mut last: Option<[f64; 3]> = None;
    let (p0, r0) = loop {
        let (p, r, _) = pose(&app).await;
        let moved = dist(&p, &before);
        if moved > 0.05 && last.is_some_and(|l| dist(&l, &p) < 0.001) {
            break (p, r);
        }
        last = (moved > 0.05).then_some(p);
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "the new cell never reported"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let (code, job) = call(
        &app,
        "POST",
        "/api/v1/cell/guide",
        Some(r#"{"linear_m_s":[0,0,0.04]}"#),
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{job}");
    assert_eq!(job["kind"], "guiding");
    let id = job["id"].as_u64().expect("id");
    hold_key(&app, r#"{"linear_m_s":[0,0,0.04]}"#, 1.0, id).await;
    // The key is released: the dead-man (0.3 s) stops the hand.
    tokio::time::sleep(Duration::from_millis(700)).await;
    let (p1, _, st) = pose(&app).await;
    assert_eq!(st["mode"], "guided", "{st}");
    let rise = p1[2] - p0[2];
    assert!(
        (0.025..0.065).contains(&rise),
        "the hand rose {rise:.4} m in about 1.1 s at 4 cm/s"
    );
    tokio::time::sleep(Duration::from_millis(500)).await;
    let (p2, _, _) = pose(&app).await;
    assert!(
        (p2[2] - p1[2]).abs() < 0.003,
        "it stays after the dead-man: {:.4} → {:.4}",
        p1[2],
        p2[2]
    );

    // Turned 30 °/s about the tool's z for 0.6 s (the way joint 7 has room: the task starts
    // it 15° from its limit the other way).
    hold_key(
        &app,
        r#"{"angular_deg_s":[0,0,-30],"frame":"tool"}"#,
        0.6,
        id,
    )
    .await;
    tokio::time::sleep(Duration::from_millis(700)).await;
    let (_, r1, _) = pose(&app).await;
    let turned = r0.angle_to(&r1).to_degrees();
    assert!((8.0..30.0).contains(&turned), "turned {turned:.1}°");

    // Back to where it started, by a pose target (0.1 m/s, 45 °/s).
    let (roll, pitch, yaw) = r0.euler_angles();
    let back = serde_json::json!({ "pose": {
        "position_m": p0,
        "rpy_deg": [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
    }});
    let (code, job) = call(&app, "POST", "/api/v1/cell/guide", Some(&back.to_string())).await;
    assert_eq!(code, StatusCode::OK, "{job}");
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let (p3, r3, _) = pose(&app).await;
    let off = ((p3[0] - p0[0]).powi(2) + (p3[1] - p0[1]).powi(2) + (p3[2] - p0[2]).powi(2)).sqrt();
    assert!(off < 0.006, "back within {off:.4} m");
    assert!(
        r3.angle_to(&r0).to_degrees() < 3.0,
        "and turned back: {:.1}°",
        r3.angle_to(&r0).to_degrees()
    );

    // Another job cannot start while guiding; guiding's stop lets go and ends the job.
    let (code, e) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"s1"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{e}");
    let (code, _) = call(&app, "POST", "/api/v1/cell/guide", Some(r#"{"stop":true}"#)).await;
    assert_eq!(code, StatusCode::OK);
    let job = wait_job(&app, id).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["result"]["stopped"], true, "{job}");
    let (_, _, st) = pose(&app).await;
    assert_eq!(st["mode"], "hold", "let go, the arm holds: {st}");

    // While a scripted demonstration drives the robot, guiding is refused.
    let (code, demo) = call(
        &app,
        "POST",
        "/api/v1/demonstrations",
        Some(r#"{"name":"s2"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{demo}");
    let (code, e) = call(
        &app,
        "POST",
        "/api/v1/cell/guide",
        Some(r#"{"linear_m_s":[0,0,0.01]}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{e}");
    assert!(error_of(&e).contains("is running"), "{e}");
    let demo_id = demo["id"].as_u64().expect("id");
    let (code, _) = call(
        &app,
        "POST",
        &format!("/api/v1/jobs/{demo_id}/cancel"),
        None,
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    wait_job(&app, demo_id).await;

    // A guided demonstration given with velocity targets only: 3 cm down, recorded.
    let (code, g) = call(
        &app,
        "POST",
        "/api/v1/demonstrations/guided",
        Some(r#"{"name":"g1"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{g}");
    let gid = g["id"].as_u64().expect("id");
    hold_key(&app, r#"{"linear_m_s":[0,0,-0.03]}"#, 1.0, gid).await;
    // The gripper toggled from the guiding client (the teaching hand's thumb): it opens.
    let (_, _, st) = pose(&app).await;
    let closed = st["gripper"]["g"].as_f64().expect("the gripper's opening");
    let (code, job) = call(
        &app,
        "POST",
        "/api/v1/cell/guide",
        Some(r#"{"gripper":1.0}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{job}");
    assert_eq!(
        job["id"].as_u64(),
        Some(gid),
        "the recording's job takes it: {job}"
    );
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let (_, _, st) = pose(&app).await;
    let opened = st["gripper"]["g"].as_f64().expect("the gripper's opening");
    assert!(
        opened > closed + 0.3,
        "the gripper opened: {closed:.2} → {opened:.2}"
    );
    let (code, e) = call(&app, "POST", "/api/v1/cell/guide", Some(r#"{"stop":true}"#)).await;
    assert_eq!(
        code,
        StatusCode::CONFLICT,
        "a recording is finished, not stopped: {e}"
    );
    tokio::time::sleep(Duration::from_millis(600)).await;
    let (code, _) = call(&app, "POST", "/api/v1/demonstrations/guided/finish", None).await;
    assert_eq!(code, StatusCode::OK);
    let job = wait_job(&app, gid).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let readout = studio_server::recording::read_recording(&dir.path().join("recordings/g1.mcap"))
        .expect("the recording reads back");
    let z: Vec<f64> = readout
        .demonstration
        .waypoints
        .iter()
        .map(|w| w.base_from_ee.translation.z)
        .collect();
    let (first, last) = (z[0], z[z.len() - 1]);
    assert!(
        first - last > 0.02,
        "the recording has the motion down: {first:.4} → {last:.4}"
    );
    cell.shutdown();
}

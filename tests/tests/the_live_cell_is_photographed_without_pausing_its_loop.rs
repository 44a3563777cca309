//! `GET /api/v1/cell/snapshot`: pictures of the live cell drawn beside its 1 kHz loop from a
//! copy of its model that follows the joint positions the tick publishes — while a job drives
//! the robot, the loop never paused for them; bad requests name what is wrong.

use std::time::Duration;

use axum::http::StatusCode;
use studio_server::http::router;
use studio_server::snapshot::{read_depth_png, read_rgb_png};

const TOKEN: &str = "snapshot-test-token";

async fn call(
    app: &axum::Router,
    method: &str,
    uri: &str,
    body: Option<&str>,
) -> (StatusCode, axum::http::HeaderMap, Vec<u8>) {
    let a = studio_tests::http::call(app, TOKEN, method, uri, body).await;
    (a.status, a.headers, a.body)
}

fn robot_time(h: &axum::http::HeaderMap) -> f64 {
    h.get("x-robot-time")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse().ok())
        .expect("X-Robot-Time")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn snapshots_follow_the_live_cell_while_a_job_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state(dir.path(), "cell.xml", TOKEN, "127.0.0.1:8080");
    let app = router(state);
    let (code, _, _) = call(
        &app,
        "POST",
        "/api/v1/cell/load",
        Some(r#"{"task":"insertion_puzzle"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK);

    // Refused, naming what is wrong.
    for (query, says) in [
        ("camera=ceiling", "wrist_rgbd"),
        ("light=dim", "light"),
        ("image=ir", "image"),
        ("width=5", "px"),
        ("zoom=2", "zoom"),
    ] {
        let (code, _, body) =
            call(&app, "GET", &format!("/api/v1/cell/snapshot?{query}"), None).await;
        let text = String::from_utf8_lossy(&body);
        assert_eq!(code, StatusCode::BAD_REQUEST, "{query}: {text}");
        assert!(text.contains(says), "{query}: {text}");
    }

    // The loop that runs now: a cell surgery would end it and start another from tick 0.
    let ticks_before = cell.loop_status().report.ticks;
    let (code, h, first) = call(&app, "GET", "/api/v1/cell/snapshot?camera=wrist", None).await;
    assert_eq!(code, StatusCode::OK, "{}", String::from_utf8_lossy(&first));
    assert_eq!(
        h.get("content-type").map(|v| v.as_bytes()),
        Some(&b"image/png"[..])
    );
    let t0 = robot_time(&h);
    let (size, a) = read_rgb_png(&first).expect("an RGB PNG");
    assert_eq!(size, (640, 480));
    let (code, _, depth) = call(
        &app,
        "GET",
        "/api/v1/cell/snapshot?camera=wrist&image=depth",
        None,
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    let ((w, h_px), mm) = read_depth_png(&depth).expect("a 16-bit PNG");
    let centre = mm[(h_px / 2 * w + w / 2) as usize];
    assert!(
        (100..600).contains(&centre),
        "the wrist camera looks down at the board: {centre} mm at the centre"
    );

    // The hand goes up 4 cm/s for 1 s — a guiding job drives the robot — and the pictures
    // follow it.
    let (code, _, _) = call(
        &app,
        "POST",
        "/api/v1/cell/guide",
        Some(r#"{"linear_m_s":[0,0,0.04]}"#),
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED);
    for _ in 0..9 {
        tokio::time::sleep(Duration::from_millis(100)).await;
        call(
            &app,
            "POST",
            "/api/v1/cell/guide",
            Some(r#"{"linear_m_s":[0,0,0.04]}"#),
        )
        .await;
    }
    let (code, h, later) = call(&app, "GET", "/api/v1/cell/snapshot?camera=wrist", None).await;
    assert_eq!(code, StatusCode::OK, "while the guiding job runs");
    assert!(robot_time(&h) > t0 + 0.5, "a later robot time");
    let (_, b) = read_rgb_png(&later).expect("an RGB PNG");
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| f64::from(x.abs_diff(*y)))
        .sum::<f64>()
        / a.len() as f64;
    assert!(
        diff > 2.0,
        "the picture changed as the hand rose: mean difference {diff:.2}/255"
    );
    std::fs::write(
        studio_tests::figures_dir().join("snapshot_live_wrist_after_rising.png"),
        &later,
    )
    .expect("writes");
    let ticks_after = cell.loop_status().report.ticks;
    assert!(
        ticks_after > ticks_before + 500,
        "the same loop ran on through every picture: ticks {ticks_before} → {ticks_after}"
    );
    cell.shutdown();
}

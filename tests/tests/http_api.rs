//! The headless HTTP API of the cell: status, commands (with clear errors), e-stop and
//! recovery, recordings — the same calls the browser app makes.

use std::time::Duration;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use http_body_util::BodyExt;
use studio_server::http::router;
use tower::ServiceExt;

const TOKEN: &str = "test-token";

async fn call(
    app: &axum::Router,
    method: &str,
    uri: &str,
    body: Option<&str>,
) -> (StatusCode, serde_json::Value) {
    let mut req = Request::builder()
        .method(method)
        .uri(uri)
        .header("authorization", format!("Bearer {TOKEN}"));
    if body.is_some() || method != "GET" {
        // As the browser app sends every POST.
        req = req.header("content-type", "application/json");
    }
    let req = req
        .body(
            body.map(|b| Body::from(b.to_string()))
                .unwrap_or_else(Body::empty),
        )
        .expect("request");
    let resp = app.clone().oneshot(req).await.expect("the router answers");
    let status = resp.status();
    let bytes = resp.into_body().collect().await.expect("body").to_bytes();
    let v = serde_json::from_slice(&bytes)
        .unwrap_or_else(|_| serde_json::Value::String(String::from_utf8_lossy(&bytes).into()));
    (status, v)
}

async fn wait_for(
    app: &axum::Router,
    pred: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    for _ in 0..200 {
        let (_, s) = call(app, "GET", "/api/v1/status", None).await;
        if pred(&s) {
            return s;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!("status never matched");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn status_commands_estop_recover_and_recordings() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state(dir.path(), "cell.xml", TOKEN, "127.0.0.1:8080");
    let app = router(state);

    let (code, page) = call(&app, "GET", "/", None).await;
    assert_eq!(code, StatusCode::OK);
    // The browser app's page (its e-stop and everything else are drawn by its script).
    assert!(
        page.as_str()
            .is_some_and(|p| p.contains(r#"<div id="app""#)),
        "{page}"
    );

    let s = wait_for(&app, |s| s["time_secs"].as_f64().unwrap_or(0.0) > 0.05).await;
    assert_eq!(s["mode"], "hold");
    assert!(s["loop"]["running"].as_bool().unwrap_or(false));
    assert!(
        (s["ee_position_m"][2].as_f64().unwrap_or(0.0) - 0.487).abs() < 0.01,
        "{s}"
    );

    // Bad commands are named and rejected.
    let (code, e) = call(
        &app,
        "POST",
        "/api/v1/cell/command",
        Some(r#"{"type":"gripper","g":3}"#),
    )
    .await;
    assert_eq!(code, StatusCode::BAD_REQUEST);
    assert!(
        e["error"]
            .as_str()
            .is_some_and(|m| m.contains("g") && m.contains("outside [0, 1]")),
        "{e}"
    );
    // Unknown fields are refused by name, not ignored: in a command, in a recording's request;
    // a malformed query answers JSON too.
    for (uri, body, field) in [
        (
            "/api/v1/cell/command",
            r#"{"type":"gripper","g":0.5,"speed":2}"#,
            "speed",
        ),
        (
            "/api/v1/recordings",
            r#"{"name":"x","format":"bag"}"#,
            "format",
        ),
    ] {
        let (code, e) = call(&app, "POST", uri, Some(body)).await;
        assert_eq!(code, StatusCode::BAD_REQUEST, "{uri} {body}: {e}");
        assert!(
            e["error"].as_str().is_some_and(|m| m.contains(field)),
            "{uri}: {e}"
        );
    }
    // A value of the wrong type is named by its path where the body's shape allows it.
    let (code, e) = call(&app, "POST", "/api/v1/recordings", Some(r#"{"name":5}"#)).await;
    assert_eq!(code, StatusCode::BAD_REQUEST, "{e}");
    assert!(
        e["error"]
            .as_str()
            .is_some_and(|m| m.starts_with("recording: name: invalid type")),
        "{e}"
    );
    let (code, e) = call(&app, "GET", "/api/v1/events?since=abc", None).await;
    assert_eq!(code, StatusCode::BAD_REQUEST, "{e}");
    assert!(
        e["error"].as_str().is_some_and(|m| m.contains("since")),
        "{e}"
    );
    let (code, e) = call(
        &app,
        "POST",
        "/api/v1/cell/command",
        Some(r#"{"type":"teleport"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::BAD_REQUEST);
    assert!(
        e["error"]
            .as_str()
            .is_some_and(|m| m.contains("unknown variant")),
        "{e}"
    );

    // A command of the wrong shape is named by its path inside the command.
    let setpoint = serde_json::to_value(robot_bridge::Command::Setpoint(robot_bridge::Setpoint {
        base_from_goal: nalgebra::Isometry3::translation(0.4, 0.0, 0.4),
        gains: robot_bridge::Gains::TABLE_I,
    }))
    .expect("JSON");
    let mut bad_gains = setpoint.clone();
    let first_gain = bad_gains["gains"]
        .as_object()
        .and_then(|g| g.keys().next().cloned())
        .expect("gains have fields");
    bad_gains["gains"][&first_gain] = serde_json::json!("stiff");
    let (code, e) = call(
        &app,
        "POST",
        "/api/v1/cell/command",
        Some(&setpoint.to_string()),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "a whole setpoint goes through: {e}");
    let (code, e) = call(
        &app,
        "POST",
        "/api/v1/cell/command",
        Some(r#"{"type":"hold"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{e}");
    for (body, says) in [
        (
            r#"{"type":"gripper","g":"x"}"#.to_string(),
            "command (gripper): g: invalid type".to_string(),
        ),
        (
            r#"{"type":"gripper","g":0.5,"extra":1}"#.to_string(),
            "unknown field `extra`".to_string(),
        ),
        (
            r#"{"type":"hold","g":1}"#.to_string(),
            "command (hold)".to_string(),
        ),
        (r#"{"g":0.5}"#.to_string(), "type: missing".to_string()),
        (r#"[1,2]"#.to_string(), "JSON object".to_string()),
        (
            bad_gains.to_string(),
            format!("command (setpoint): gains.{first_gain}: invalid type"),
        ),
    ] {
        let (code, e) = call(&app, "POST", "/api/v1/cell/command", Some(&body)).await;
        assert_eq!(code, StatusCode::BAD_REQUEST, "{body}: {e}");
        assert!(
            e["error"].as_str().is_some_and(|m| m.contains(&says)),
            "{says}: {e}"
        );
    }

    // Recording: bad names are refused; a run is recorded and closed.
    let (code, _) = call(
        &app,
        "POST",
        "/api/v1/recordings",
        Some(r#"{"name":"../etc"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::BAD_REQUEST);
    let (code, r) = call(
        &app,
        "POST",
        "/api/v1/recordings",
        Some(r#"{"name":"demo-1"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{r}");
    let (code, _) = call(
        &app,
        "POST",
        "/api/v1/recordings",
        Some(r#"{"name":"demo-2"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT);

    // A gripper command goes through.
    let (code, _) = call(
        &app,
        "POST",
        "/api/v1/cell/command",
        Some(r#"{"type":"gripper","g":0.25}"#),
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    wait_for(&app, |s| {
        (s["gripper"]["command_g"].as_f64().unwrap_or(1.0) - 0.25).abs() < 1e-9
    })
    .await;

    // E-stop: the stop and its reason show in the status and the events.
    let (code, _) = call(&app, "POST", "/api/v1/cell/estop", None).await;
    assert_eq!(code, StatusCode::OK);
    let s = wait_for(&app, |s| s["mode"] == "stopped").await;
    assert_eq!(s["stop"]["reason"], "e_stop");
    assert!(
        s["stop_text"]
            .as_str()
            .is_some_and(|t| t.contains("emergency stop"))
    );
    let (_, ev) = call(&app, "GET", "/api/v1/events", None).await;
    let evs = ev.as_array().cloned().unwrap_or_default();
    assert!(
        evs.iter()
            .any(|e| e["kind"]["event"] == "stopped" && e["kind"]["stop"]["reason"] == "e_stop"),
        "{ev}"
    );
    let last_id = evs.last().and_then(|e| e["id"].as_u64()).unwrap_or(0);
    // While stopped, a command the robot would ignore is not queued, and the answer says so.
    let (code, e) = call(
        &app,
        "POST",
        "/api/v1/cell/command",
        Some(r#"{"type":"gripper","g":0.5}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{e}");
    assert!(
        e["error"]
            .as_str()
            .is_some_and(|m| m.contains("stopped") && m.contains("not queued")),
        "{e}"
    );

    let (code, _) = call(&app, "POST", "/api/v1/cell/recover", None).await;
    assert_eq!(code, StatusCode::OK);
    wait_for(&app, |s| s["mode"] == "hold" && s["stop"].is_null()).await;
    let (_, ev) = call(
        &app,
        "GET",
        &format!("/api/v1/events?since={}", last_id + 1),
        None,
    )
    .await;
    assert!(
        ev.as_array()
            .is_some_and(|a| a.iter().any(|e| e["kind"]["event"] == "recovered")),
        "{ev}"
    );

    let (code, fin) = call(&app, "POST", "/api/v1/recordings/stop", None).await;
    assert_eq!(code, StatusCode::OK, "{fin}");
    assert!(fin["samples"].as_u64().unwrap_or(0) > 10, "{fin}");
    let (code, _) = call(&app, "POST", "/api/v1/recordings/stop", None).await;
    assert_eq!(code, StatusCode::NOT_FOUND);
    let (_, list) = call(&app, "GET", "/api/v1/recordings", None).await;
    assert_eq!(names_and_status(&list), vec![("demo-1", "complete")]);
    assert_eq!(list[0]["file"], "recordings/demo-1.mcap");
    let readout = studio_server::recording::read_recording(
        &dir.path().join("recordings").join("demo-1.mcap"),
    )
    .expect("reads");
    assert!(
        readout
            .demonstration
            .events
            .iter()
            .any(|e| e.kind == "stopped")
    );
    assert_eq!(
        readout.demonstration.len() as u64,
        fin["samples"].as_u64().unwrap_or(0)
    );

    let (code, _) = call(&app, "GET", "/api/v1/health", None).await;
    assert_eq!(code, StatusCode::OK);
    cell.shutdown();
}

/// The catalogue's list as (name, status) pairs.
fn names_and_status(list: &serde_json::Value) -> Vec<(&str, &str)> {
    list.as_array()
        .map(|a| {
            a.iter()
                .map(|r| {
                    (
                        r["name"].as_str().unwrap_or("?"),
                        r["status"].as_str().unwrap_or("?"),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Eight clients start a recording at once, under one name: exactly one starts it, the others
/// get 409 naming why, and the one file reads back whole after the stop. A second name while
/// it runs is refused too, and a name that exists is never overwritten.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parallel_recording_starts_give_one_recording() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state(dir.path(), "cell.xml", TOKEN, "127.0.0.1:8080");
    let app = router(state);
    let starts: Vec<_> = (0..8)
        .map(|_| {
            let app = app.clone();
            tokio::spawn(async move {
                call(
                    &app,
                    "POST",
                    "/api/v1/recordings",
                    Some(r#"{"name":"race"}"#),
                )
                .await
            })
        })
        .collect();
    let mut ok = 0;
    for s in starts {
        let (code, body) = s.await.expect("the request ran");
        match code {
            StatusCode::OK => ok += 1,
            StatusCode::CONFLICT => {
                let e = body["error"].as_str().unwrap_or("");
                assert!(
                    e.contains("already running") || e.contains("exists"),
                    "{body}"
                );
            }
            other => panic!("{other}: {body}"),
        }
    }
    assert_eq!(ok, 1, "exactly one start wins");
    let (code, body) = call(
        &app,
        "POST",
        "/api/v1/recordings",
        Some(r#"{"name":"other"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{body}");
    tokio::time::sleep(Duration::from_millis(200)).await;
    let (code, fin) = call(&app, "POST", "/api/v1/recordings/stop", None).await;
    assert_eq!(code, StatusCode::OK, "{fin}");
    let race = dir.path().join("recordings").join("race.mcap");
    let readout = studio_server::recording::read_recording(&race).expect("reads");
    assert_eq!(
        readout.demonstration.len() as u64,
        fin["samples"].as_u64().unwrap_or(0)
    );
    assert!(readout.demonstration.len() > 50, "{fin}");
    // The name is taken now: a new start under it is refused and the file is left as it was.
    let before = std::fs::read(&race).expect("readable");
    let (code, body) = call(
        &app,
        "POST",
        "/api/v1/recordings",
        Some(r#"{"name":"race"}"#),
    )
    .await;
    assert_eq!(code, StatusCode::CONFLICT, "{body}");
    assert!(
        body["error"].as_str().is_some_and(|e| e.contains("exists")),
        "{body}"
    );
    assert_eq!(std::fs::read(&race).expect("readable"), before);
    // The refused starts stored nothing: one row, complete, with what the file holds.
    let (_, list) = call(&app, "GET", "/api/v1/recordings", None).await;
    assert_eq!(names_and_status(&list), vec![("race", "complete")]);
    assert_eq!(
        list[0]["samples"].as_u64(),
        Some(readout.demonstration.len() as u64)
    );
    cell.shutdown();
}

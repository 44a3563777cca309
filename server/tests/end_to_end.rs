//! The studio end to end, as a browser or a script drives it: real HTTP and a WebSocket on
//! loopback against the `studio` binary (its cell 8× faster than real time). The puzzle is
//! loaded at start → the scripted demonstration recorded → its segmentation reviewed (two
//! segments merged, the merge undone, approved) → the robot augments the policy (progress on
//! the stream, and the wrist camera's reference pictures taken) → the policy runs on the green
//! puzzle and succeeds → with the board moved 6 cm it succeeds too, the camera finding the
//! board → with the board moved 15 cm (past what the alignment accepts) the run fails and its
//! correction request arrives on the stream with what was expected and what was observed → a
//! correction for a node that did not fail is refused (409), an empty one too (422) → the
//! task's scripted correction is recorded from the failed state and accepted: version 2 of the
//! policy, which succeeds on the trial that failed → version 1 fails there again and its
//! correction is refused, superseded → the server restarts and the catalogue lists all of it.

mod common;

use std::net::TcpStream;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::*;

type Inbox = Arc<Mutex<Vec<serde_json::Value>>>;

/// Opens the stream with `origin`; the WebSocket, or the HTTP status it was refused with.
fn open_stream(
    addr: &str,
    token: &str,
    origin: &str,
) -> Result<tungstenite::WebSocket<TcpStream>, u16> {
    let mut req = tungstenite::client::IntoClientRequest::into_client_request(format!(
        "ws://{addr}/api/v1/stream"
    ))
    .expect("a request");
    let h = req.headers_mut();
    h.insert(
        "Authorization",
        format!("Bearer {token}").parse().expect("header"),
    );
    h.insert("Origin", origin.parse().expect("header"));
    let tcp = TcpStream::connect(addr).expect("connects");
    match tungstenite::client::client(req, tcp) {
        Ok((ws, _)) => Ok(ws),
        Err(tungstenite::handshake::HandshakeError::Failure(tungstenite::Error::Http(r))) => {
            Err(r.status().as_u16())
        }
        Err(e) => panic!("the stream did not open: {e}"),
    }
}

/// Reads the stream into `inbox` until it closes.
fn collect(mut ws: tungstenite::WebSocket<TcpStream>, inbox: Inbox) {
    std::thread::spawn(move || {
        while let Ok(m) = ws.read() {
            if let tungstenite::Message::Text(t) = m
                && let Ok(v) = serde_json::from_str::<serde_json::Value>(&t)
            {
                inbox.lock().unwrap_or_else(|p| p.into_inner()).push(v);
            }
        }
    });
}

fn wait_job(addr: &str, token: &str, id: u64) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (code, job) = json(addr, "GET", &format!("/api/v1/jobs/{id}"), token, None);
        assert_eq!(code, 200, "{job}");
        if ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap_or("")) {
            return job;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(180),
            "job {id} never ended: {job}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Polls evaluation `id` until it is no longer running; its row.
fn wait_evaluation(addr: &str, token: &str, id: i64) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let (code, e) = json(
            addr,
            "GET",
            &format!("/api/v1/evaluations/{id}"),
            token,
            None,
        );
        assert_eq!(code, 200, "{e}");
        if e["status"] != "running" {
            return e;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "evaluation {id} never ended: {e}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn start_job(addr: &str, token: &str, path: &str, body: &str) -> u64 {
    let (code, job) = json(addr, "POST", path, token, Some(body));
    assert_eq!(code, 202, "{path} {body}: {job}");
    job["id"].as_u64().expect("a job id")
}

fn count(list: &serde_json::Value) -> usize {
    list.as_array().map_or(0, Vec::len)
}

#[test]
fn teach_run_fail_and_ask_for_a_correction_then_find_it_all_after_a_restart() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (mut child, addr, token, _) =
        serve_with(dir.path(), &dir.path().join("serve.log"), &["--speed", "8"]);
    let own = format!("http://{addr}");

    // The stream: another page's script is refused, this server's page is let in.
    assert_eq!(
        open_stream(&addr, &token, "http://evil.example").err(),
        Some(403)
    );
    let inbox: Inbox = Arc::default();
    collect(
        open_stream(&addr, &token, &own).expect("the stream opens"),
        Arc::clone(&inbox),
    );
    let t_stream = Instant::now();

    // Demonstrate.
    let (_, status) = json(&addr, "GET", "/api/v1/status", &token, None);
    assert_eq!(status["task"]["task"], "insertion_puzzle", "{status}");
    // The limits the browser's gauge and force plot draw: F_m and its +30 % bound (Table I).
    assert_eq!(status["task"]["wrench_limit_n"], 5.0, "{status}");
    let bound = status["task"]["force_bound_n"].as_f64().expect("the bound");
    assert!((bound - 6.5).abs() < 1e-9, "{status}");
    let id = start_job(
        &addr,
        &token,
        "/api/v1/demonstrations",
        r#"{"name":"d1","seed":3}"#,
    );
    let job = wait_job(&addr, &token, id);
    assert_eq!(job["state"], "succeeded", "{job}");
    let demo = job["result"]["demonstration"]["id"]
        .as_i64()
        .expect("its id");

    // Review the segmentation: merge two segments, undo, approve.
    let seg_path = format!("/api/v1/demonstrations/{demo}/segmentation");
    let (code, seg) = json(&addr, "GET", &seg_path, &token, None);
    assert_eq!(code, 200, "{seg}");
    assert_eq!(count(&seg["revision"]["segments"]), 7);
    let points = count(&seg["plot"]["time_secs"]);
    assert!(points <= 2000);
    // What the browser plots beside the force: the hand's path, and each segment's fit.
    for axis in ["position_x_m", "position_y_m", "position_z_m"] {
        assert_eq!(count(&seg["plot"][axis]), points, "{axis}");
    }
    let fits: Vec<&str> = seg["fits"]
        .as_array()
        .expect("fits")
        .iter()
        .filter_map(|f| f["model"].as_str())
        .collect();
    assert_eq!(fits.len(), 7, "{:?}", seg["fits"]);
    assert_eq!(fits[0], "free_space", "{fits:?}");
    assert!(
        fits.contains(&"rotation") && fits.contains(&"translation"),
        "{fits:?}"
    );
    let (code, merged) = json(
        &addr,
        "POST",
        &format!("{seg_path}/edits"),
        &token,
        Some(r#"{"edit":"merge","first":1}"#),
    );
    assert_eq!(code, 200, "{merged}");
    assert_eq!(count(&merged["revision"]["segments"]), 6);
    // An edit that would invert a segment is refused, and adds no revision.
    let (code, e) = json(
        &addr,
        "POST",
        &format!("{seg_path}/edits"),
        &token,
        Some(r#"{"edit":"move_boundary","after":0,"to_secs":1000.0}"#),
    );
    assert_eq!(code, 422, "{e}");
    let (code, undone) = json(&addr, "POST", &format!("{seg_path}/undo"), &token, None);
    assert_eq!(code, 200, "{undone}");
    assert_eq!(undone["latest"], 3);
    assert_eq!(undone["revision"]["segments"], seg["revision"]["segments"]);
    // Augmentation wants an approved segmentation.
    let (code, e) = json(
        &addr,
        "POST",
        &format!("/api/v1/demonstrations/{demo}/augment"),
        &token,
        Some("{}"),
    );
    assert_eq!(code, 409, "{e}");
    let (code, approved) = json(&addr, "POST", &format!("{seg_path}/approve"), &token, None);
    assert_eq!(
        (code, &approved["approved"]),
        (200, &serde_json::json!(true))
    );

    // Augment, with progress on the stream.
    let id = start_job(
        &addr,
        &token,
        &format!("/api/v1/demonstrations/{demo}/augment"),
        "{}",
    );
    let job = wait_job(&addr, &token, id);
    assert_eq!(job["state"], "succeeded", "{job}");
    let policy = job["result"]["policy"]["id"]
        .as_i64()
        .expect("a policy version");
    // The wrist camera's reference pictures, taken in a headless cell staged as the
    // demonstration was: the free-space node's and the plane node's.
    let vision = job["result"]["vision"].as_str().unwrap_or("");
    assert!(
        vision.contains("p1: ") && vision.contains("p2: ") && vision.contains("reference features"),
        "{vision}"
    );
    // Its log: every probe and transition test with its node and verdict, as they were made.
    let log = job["log"].as_array().expect("the augmentation's log");
    assert!(log.len() >= 10, "{log:?}");
    assert!(
        log.iter().all(|e| e["node"].is_string()
            && e["decision"].is_string()
            && e["blocked"].is_boolean()),
        "{log:?}"
    );
    assert!(
        log.iter().any(|e| e["action"] == "probe")
            && log.iter().any(|e| e["action"] == "transition"),
        "{log:?}"
    );
    std::thread::sleep(Duration::from_millis(300));
    {
        let inbox = inbox.lock().expect("inbox");
        let progress: std::collections::BTreeSet<u64> = inbox
            .iter()
            .filter(|m| m["type"] == "job" && m["job"]["id"] == id)
            .filter_map(|m| m["job"]["done"].as_u64())
            .collect();
        assert!(
            progress.len() >= 3,
            "augmentation progress on the stream: {progress:?}"
        );
        assert!(
            inbox
                .iter()
                .any(|m| m["type"] == "policy" && m["policy"]["id"] == policy),
            "the new policy version on the stream"
        );
    }

    // An evaluation on headless cells beside the live one: refused plans store nothing.
    for (body, code_wanted, says) in [
        (r#"{"policy_id":99}"#.to_string(), 404, "policy"),
        (
            format!(r#"{{"policy_id":{policy},"trials":0}}"#),
            400,
            "trials",
        ),
        (
            format!(r#"{{"policy_id":{policy},"variants":["nosuch"]}}"#),
            400,
            "nosuch",
        ),
        (
            format!(r#"{{"policy_id":{policy},"trails":2}}"#),
            400,
            "trails",
        ),
    ] {
        let (code, e) = json(&addr, "POST", "/api/v1/evaluations", &token, Some(&body));
        assert_eq!(code, code_wanted, "{body}: {e}");
        assert!(
            e["error"].as_str().unwrap_or("").contains(says),
            "{body}: {e}"
        );
    }
    let (_, evals) = json(&addr, "GET", "/api/v1/evaluations", &token, None);
    assert_eq!(count(&evals), 0, "{evals}");
    let (code, eval) = json(
        &addr,
        "POST",
        "/api/v1/evaluations",
        &token,
        Some(&format!(
            r#"{{"policy_id":{policy},"variants":["green"],"trials":2,"first_seed":1001}}"#
        )),
    );
    assert_eq!(code, 202, "{eval}");
    let eval_id = eval["id"].as_i64().expect("an evaluation id");
    assert_eq!(
        (eval["status"].as_str(), eval["total"].as_u64()),
        (Some("running"), Some(2))
    );
    let (code, e) = json(
        &addr,
        "POST",
        "/api/v1/evaluations",
        &token,
        Some(&format!(r#"{{"policy_id":{policy},"trials":1}}"#)),
    );
    assert_eq!(code, 409, "one evaluation at a time: {e}");

    // Meanwhile, run it on green on the live cell: it succeeds and is stored.
    let id = start_job(
        &addr,
        &token,
        "/api/v1/executions",
        &format!(r#"{{"policy_id":{policy},"variant":"green","seed":1000}}"#),
    );
    let job = wait_job(&addr, &token, id);
    let eval = wait_evaluation(&addr, &token, eval_id);
    assert_eq!(eval["status"], "succeeded", "{eval}");
    assert_eq!(eval["done"], 2, "{eval}");
    assert_eq!(eval["report"]["results"][0]["variant"], "green", "{eval}");
    assert_eq!(eval["report"]["results"][0]["trials"], 2, "{eval}");
    assert!(
        eval["report"]["provenance"]["policy_sha256"].is_string(),
        "{eval}"
    );
    // Cancelled before its next trial.
    let (code, e) = json(
        &addr,
        "POST",
        "/api/v1/evaluations",
        &token,
        Some(&format!(
            r#"{{"policy_id":{policy},"variants":["orange"],"trials":20}}"#
        )),
    );
    assert_eq!(code, 202, "{e}");
    let cancel_id = e["id"].as_i64().expect("id");
    let (code, e) = json(
        &addr,
        "POST",
        &format!("/api/v1/evaluations/{cancel_id}/cancel"),
        &token,
        Some("{}"),
    );
    assert_eq!(code, 200, "{e}");
    let cancelled = wait_evaluation(&addr, &token, cancel_id);
    assert_eq!(cancelled["status"], "cancelled", "{cancelled}");
    assert!(
        cancelled["failure"]
            .as_str()
            .unwrap_or("")
            .contains("of 20 trials"),
        "{cancelled}"
    );
    let (code, e) = json(
        &addr,
        "POST",
        &format!("/api/v1/evaluations/{cancel_id}/cancel"),
        &token,
        Some("{}"),
    );
    assert_eq!(code, 409, "{e}");
    {
        // The stream's feeder polls the catalogue every 200 ms: its last message may come a
        // little after the row says the evaluation ended.
        let t0 = Instant::now();
        let statuses = loop {
            let statuses: Vec<String> = inbox
                .lock()
                .expect("inbox")
                .iter()
                .filter(|m| m["type"] == "evaluation" && m["evaluation"]["id"] == eval_id)
                .filter_map(|m| m["evaluation"]["status"].as_str().map(str::to_string))
                .collect();
            if statuses.last().is_some_and(|s| s != "running")
                || t0.elapsed() > Duration::from_secs(10)
            {
                break statuses;
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        assert_eq!(
            (
                statuses.first().map(String::as_str),
                statuses.last().map(String::as_str)
            ),
            (Some("running"), Some("succeeded")),
            "the evaluation on the stream: {statuses:?}"
        );
    }
    assert_eq!(job["state"], "succeeded", "{job}");
    let exec = &job["result"]["execution"];
    assert_eq!(exec["status"], "succeeded", "{exec}");
    assert_eq!(exec["outcome"]["success"], true);
    // The executor's events in the job's log, in order: what the browser's timeline shows.
    let started: Vec<&str> = job["log"]
        .as_array()
        .expect("the execution's log")
        .iter()
        .filter(|e| e["type"] == "node_started")
        .filter_map(|e| e["node"].as_str())
        .collect();
    assert_eq!(
        started,
        ["p1", "p2", "p3", "p4", "p5", "p6", "p7"],
        "{}",
        job["log"]
    );
    assert_eq!(
        job["log"]
            .as_array()
            .and_then(|l| l.last())
            .map(|e| &e["type"]),
        Some(&serde_json::json!("finished"))
    );

    // The board moved 6 cm: the wrist camera finds it (the policy augmented in the studio
    // carries its reference pictures, as one taught by `studio teach` does), and the run
    // succeeds.
    let id = start_job(
        &addr,
        &token,
        "/api/v1/executions",
        &format!(
            r#"{{"policy_id":{policy},"variant":"green","seed":1000,"fixture_shift":[0.0,0.06,0.0]}}"#
        ),
    );
    let job = wait_job(&addr, &token, id);
    assert_eq!(job["state"], "succeeded", "{job}");
    let aligned = &job["result"]["execution"]["outcome"]["aligned"];
    let shift = aligned["shift_mm"].as_f64().expect("what the camera found");
    assert!((shift - 60.0).abs() < 3.0, "the camera found {aligned}");

    // The board moved 15 cm, past the 150 mm the alignment accepts: the run fails at once and
    // asks for a correction on the stream.
    let id = start_job(
        &addr,
        &token,
        "/api/v1/executions",
        &format!(
            r#"{{"policy_id":{policy},"variant":"green","seed":1000,"fixture_shift":[0.15,0.0,0.0]}}"#
        ),
    );
    let job = wait_job(&addr, &token, id);
    assert_eq!(job["state"], "failed", "{job}");
    assert_eq!(
        job["result"]["correction_request"]["request"]["observed"]["kind"], "alignment_failed",
        "{job}"
    );
    std::thread::sleep(Duration::from_millis(300));
    {
        let inbox = inbox.lock().expect("inbox");
        let request = inbox
            .iter()
            .find(|m| m["type"] == "correction_request")
            .unwrap_or_else(|| panic!("no correction request on the stream"));
        let r = &request["request"];
        assert!(
            r["expected"].is_string() && r["observed"].is_string() && r["node"].is_string(),
            "{request}"
        );
        assert!(
            r["message"].as_str().unwrap_or("").contains("expected"),
            "{request}"
        );
        // Events are numbered without gaps; telemetry came at no more than 60 Hz.
        let seqs: Vec<u64> = inbox.iter().filter_map(|m| m["seq"].as_u64()).collect();
        assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "{seqs:?}");
        let telemetry = inbox.iter().filter(|m| m["type"] == "telemetry").count();
        let secs = t_stream.elapsed().as_secs_f64();
        assert!(telemetry > 0, "telemetry flows");
        assert!(
            telemetry as f64 <= 60.0 * secs + 60.0,
            "{telemetry} telemetry messages in {secs:.1} s"
        );
        assert!(inbox.iter().all(|m| m["v"] == 1), "versioned");
    }

    // The technician records a correction from the failed state, where the robot holds.
    let (_, corrections) = json(&addr, "GET", "/api/v1/corrections", &token, None);
    let correction = corrections[0]["id"].as_i64().expect("a correction request");
    let record = format!("/api/v1/corrections/{correction}/recording");
    // Moved away first (a 2 cm/s jog upwards, the dead-man ends it): refused, nothing stored.
    let (code, g) = json(
        &addr,
        "POST",
        "/api/v1/cell/guide",
        &token,
        Some(r#"{"linear_m_s":[0,0,0.02]}"#),
    );
    assert_eq!(code, 202, "{g}");
    let guiding = g["id"].as_u64().expect("a guiding job");
    std::thread::sleep(Duration::from_millis(600));
    let (code, e) = json(&addr, "POST", &record, &token, Some("{}"));
    assert_eq!(code, 409, "{e}");
    let (code, e) = json(
        &addr,
        "POST",
        "/api/v1/cell/guide",
        &token,
        Some(r#"{"stop":true}"#),
    );
    assert_eq!(code, 200, "{e}");
    wait_job(&addr, &token, guiding);
    let (_, recs) = json(&addr, "GET", "/api/v1/recordings", &token, None);
    let recordings_before = count(&recs);
    let (code, e) = json(&addr, "POST", &record, &token, Some("{}"));
    assert_eq!(code, 409, "still away: {e}");
    assert!(
        e["error"]
            .as_str()
            .unwrap_or("")
            .contains("no longer where"),
        "{e}"
    );
    // Back by a pose target to where it stopped.
    let r = &corrections[0]["request"];
    let q: Vec<f64> = serde_json::from_value(r["quaternion_xyzw"].clone()).expect("quaternion");
    let (roll, pitch, yaw) = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[3], q[0], q[1], q[2],
    ))
    .euler_angles();
    let back = serde_json::json!({ "pose": {
        "position_m": r["position_m"],
        "rpy_deg": [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
    }});
    let go_back = || {
        let (code, g) = json(
            &addr,
            "POST",
            "/api/v1/cell/guide",
            &token,
            Some(&back.to_string()),
        );
        assert_eq!(code, 202, "{g}");
        std::thread::sleep(Duration::from_millis(800));
        json(
            &addr,
            "POST",
            "/api/v1/cell/guide",
            &token,
            Some(r#"{"stop":true}"#),
        );
        wait_job(&addr, &token, g["id"].as_u64().expect("id"));
    };
    go_back();
    let (code, job) = json(&addr, "POST", &record, &token, Some("{}"));
    assert_eq!(code, 202, "back at the failed state: {job}");
    assert_eq!(job["kind"], "correction_recording");
    let id = job["id"].as_u64().expect("a job");
    let (code, g) = json(
        &addr,
        "POST",
        "/api/v1/cell/guide",
        &token,
        Some(r#"{"linear_m_s":[0.01,0,0]}"#),
    );
    assert_eq!((code, g["id"].as_u64()), (200, Some(id)), "{g}");
    let (code, e) = json(
        &addr,
        "POST",
        "/api/v1/cell/guide",
        &token,
        Some(r#"{"stop":true}"#),
    );
    assert_eq!(code, 409, "a correction is finished, not stopped: {e}");
    std::thread::sleep(Duration::from_millis(500));
    let (code, e) = json(
        &addr,
        "POST",
        &format!("{record}/finish"),
        &token,
        Some("{}"),
    );
    assert_eq!(code, 200, "{e}");
    let job = wait_job(&addr, &token, id);
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["result"]["correction"]["status"], "recorded", "{job}");
    assert_eq!(
        job["result"]["correction"]["recording"], "correction-1",
        "{job}"
    );
    assert_eq!(job["result"]["recording"]["kind"], "correction", "{job}");
    let (_, recs) = json(&addr, "GET", "/api/v1/recordings", &token, None);
    assert_eq!(
        count(&recs),
        recordings_before + 1,
        "the refusals stored nothing"
    );

    // Accepting it for a node that did not fail: 409 with the reason, the policy unchanged.
    let accept = format!("/api/v1/corrections/{correction}/accept");
    let (code, e) = json(&addr, "POST", &accept, &token, Some(r#"{"node":"p3"}"#));
    assert_eq!(code, 409, "{e}");
    assert!(
        e["error"].as_str().unwrap_or("").contains("did not fail"),
        "{e}"
    );
    // Recorded again (back at the failed state first) and finished at once: the recording
    // replaces the first as the request's, and accepting an empty correction is refused with
    // the reason (422), nothing changed.
    go_back();
    let (code, job) = json(&addr, "POST", &record, &token, Some("{}"));
    assert_eq!(code, 202, "a recorded request can be recorded again: {job}");
    let (code, e) = json(&addr, "POST", &format!("{record}/finish"), &token, None);
    assert_eq!(code, 200, "{e}");
    let job = wait_job(&addr, &token, job["id"].as_u64().expect("a job"));
    assert_eq!(
        job["result"]["correction"]["recording"], "correction-1-2",
        "{job}"
    );
    let (code, e) = json(&addr, "POST", &accept, &token, None);
    assert_eq!(code, 422, "{e}");
    assert!(e["error"].as_str().unwrap_or("").contains("empty"), "{e}");
    let (_, policies) = json(&addr, "GET", "/api/v1/policies", &token, None);
    assert_eq!(count(&policies), 1, "no version made: {policies}");

    // A script the task does not have: 404 naming the ones it has, nothing recorded.
    let (code, e) = json(
        &addr,
        "POST",
        &record,
        &token,
        Some(r#"{"script":"wiggle"}"#),
    );
    assert_eq!(code, 404, "{e}");
    assert!(
        e["error"]
            .as_str()
            .unwrap_or("")
            .contains("known: over_the_board"),
        "{e}"
    );
    // The task's scripted correction stands in for the technician: the part lifted over the
    // board where the camera sees it and put down there. Accepted, it makes version 2 of the
    // policy, its parent version 1, the request accepted.
    let (code, job) = json(
        &addr,
        "POST",
        &record,
        &token,
        Some(r#"{"script":"over_the_board"}"#),
    );
    assert_eq!(code, 202, "{job}");
    let job = wait_job(&addr, &token, job["id"].as_u64().expect("a job"));
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(
        job["result"]["correction"]["recording"], "correction-1-3",
        "{job}"
    );
    let (code, accepted) = json(&addr, "POST", &accept, &token, Some("{}"));
    assert_eq!(code, 201, "{accepted}");
    assert_eq!(accepted["kind"], "replace", "{accepted}");
    assert_eq!(accepted["node"], "p1", "{accepted}");
    assert_eq!(accepted["policy"]["version"], 2, "{accepted}");
    assert_eq!(accepted["policy"]["parent_id"], policy, "{accepted}");
    assert_eq!(accepted["correction"]["status"], "accepted", "{accepted}");
    assert_eq!(
        accepted["correction"]["policy_id"], accepted["policy"]["id"],
        "{accepted}"
    );
    let corrected = accepted["policy"]["id"].as_i64().expect("an id");
    let (code, e) = json(&addr, "POST", &accept, &token, None);
    assert_eq!(code, 409, "accepted already: {e}");
    let (_, diff) = json(
        &addr,
        "GET",
        &format!("/api/v1/policies/{policy}/diff/{corrected}"),
        &token,
        None,
    );
    let changed = diff["nodes_changed"]["p1"].to_string();
    assert!(
        changed.contains("params") && changed.contains("corrected_by"),
        "{diff}"
    );
    let (_, v2) = json(
        &addr,
        "GET",
        &format!("/api/v1/policies/{corrected}"),
        &token,
        None,
    );
    assert_eq!(
        v2["nodes"][0]["corrected_by"]["request"], correction,
        "{}",
        v2["nodes"][0]["corrected_by"]
    );
    assert_eq!(
        v2["nodes"][0]["corrected_by"]["recording"],
        "correction-1-3"
    );

    // The new version succeeds on the trial that failed.
    let shifted = |policy: i64| {
        format!(
            r#"{{"policy_id":{policy},"variant":"green","seed":1000,"fixture_shift":[0.15,0.0,0.0]}}"#
        )
    };
    let id = start_job(&addr, &token, "/api/v1/executions", &shifted(corrected));
    let job = wait_job(&addr, &token, id);
    assert_eq!(job["state"], "succeeded", "{job}");

    // Version 1 fails there again; correcting that run is refused: version 1 is superseded.
    let id = start_job(&addr, &token, "/api/v1/executions", &shifted(policy));
    let job = wait_job(&addr, &token, id);
    assert_eq!(job["state"], "failed", "{job}");
    let second = job["result"]["correction_request"]["id"]
        .as_i64()
        .expect("a second request");
    let (code, job) = json(
        &addr,
        "POST",
        &format!("/api/v1/corrections/{second}/recording"),
        &token,
        Some(r#"{"script":"over_the_board"}"#),
    );
    assert_eq!(code, 202, "{job}");
    wait_job(&addr, &token, job["id"].as_u64().expect("a job"));
    let (code, e) = json(
        &addr,
        "POST",
        &format!("/api/v1/corrections/{second}/accept"),
        &token,
        None,
    );
    assert_eq!(code, 409, "{e}");
    assert!(
        e["error"]
            .as_str()
            .unwrap_or("")
            .contains("superseded by v2"),
        "{e}"
    );
    let (_, policies) = json(&addr, "GET", "/api/v1/policies", &token, None);
    assert_eq!(count(&policies), 2, "the policy unchanged: {policies}");

    // Who holds control reaches every client.
    let (code, granted) = json(
        &addr,
        "POST",
        "/api/v1/control",
        &token,
        Some(r#"{"client":"e2e bench"}"#),
    );
    assert_eq!(code, 200, "{granted}");
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        inbox
            .lock()
            .expect("inbox")
            .iter()
            .any(|m| m["type"] == "control" && m["holder"] == "e2e bench"),
        "a control message on the stream"
    );

    // Restart: everything above is in the catalogue.
    terminate(&mut child);
    let (mut child, addr, token, _) = serve_with(
        dir.path(),
        &dir.path().join("serve2.log"),
        &["--speed", "8"],
    );
    let (_, recs) = json(&addr, "GET", "/api/v1/recordings", &token, None);
    let names: Vec<(&str, &str)> = recs
        .as_array()
        .expect("a list")
        .iter()
        .map(|r| {
            (
                r["name"].as_str().unwrap_or(""),
                r["status"].as_str().unwrap_or(""),
            )
        })
        .collect();
    assert_eq!(
        names,
        vec![
            ("d1", "complete"),
            ("execution-1", "complete"),
            ("execution-2", "complete"),
            ("execution-3", "complete"),
            ("correction-1", "complete"),
            ("correction-1-2", "complete"),
            ("correction-1-3", "complete"),
            ("execution-4", "complete"),
            ("execution-5", "complete"),
            ("correction-2", "complete"),
        ]
    );
    let (_, demos) = json(&addr, "GET", "/api/v1/demonstrations", &token, None);
    assert_eq!(count(&demos), 1);
    let (_, seg) = json(&addr, "GET", &seg_path, &token, None);
    assert_eq!(
        (seg["latest"].as_i64(), seg["approved"].as_bool()),
        (Some(3), Some(true))
    );
    let (_, policies) = json(&addr, "GET", "/api/v1/policies", &token, None);
    assert_eq!(count(&policies), 2);
    let (code, graph) = json(
        &addr,
        "GET",
        &format!("/api/v1/policies/{policy}"),
        &token,
        None,
    );
    assert_eq!(code, 200);
    assert_eq!(
        count(&graph["nodes"]),
        7,
        "the augmented policy's seven primitives"
    );
    let (_, execs) = json(&addr, "GET", "/api/v1/executions", &token, None);
    let states: Vec<&str> = execs
        .as_array()
        .expect("a list")
        .iter()
        .map(|e| e["status"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(
        states,
        vec!["succeeded", "succeeded", "failed", "succeeded", "failed"]
    );
    let (_, corrections) = json(&addr, "GET", "/api/v1/corrections", &token, None);
    assert_eq!(count(&corrections), 2);
    assert_eq!(corrections[0]["execution_id"], 3);
    assert_eq!(corrections[0]["status"], "accepted");
    assert_eq!(corrections[0]["recording"], "correction-1-3");
    assert_eq!(corrections[1]["status"], "recorded");
    let (_, evals) = json(&addr, "GET", "/api/v1/evaluations", &token, None);
    let states: Vec<&str> = evals
        .as_array()
        .expect("a list")
        .iter()
        .map(|e| e["status"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(states, vec!["succeeded", "cancelled"]);
    assert_eq!(evals[0]["report"]["results"][0]["trials"], 2);
    terminate(&mut child);
}

//! `studio serve` as a service manager runs it: it prints the URL with its token, answers on
//! the address it names, refuses a second start on a taken address and a recordings path that
//! is a file (naming each), and on SIGTERM stops cleanly — the robot held, a running recording
//! closed with its footer.

use std::time::Duration;

mod common;

use common::*;

#[test]
fn serve_refuses_a_taken_address_and_stops_cleanly_on_sigterm() {
    let dir = tempfile::tempdir().expect("temp dir");
    let recordings = dir.path().join("recordings");
    let log = dir.path().join("serve.log");
    let (mut child, addr, token, _) = serve(dir.path(), &log);

    let (code, body) = http(&addr, "GET", "/api/v1/health", &token, None);
    assert_eq!((code, body.as_str()), (200, "ok"));
    let (code, _) = http(&addr, "GET", "/api/v1/health", "wrong", None);
    assert_eq!(code, 401);

    // A second server on the same address says which address is taken.
    let other = tempfile::tempdir().expect("temp dir");
    let out = studio()
        .args(["serve", "--addr", &addr, "--data-dir"])
        .arg(other.path())
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains(&addr) && err.contains("--addr"), "{err}");
    // A second server on the same data folder is refused before it binds.
    let out = studio()
        .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
        .arg(dir.path())
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("--data-dir") && err.contains("in use"),
        "{err}"
    );

    // A recording runs when SIGTERM comes: the file is closed with its footer.
    start_recording(&addr, &token, "t1");
    std::thread::sleep(Duration::from_millis(1500));
    let pid = libc::pid_t::try_from(child.id()).expect("a pid");
    // SAFETY: kill takes a pid and a signal number; the child is ours and still running.
    let sent = unsafe { libc::kill(pid, libc::SIGTERM) };
    assert_eq!(sent, 0, "SIGTERM sent");
    let status = wait_exit(&mut child, Duration::from_secs(15));
    assert!(status.success(), "SIGTERM is a clean stop: {status:?}");
    let file = recordings.join("t1.mcap");
    let bytes = std::fs::read(&file).expect("the recording exists");
    assert!(
        bytes.ends_with(b"\x89MCAP0\r\n"),
        "the recording ends with MCAP's closing magic (its footer was written)"
    );
    let readout = studio_server::recording::read_recording(&file).expect("reads back");
    assert!(
        readout.demonstration.len() > 1000,
        "{} samples",
        readout.demonstration.len()
    );
    // And the catalogue lists it complete, with what the file holds.
    let (data, recovered) = studio_server::store::DataDir::open(dir.path()).expect("opens");
    assert!(recovered.interrupted.is_empty() && recovered.adopted.is_empty());
    let t1 = data.catalogue().recording("t1").expect("listed");
    assert_eq!(t1.status, studio_server::store::RecordingStatus::Complete);
    assert_eq!(t1.samples, Some(readout.demonstration.len() as u64));
    // Its log, written to a file, has no colour codes, and says what the loop was granted.
    let log = std::fs::read_to_string(&log).expect("the log");
    assert!(log.contains("real-time measures"), "{log}");
    assert!(!log.contains('\u{1b}'), "colour codes in a log file: {log}");
}

#[test]
fn serve_refuses_a_data_folder_that_is_a_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = dir.path().join("not-a-folder");
    std::fs::write(&file, "x").expect("writable");
    let out = studio()
        .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
        .arg(&file)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("--data-dir") && err.contains("not-a-folder") && err.contains("is a file"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(&file).expect("readable"),
        "x",
        "left as it was"
    );
}

#[test]
fn a_recording_killed_with_sigkill_reads_back_to_its_last_flush_and_is_listed_interrupted() {
    let dir = tempfile::tempdir().expect("temp dir");
    let recordings = dir.path().join("recordings");
    let (mut child, addr, token, _) = serve(dir.path(), &dir.path().join("serve.log"));
    // One finished recording, then one running when the server is killed.
    start_recording(&addr, &token, "done");
    std::thread::sleep(Duration::from_millis(300));
    let (code, body) = http(&addr, "POST", "/api/v1/recordings/stop", &token, None);
    assert_eq!(code, 200, "{body}");
    let t0 = sim_time(&addr, &token);
    start_recording(&addr, &token, "k");
    std::thread::sleep(Duration::from_millis(2500));
    let t1 = sim_time(&addr, &token);
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    let file = recordings.join("k.mcap");
    let bytes = std::fs::read(&file).expect("the recording exists");
    assert!(
        bytes.ends_with(b"\x89MCAP0\r\n"),
        "a killed recording still ends as an MCAP file ends"
    );
    let r = studio_server::recording::read_recording(&file).expect("reads back");
    // Flushed every second: of the cell time it ran, at most the last second is lost (the
    // 0.1 s beside it: the status reads before and after).
    let kept_secs = r.demonstration.len() as f64 / 1000.0;
    assert!(
        kept_secs >= (t1 - t0) - 1.1,
        "kept {kept_secs:.2} s of {:.2} s",
        t1 - t0
    );
    assert!(
        r.truncated
            .as_deref()
            .is_some_and(|t| t.contains("interrupted")),
        "{:?}",
        r.truncated
    );

    // The next start finds the catalogue consistent: it says what it mended, lists the killed
    // recording interrupted with what its file reads back to, the finished one as it was.
    let (mut child, addr, token, before) = serve(dir.path(), &dir.path().join("serve2.log"));
    assert!(
        before
            .iter()
            .any(|l| l.contains("'k'") && l.contains("interrupted")),
        "{before:?}"
    );
    let (code, list) = http(&addr, "GET", "/api/v1/recordings", &token, None);
    assert_eq!(code, 200, "{list}");
    let list: serde_json::Value = serde_json::from_str(&list).expect("JSON");
    let rows = list.as_array().expect("a list");
    assert_eq!(rows.len(), 2, "{list}");
    assert_eq!(
        (rows[0]["name"].as_str(), rows[0]["status"].as_str()),
        (Some("done"), Some("complete"))
    );
    assert_eq!(
        (rows[1]["name"].as_str(), rows[1]["status"].as_str()),
        (Some("k"), Some("interrupted"))
    );
    assert_eq!(
        rows[1]["samples"].as_u64(),
        Some(r.demonstration.len() as u64),
        "{list}"
    );
    // Its name stays taken: a new recording cannot replace what was kept.
    let (code, body) = http(
        &addr,
        "POST",
        "/api/v1/recordings",
        &token,
        Some(r#"{"name":"k"}"#),
    );
    assert_eq!(code, 409, "{body}");
    let pid = libc::pid_t::try_from(child.id()).expect("a pid");
    // SAFETY: kill takes a pid and a signal number; the child is ours and still running.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    assert!(wait_exit(&mut child, Duration::from_secs(15)).success());
}

/// The cell's clock, s.
fn sim_time(addr: &str, token: &str) -> f64 {
    let (code, body) = http(addr, "GET", "/api/v1/status", token, None);
    assert_eq!(code, 200, "{body}");
    let v: serde_json::Value = serde_json::from_str(&body).expect("JSON");
    v["time_secs"].as_f64().expect("time_secs")
}

//! `studio serve` as a service manager runs it: it prints the URL with its token, answers on
//! the address it names, refuses a second start on a taken address and a recordings path that
//! is a file (naming each), and on SIGTERM stops cleanly — the robot held, a running recording
//! closed with its footer.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn studio() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_studio"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .env("RUST_BACKTRACE", "0");
    c
}

/// One HTTP/1.1 request over a fresh connection; (status, body).
fn http(addr: &str, method: &str, path: &str, token: &str, body: Option<&str>) -> (u16, String) {
    let mut s = TcpStream::connect(addr).expect("connects");
    s.set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    let body = body.unwrap_or("");
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {token}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .expect("writes");
    let mut out = String::new();
    s.read_to_string(&mut out).expect("reads");
    let status = out
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = out
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, body)
}

/// Starts a recording named `name` over HTTP.
fn start_recording(addr: &str, token: &str, name: &str) {
    let body = format!(r#"{{"name":"{name}"}}"#);
    let (code, answer) = http(addr, "POST", "/api/v1/recordings", token, Some(&body));
    assert_eq!(code, 200, "{answer}");
}

/// Starts `studio serve` on the data folder `data` and reads the address and token from the
/// line it prints; returns the lines before it too (what the start found).
fn serve(data: &std::path::Path, log: &std::path::Path) -> (Child, String, String, Vec<String>) {
    let mut child = studio()
        .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
        .arg(data)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(log).expect("log file"))
        .spawn()
        .expect("studio serve starts");
    let mut lines = BufReader::new(child.stdout.take().expect("stdout"));
    let mut before = Vec::new();
    let mut line = String::new();
    loop {
        line.clear();
        let n = lines.read_line(&mut line).expect("reads stdout");
        assert!(
            n > 0,
            "studio serve exited before printing its URL: {before:?}"
        );
        if line.contains("http://") {
            break;
        }
        before.push(line.trim_end().to_string());
    }
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();
    let rest = url.trim_start_matches("http://");
    let (addr, query) = rest
        .split_once("/?token=")
        .expect("the URL carries the token");
    // Keep reading stdout so that the server never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines.lines() {});
    (child, addr.to_string(), query.to_string(), before)
}

fn wait_exit(child: &mut Child, within: Duration) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().expect("waits") {
            return s;
        }
        if t0.elapsed() > within {
            let _ = child.kill();
            panic!("studio serve did not stop within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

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

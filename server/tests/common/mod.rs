//! What the tests of the `studio` binary share: starting it, plain HTTP/1.1 over loopback.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub fn studio() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_studio"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .env("RUST_BACKTRACE", "0");
    c
}

/// Teaches `task` from its scripted demonstration into `out` (a policy JSON file).
pub fn teach(task: &str, out: &std::path::Path) {
    let taught = studio()
        .args(["teach", "--task", task, "--out"])
        .arg(out)
        .output()
        .expect("studio runs");
    assert!(
        taught.status.success(),
        "{}",
        String::from_utf8_lossy(&taught.stderr)
    );
}

/// One HTTP/1.1 request over a fresh connection; (status, body).
pub fn http(
    addr: &str,
    method: &str,
    path: &str,
    token: &str,
    body: Option<&str>,
) -> (u16, String) {
    let mut s = TcpStream::connect(addr).expect("connects");
    s.set_read_timeout(Some(Duration::from_secs(60)))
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
pub fn start_recording(addr: &str, token: &str, name: &str) {
    let body = format!(r#"{{"name":"{name}"}}"#);
    let (code, answer) = http(addr, "POST", "/api/v1/recordings", token, Some(&body));
    assert_eq!(code, 200, "{answer}");
}

/// Starts `studio serve` on the data folder `data` and reads the address and token from the
/// line it prints; returns the lines before it too (what the start found).
pub fn serve(
    data: &std::path::Path,
    log: &std::path::Path,
) -> (Server, String, String, Vec<String>) {
    serve_with(data, log, &[])
}

/// [`serve`] with more arguments (`--speed 8`).
pub fn serve_with(
    data: &std::path::Path,
    log: &std::path::Path,
    extra: &[&str],
) -> (Server, String, String, Vec<String>) {
    let child = studio()
        .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
        .arg(data)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(log).expect("log file"))
        .spawn()
        .expect("studio serve starts");
    let mut child = Server(child);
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

pub fn wait_exit(child: &mut Child, within: Duration) -> std::process::ExitStatus {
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

/// A running `studio serve` that is killed when dropped (a failing test never leaves one
/// running).
#[derive(Debug)]
pub struct Server(pub Child);

impl Drop for Server {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

impl std::ops::Deref for Server {
    type Target = Child;
    fn deref(&self) -> &Child {
        &self.0
    }
}

impl std::ops::DerefMut for Server {
    fn deref_mut(&mut self) -> &mut Child {
        &mut self.0
    }
}

/// Sends SIGTERM to `child` and waits for a clean exit.
pub fn terminate(child: &mut Child) {
    let pid = libc::pid_t::try_from(child.id()).expect("a pid");
    // SAFETY: kill takes a pid and a signal number; the child is ours and still running.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0, "SIGTERM sent");
    let status = wait_exit(child, Duration::from_secs(20));
    assert!(status.success(), "SIGTERM is a clean stop: {status:?}");
}

/// `http` with the body parsed as JSON.
pub fn json(
    addr: &str,
    method: &str,
    path: &str,
    token: &str,
    body: Option<&str>,
) -> (u16, serde_json::Value) {
    let (code, text) = http(addr, method, path, token, body);
    (
        code,
        serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text)),
    )
}

//! `studio bench stream`: what WebSocket viewers cost the robot. One live cell, paced to the
//! wall clock with the studio's real-time measures, served on loopback; first `secs` with no
//! viewer, then `secs` with `clients` viewers reading `/api/v1/stream` — measured side by
//! side in one run: the loop's overruns in each phase, the latency from a cell event (a
//! gripper command sent every 100 ms, each with its own value) to its arrival at each client,
//! the telemetry rate a client gets, and the server's resident memory through the viewed
//! phase.

use std::collections::HashMap;
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use robot_bridge::{Command, Pacing};
use serde::Serialize;

use crate::http::{Access, AppState, router, start_cell_paced};
use crate::paths;
use crate::store::DataDir;
use crate::studio::Studio;

/// One phase.
#[derive(Debug, Clone, Serialize)]
pub struct StreamPhase {
    pub clients: usize,
    pub secs: f64,
    pub ticks: u64,
    pub overruns: u64,
    /// Gripper events sent.
    pub events_sent: usize,
}

/// The benchmark's result.
#[derive(Debug, Clone, Serialize)]
pub struct StreamBench {
    pub idle: StreamPhase,
    pub viewed: StreamPhase,
    /// Overruns with viewers minus overruns without, in equal time.
    pub extra_overruns: i64,
    /// Event → client latency over every client and event, ms.
    pub latency_p50_ms: f64,
    pub latency_p99_ms: f64,
    pub latency_max_ms: f64,
    /// Events that reached every client / events sent × clients.
    pub delivered_share: f64,
    /// Telemetry messages per second a client got (mean over clients).
    pub telemetry_hz: f64,
    /// The server's resident memory at the start, middle and end of the viewed phase, KiB.
    pub rss_kib: [u64; 3],
}

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The command value of event `k` (unique per event, in the gripper's range).
fn g_of(k: usize) -> f64 {
    0.2 + 0.6 * ((k % 600) as f64 / 600.0)
}

/// Runs the benchmark.
pub fn stream(clients: usize, secs: f64) -> anyhow::Result<StreamBench> {
    let data = tempfile::tempdir()?;
    let rt = tokio::runtime::Runtime::new()?;
    let cell = start_cell_paced(&paths::scene("cell.xml"), Pacing::RealTime)?;
    let (dir, _) = DataDir::open(data.path())?;
    let studio = Arc::new(Studio::new(
        Arc::clone(&cell),
        Arc::new(dir),
        &paths::tasks_dir(),
    ));
    let listener = rt.block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))?;
    let addr = listener.local_addr()?;
    let access = Arc::new(Access::random(addr));
    let token = access
        .url(addr)
        .split("token=")
        .nth(1)
        .unwrap_or("")
        .to_string();
    let state = AppState::new(studio, access);
    let app = router(state.clone());
    rt.spawn(async move {
        let _ = axum::serve(listener, app).await;
    });
    rt.block_on(async { state.start_stream() });
    std::thread::sleep(Duration::from_millis(500));

    // The sends: (g, when) for every event, shared with the clients.
    let sends: Arc<Mutex<HashMap<u64, Instant>>> = Arc::default();
    let key = |g: f64| (g * 1e6).round() as u64;
    let mut k = 0usize;
    let phase = |n_clients: usize, k: &mut usize| -> anyhow::Result<StreamPhase> {
        let before = cell.loop_status().report;
        let t0 = Instant::now();
        let mut sent = 0;
        while t0.elapsed().as_secs_f64() < secs {
            let g = g_of(*k);
            *k += 1;
            sends
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert(key(g), Instant::now());
            cell.send(Command::Gripper { g })?;
            sent += 1;
            std::thread::sleep(Duration::from_millis(100));
        }
        let after = cell.loop_status().report;
        Ok(StreamPhase {
            clients: n_clients,
            secs: t0.elapsed().as_secs_f64(),
            ticks: after.ticks - before.ticks,
            overruns: after.overruns - before.overruns,
            events_sent: sent,
        })
    };
    let idle = phase(0, &mut k)?;

    // The viewers.
    let stop = Arc::new(AtomicBool::new(false));
    let mut readers = Vec::new();
    for _ in 0..clients {
        let mut req = tungstenite::client::IntoClientRequest::into_client_request(format!(
            "ws://{addr}/api/v1/stream"
        ))?;
        req.headers_mut()
            .insert("Authorization", format!("Bearer {token}").parse()?);
        let tcp = TcpStream::connect(addr)?;
        tcp.set_read_timeout(Some(Duration::from_millis(200)))?;
        let (mut ws, _) = tungstenite::client::client(req, tcp)
            .map_err(|e| anyhow::anyhow!("a viewer could not connect: {e}"))?;
        let (stop, sends) = (Arc::clone(&stop), Arc::clone(&sends));
        readers.push(std::thread::spawn(move || {
            let mut latencies = Vec::new();
            let mut telemetry = 0usize;
            let t0 = Instant::now();
            while !stop.load(Ordering::Relaxed) {
                match ws.read() {
                    Ok(tungstenite::Message::Text(t)) => {
                        let arrived = Instant::now();
                        let Ok(v) = serde_json::from_str::<serde_json::Value>(&t) else {
                            continue;
                        };
                        if v["type"] == "telemetry" {
                            telemetry += 1;
                        } else if v["type"] == "event"
                            && let Some(g) = v["event"]["kind"]["g"].as_f64()
                            && let Some(sent) = sends
                                .lock()
                                .unwrap_or_else(|p| p.into_inner())
                                .get(&((g * 1e6).round() as u64))
                        {
                            latencies.push(arrived.duration_since(*sent).as_secs_f64() * 1e3);
                        }
                    }
                    Ok(_) => {}
                    Err(tungstenite::Error::Io(e))
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) => {}
                    Err(_) => break,
                }
            }
            (latencies, telemetry as f64 / t0.elapsed().as_secs_f64())
        }));
    }
    std::thread::sleep(Duration::from_millis(500));
    let first_viewed = k;
    let rss0 = rss_kib();
    let mid = Arc::new(Mutex::new(0u64));
    let mid_probe = {
        let (mid, stop) = (Arc::clone(&mid), Arc::clone(&stop));
        std::thread::spawn(move || {
            let t0 = Instant::now();
            while !stop.load(Ordering::Relaxed) && t0.elapsed().as_secs_f64() < secs / 2.0 {
                std::thread::sleep(Duration::from_millis(50));
            }
            *mid.lock().unwrap_or_else(|p| p.into_inner()) = rss_kib();
        })
    };
    let viewed = phase(clients, &mut k)?;
    let rss2 = rss_kib();
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, Ordering::Relaxed);
    let _ = mid_probe.join();
    let mut all = Vec::new();
    let mut hz = Vec::new();
    for r in readers {
        if let Ok((l, h)) = r.join() {
            all.extend(l);
            hz.push(h);
        }
    }
    cell.shutdown();
    all.sort_by(f64::total_cmp);
    let viewed_events = k - first_viewed;
    Ok(StreamBench {
        extra_overruns: viewed.overruns as i64 - idle.overruns as i64,
        idle,
        viewed,
        latency_p50_ms: percentile(&all, 0.5),
        latency_p99_ms: percentile(&all, 0.99),
        latency_max_ms: all.last().copied().unwrap_or(f64::NAN),
        delivered_share: all.len() as f64 / (viewed_events.max(1) * clients.max(1)) as f64,
        telemetry_hz: hz.iter().sum::<f64>() / hz.len().max(1) as f64,
        rss_kib: [rss0, *mid.lock().unwrap_or_else(|p| p.into_inner()), rss2],
    })
}

//! `studio bench stream`: what WebSocket viewers cost the robot. One live cell, paced to the
//! wall clock with the studio's real-time measures, served on loopback, measured side by side
//! in one run: `secs` with no viewer and `secs` with `clients` viewers reading
//! `/api/v1/stream`, interleaved in windows of [`WINDOW_SECS`] (none, viewed, none, viewed, …)
//! so that the machine's own slow drifts — another tenant on the host, a timer — fall on both
//! conditions alike. The viewers connect at the start of each viewed window and leave at its
//! end. Reported: the loop's overruns per window in each condition and a permutation test of
//! their difference, the latency from a cell event (a gripper command sent every 100 ms, each
//! with its own value) to its arrival at each client, the telemetry rate a client gets, and
//! the server's resident memory after each viewed window.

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

/// One window's length, s.
pub const WINDOW_SECS: f64 = 5.0;

/// One condition, summed over its windows.
#[derive(Debug, Clone, Serialize)]
pub struct StreamPhase {
    pub clients: usize,
    pub secs: f64,
    pub ticks: u64,
    pub overruns: u64,
    /// Overruns in each of its windows, in the order they ran.
    pub overruns_per_window: Vec<u64>,
    /// Gripper events sent.
    pub events_sent: usize,
}

/// The benchmark's result.
#[derive(Debug, Clone, Serialize)]
pub struct StreamBench {
    pub window_secs: f64,
    pub idle: StreamPhase,
    pub viewed: StreamPhase,
    /// Overruns with viewers minus overruns without, in equal time.
    pub extra_overruns: i64,
    /// Two-sided exact permutation test of the windows' mean overruns, viewed against idle:
    /// the share of the ways to relabel the windows whose difference is at least as large as
    /// the one measured. Large (say > 0.05): the viewers' cost is not told apart from the
    /// machine's noise.
    pub overruns_p_value: f64,
    /// Event → client latency over every client and event, ms.
    pub latency_p50_ms: f64,
    pub latency_p99_ms: f64,
    pub latency_max_ms: f64,
    /// Events that reached every client / events sent × clients.
    pub delivered_share: f64,
    /// Telemetry messages per second a client got (mean over clients).
    pub telemetry_hz: f64,
    /// The server's resident memory before the first viewers connect, then after each viewed
    /// window, KiB (the viewers connect and leave every window: a leak grows it window by
    /// window).
    pub rss_kib: Vec<u64>,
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

/// Two-sided permutation test of the difference of means of `a` and `b`: exact over every
/// relabelling when there are at most 2^20 of them, else over 2^20 seeded random ones.
pub fn permutation_p_value(a: &[u64], b: &[u64]) -> f64 {
    let all: Vec<f64> = a.iter().chain(b).map(|&x| x as f64).collect();
    let (n, na) = (all.len(), a.len());
    if na == 0 || na == n {
        return 1.0;
    }
    let total: f64 = all.iter().sum();
    let diff = |sum_a: f64| (sum_a / na as f64 - (total - sum_a) / (n - na) as f64).abs();
    let observed = diff(a.iter().map(|&x| x as f64).sum()) - 1e-9;
    let (mut hits, mut tries) = (0u64, 0u64);
    if n <= 20 {
        for mask in 0u32..(1 << n) {
            if mask.count_ones() as usize != na {
                continue;
            }
            let sum_a: f64 = (0..n).filter(|i| mask >> i & 1 == 1).map(|i| all[i]).sum();
            tries += 1;
            hits += u64::from(diff(sum_a) >= observed);
        }
    } else {
        use rand::SeedableRng;
        use rand::seq::SliceRandom;
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let mut idx: Vec<usize> = (0..n).collect();
        for _ in 0..(1 << 20) {
            idx.shuffle(&mut rng);
            let sum_a: f64 = idx[..na].iter().map(|&i| all[i]).sum();
            tries += 1;
            hits += u64::from(diff(sum_a) >= observed);
        }
    }
    hits as f64 / tries.max(1) as f64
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
    // One window: gripper events every 100 ms for `window` s; the loop's ticks and overruns.
    let window = |window_secs: f64, k: &mut usize| -> anyhow::Result<(u64, u64, f64, usize)> {
        let before = cell.loop_status().report;
        let t0 = Instant::now();
        let mut sent = 0;
        while t0.elapsed().as_secs_f64() < window_secs {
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
        Ok((
            after.ticks - before.ticks,
            after.overruns - before.overruns,
            t0.elapsed().as_secs_f64(),
            sent,
        ))
    };
    let n_windows = (secs / WINDOW_SECS).ceil().max(1.0) as usize;
    let window_secs = secs / n_windows as f64;
    let empty = |clients| StreamPhase {
        clients,
        secs: 0.0,
        ticks: 0,
        overruns: 0,
        overruns_per_window: Vec::new(),
        events_sent: 0,
    };
    let (mut idle, mut viewed) = (empty(0), empty(clients));
    let add = |p: &mut StreamPhase, (ticks, overruns, secs, sent): (u64, u64, f64, usize)| {
        p.ticks += ticks;
        p.overruns += overruns;
        p.overruns_per_window.push(overruns);
        p.secs += secs;
        p.events_sent += sent;
    };
    let mut latencies = Vec::new();
    let mut hz = Vec::new();
    let mut viewed_events = 0usize;
    let mut rss = vec![rss_kib()];
    for _ in 0..n_windows {
        add(&mut idle, window(window_secs, &mut k)?);
        let stop = Arc::new(AtomicBool::new(false));
        let readers = connect_viewers(clients, addr, &token, &stop, &sends)?;
        // Connected and reading before the window starts.
        std::thread::sleep(Duration::from_millis(300));
        let first = k;
        add(&mut viewed, window(window_secs, &mut k)?);
        viewed_events += k - first;
        // The last events reach the clients, then they leave.
        std::thread::sleep(Duration::from_millis(300));
        stop.store(true, Ordering::Relaxed);
        for r in readers {
            if let Ok((l, h)) = r.join() {
                latencies.extend(l);
                hz.push(h);
            }
        }
        rss.push(rss_kib());
    }
    cell.shutdown();
    latencies.sort_by(f64::total_cmp);
    Ok(StreamBench {
        window_secs,
        extra_overruns: viewed.overruns as i64 - idle.overruns as i64,
        overruns_p_value: permutation_p_value(
            &viewed.overruns_per_window,
            &idle.overruns_per_window,
        ),
        idle,
        viewed,
        latency_p50_ms: percentile(&latencies, 0.5),
        latency_p99_ms: percentile(&latencies, 0.99),
        latency_max_ms: latencies.last().copied().unwrap_or(f64::NAN),
        delivered_share: latencies.len() as f64 / (viewed_events.max(1) * clients.max(1)) as f64,
        telemetry_hz: hz.iter().sum::<f64>() / hz.len().max(1) as f64,
        rss_kib: rss,
    })
}

type Reader = std::thread::JoinHandle<(Vec<f64>, f64)>;

/// `clients` viewers of the stream, each on its own thread until `stop`: the latency of every
/// gripper event they see (from its send in `sends`), and the telemetry rate they got.
fn connect_viewers(
    clients: usize,
    addr: std::net::SocketAddr,
    token: &str,
    stop: &Arc<AtomicBool>,
    sends: &Arc<Mutex<HashMap<u64, Instant>>>,
) -> anyhow::Result<Vec<Reader>> {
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
        let (stop, sends) = (Arc::clone(stop), Arc::clone(sends));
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
            let _ = ws.close(None);
            (latencies, telemetry as f64 / t0.elapsed().as_secs_f64())
        }));
    }
    Ok(readers)
}

#[cfg(test)]
mod tests {
    use super::permutation_p_value;

    #[test]
    fn the_permutation_test_tells_a_shift_from_noise() {
        // The same windows relabelled: nothing to tell apart.
        assert!(permutation_p_value(&[3, 5, 4, 6], &[5, 3, 6, 4]) > 0.9);
        // Every viewed window above every idle one: 1 of C(12, 6) = 924 splits is as extreme
        // on each side.
        let p = permutation_p_value(&[20, 22, 21, 25, 23, 24], &[1, 3, 2, 0, 4, 2]);
        assert!((p - 2.0 / 924.0).abs() < 1e-12, "{p}");
        // Many windows: the sampled test agrees.
        let a: Vec<u64> = (0..30).map(|i| 10 + i % 3).collect();
        let b: Vec<u64> = (0..30).map(|i| i % 3).collect();
        assert!(permutation_p_value(&a, &b) < 1e-3);
    }
}

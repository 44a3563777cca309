//! The live cell behind the server: the 1 kHz loop on its own thread, and a monitor thread
//! that drains its telemetry (latest state, recent events, the recording in progress).
//!
//! HTTP handlers never touch the tick: commands go in through the lock-free queue, state
//! comes out through the bounded ring. The locks here are on the monitor's side only.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use robot_bridge::{
    CellConfig, CellEvent, CellHandle, Command, LoopConfig, LoopReport, Pacing, Sample, SimCell,
};
use serde::Serialize;

use crate::recording::{Recorder, RecorderOptions, RecordingError};

/// Events kept for the UI.
const RECENT_EVENTS: usize = 500;

/// What the monitor shares with HTTP handlers.
#[derive(Debug, Default)]
struct Shared {
    latest: Option<Sample>,
    events: VecDeque<(u64, CellEvent)>,
    next_event_id: u64,
    recording: Option<Recorder>,
    recording_error: Option<String>,
}

/// How the loop is doing.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LoopStatus {
    pub running: bool,
    #[serde(flatten)]
    pub report: LoopReport,
    pub telemetry_pushed: u64,
    /// Samples the monitor did not read in time (dropped, oldest first).
    pub telemetry_dropped: u64,
}

/// A recording that was stopped.
#[derive(Debug, Clone, Serialize)]
pub struct FinishedRecording {
    pub path: PathBuf,
    pub samples: u64,
    pub events: u64,
}

/// The running cell.
#[derive(Debug)]
pub struct CellService {
    handle: Mutex<CellHandle>,
    shared: Arc<Mutex<Shared>>,
    stop_monitor: Arc<AtomicBool>,
    monitor: Mutex<Option<JoinHandle<()>>>,
    scene: PathBuf,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while holding the lock leaves plain data behind; keep serving it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl CellService {
    /// Builds the cell (errors name the scene or parameter) and starts its loop.
    pub fn start(config: CellConfig, pacing: Pacing) -> robot_bridge::Result<Self> {
        let scene = config.scene.clone();
        let cell = SimCell::new(config)?;
        let events = cell.events();
        let cfg = LoopConfig {
            pacing,
            ..LoopConfig::default()
        };
        let handle = CellHandle::spawn(cell, None, cfg, 8192)?;
        let telemetry = Arc::clone(&handle.telemetry);
        let shared = Arc::new(Mutex::new(Shared::default()));
        let stop_monitor = Arc::new(AtomicBool::new(false));
        let (sh, stop) = (Arc::clone(&shared), Arc::clone(&stop_monitor));
        let monitor = std::thread::Builder::new()
            .name("cell-monitor".into())
            .spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let mut any = false;
                    let mut guard = lock(&sh);
                    let g = &mut *guard;
                    while let Some(sample) = telemetry.pop() {
                        any = true;
                        if let Some(rec) = g.recording.as_mut()
                            && let Err(e) = rec.write_sample(&sample)
                        {
                            g.recording_error = Some(e.to_string());
                        }
                        g.latest = Some(sample);
                    }
                    while let Some(e) = events.pop() {
                        any = true;
                        if let Some(rec) = g.recording.as_mut()
                            && let Err(err) = rec.write_event(&e)
                        {
                            g.recording_error = Some(err.to_string());
                        }
                        let id = g.next_event_id;
                        g.next_event_id += 1;
                        g.events.push_back((id, e));
                        if g.events.len() > RECENT_EVENTS {
                            g.events.pop_front();
                        }
                    }
                    drop(guard);
                    if !any {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                }
            })
            .map_err(|_| robot_bridge::Error::LoopStopped)?;
        Ok(CellService {
            handle: Mutex::new(handle),
            shared,
            stop_monitor,
            monitor: Mutex::new(Some(monitor)),
            scene,
        })
    }

    /// The scene file of the cell.
    pub fn scene(&self) -> &Path {
        &self.scene
    }

    /// Validates and queues a command.
    pub fn send(&self, command: Command) -> robot_bridge::Result<()> {
        lock(&self.handle).send(command)
    }

    /// The most recent telemetry sample.
    pub fn latest(&self) -> Option<Sample> {
        lock(&self.shared).latest
    }

    /// Deadline accounting and telemetry counters.
    pub fn loop_status(&self) -> LoopStatus {
        let h = lock(&self.handle);
        LoopStatus {
            running: h.is_running(),
            report: h.stats.report(),
            telemetry_pushed: h.telemetry.pushed(),
            telemetry_dropped: h.telemetry.dropped(),
        }
    }

    /// Events with id ≥ `since`, oldest first, with their ids.
    pub fn events_since(&self, since: u64) -> Vec<(u64, CellEvent)> {
        lock(&self.shared)
            .events
            .iter()
            .filter(|(id, _)| *id >= since)
            .copied()
            .collect()
    }

    /// Starts recording into `path`; an error if one is already running.
    pub fn start_recording(
        &self,
        path: &Path,
        options: RecorderOptions,
    ) -> Result<(), RecordingError> {
        let rec = Recorder::create(path, options)?;
        let mut g = lock(&self.shared);
        g.recording_error = None;
        g.recording = Some(rec);
        Ok(())
    }

    /// Whether a recording is running, and where.
    pub fn recording_path(&self) -> Option<PathBuf> {
        lock(&self.shared)
            .recording
            .as_ref()
            .map(|r| r.path().to_path_buf())
    }

    /// Stops the recording and closes the file.
    pub fn stop_recording(&self) -> Result<Option<FinishedRecording>, RecordingError> {
        let (rec, err) = {
            let mut g = lock(&self.shared);
            (g.recording.take(), g.recording_error.take())
        };
        let Some(rec) = rec else { return Ok(None) };
        let (samples, events) = (rec.samples(), rec.events());
        let path = rec.finish()?;
        if let Some(e) = err {
            tracing::warn!("recording {} had a write error: {e}", path.display());
        }
        Ok(Some(FinishedRecording {
            path,
            samples,
            events,
        }))
    }

    /// Stops the loop and the monitor (and closes a running recording).
    pub fn shutdown(&self) {
        lock(&self.handle).shutdown();
        self.stop_monitor.store(true, Ordering::Relaxed);
        if let Some(m) = lock(&self.monitor).take() {
            let _ = m.join();
        }
        if let Err(e) = self.stop_recording() {
            tracing::warn!("closing the recording at shutdown: {e}");
        }
    }
}

impl Drop for CellService {
    fn drop(&mut self) {
        self.shutdown();
    }
}

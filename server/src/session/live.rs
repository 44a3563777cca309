//! The live session: the loop on its own thread, paced, drained by a monitor thread.
//!
//! HTTP handlers never touch the tick: commands go in through the lock-free queue, state comes
//! out through the bounded ring. The locks here are on the monitor's side only.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use robot_bridge::{CellConfig, CellHandle, Command, LoopConfig, Pacing, SimCell};

use super::common::{Session, lock};
use super::taps::{LoopStatus, Taps};

/// Capacity of the telemetry ring between the loop and the monitor, samples.
const TELEMETRY_CAPACITY: usize = 8192;

/// A session whose cell runs on a loop thread of its own.
#[derive(Debug)]
pub struct Live {
    handle: Mutex<CellHandle>,
    stop_monitor: Arc<AtomicBool>,
    monitor: Mutex<Option<JoinHandle<()>>>,
}

impl Session<Live> {
    /// Builds the cell (errors name the scene or parameter) and starts its loop and monitor.
    pub fn live(config: CellConfig, pacing: Pacing) -> robot_bridge::Result<Self> {
        let scene = config.scene.clone();
        let cell = SimCell::new(config)?;
        let events = cell.events();
        let cfg = LoopConfig {
            pacing,
            ..LoopConfig::default()
        };
        let handle = CellHandle::spawn(cell, None, cfg, TELEMETRY_CAPACITY)?;
        let telemetry = Arc::clone(&handle.telemetry);
        let taps = Arc::new(Mutex::new(Taps::default()));
        let stop_monitor = Arc::new(AtomicBool::new(false));
        let (shared, stop) = (Arc::clone(&taps), Arc::clone(&stop_monitor));
        let monitor = std::thread::Builder::new()
            .name("cell-monitor".into())
            .spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let mut any = false;
                    let mut t = lock(&shared);
                    while let Some(sample) = telemetry.pop() {
                        any = true;
                        if let Err(e) = t.sample(&sample) {
                            t.note_recording_error(e);
                        }
                    }
                    while let Some(e) = events.pop() {
                        any = true;
                        if let Err(err) = t.event(&e) {
                            t.note_recording_error(err);
                        }
                    }
                    drop(t);
                    if !any {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                }
            })
            .map_err(|_| robot_bridge::Error::LoopStopped)?;
        Ok(Session {
            mode: Live {
                handle: Mutex::new(handle),
                stop_monitor,
                monitor: Mutex::new(Some(monitor)),
            },
            taps,
            scene,
        })
    }

    /// Validates and queues a command.
    pub fn send(&self, command: Command) -> robot_bridge::Result<()> {
        lock(&self.mode.handle).send(command)
    }

    /// Deadline accounting and telemetry counters.
    pub fn loop_status(&self) -> LoopStatus {
        let h = lock(&self.mode.handle);
        LoopStatus {
            running: h.is_running(),
            report: h.stats.report(),
            telemetry_pushed: h.telemetry.pushed(),
            telemetry_dropped: h.telemetry.dropped(),
        }
    }

    /// Stops the loop and the monitor (and closes a running recording).
    pub fn shutdown(&self) {
        lock(&self.mode.handle).shutdown();
        self.mode.stop_monitor.store(true, Ordering::Relaxed);
        if let Some(m) = lock(&self.mode.monitor).take() {
            let _ = m.join();
        }
        if let Err(e) = self.stop_recording() {
            tracing::warn!("closing the recording at shutdown: {e}");
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        // The session's shutdown ran when it was asked for; a session dropped without it
        // still stops its threads.
        lock(&self.handle).shutdown();
        self.stop_monitor.store(true, Ordering::Relaxed);
        if let Some(m) = lock(&self.monitor).take() {
            let _ = m.join();
        }
    }
}

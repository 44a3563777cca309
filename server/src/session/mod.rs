//! A session: one simulated cell and the loop that runs it, the same type for the headless CLI
//! and for the live server.
//!
//! - [`Session<Headless>`](Headless): free-running on the caller's thread, in lockstep with an
//!   in-loop source, deterministic and faster than real time. The loop runs in stretches and
//!   its telemetry is drained between them, so nothing is dropped: simulated time advances
//!   only as fast as the recording keeps up. Between runs the cell is the caller's, for
//!   staging an episode and for the success check.
//! - [`Session<Live>`](Live): the loop on a thread of its own, paced to the wall clock, and a
//!   monitor thread that drains its drop-oldest telemetry ring. Commands go in through the
//!   loop's lock-free queue; a slow reader never delays the robot.
//!
//! Both keep the same taps on the cell — the latest sample, the recent events, the recording
//! in progress — so that what a headless run records is what the live cell records.

mod headless;
mod live;
mod taps;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use robot_bridge::{CellEvent, Sample};

pub use headless::Headless;
pub use live::Live;
pub use taps::{FinishedRecording, LoopStatus};

use crate::recording::{RecorderOptions, RecordingError};
use taps::Taps;

/// A cell and its loop, run headless or live (see the module documentation).
#[derive(Debug)]
pub struct Session<M> {
    mode: M,
    taps: Arc<Mutex<Taps>>,
    scene: PathBuf,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while holding the lock leaves plain data behind; keep serving it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl<M> Session<M> {
    /// The scene file of the cell.
    pub fn scene(&self) -> &Path {
        &self.scene
    }

    /// The most recent telemetry sample.
    pub fn latest(&self) -> Option<Sample> {
        lock(&self.taps).latest
    }

    /// Events with id ≥ `since`, oldest first, with their ids.
    pub fn events_since(&self, since: u64) -> Vec<(u64, CellEvent)> {
        lock(&self.taps).events_since(since)
    }

    /// Starts recording into `path`; the caller checks that none is running.
    pub fn start_recording(
        &self,
        path: &Path,
        options: RecorderOptions,
    ) -> Result<(), RecordingError> {
        lock(&self.taps).start_recording(path, options)
    }

    /// Whether a recording is running, and where.
    pub fn recording_path(&self) -> Option<PathBuf> {
        lock(&self.taps).recording_path()
    }

    /// Writes a log line from another part of the studio (the executor's events) into the
    /// recording in progress, at robot time `time_secs`; nothing when none is running.
    pub fn write_log(
        &self,
        time_secs: f64,
        name: &str,
        message: String,
    ) -> Result<(), RecordingError> {
        lock(&self.taps).write_log(time_secs, name, message)
    }

    /// Stops the recording and closes the file.
    pub fn stop_recording(&self) -> Result<Option<FinishedRecording>, RecordingError> {
        let taken = lock(&self.taps).take_recording();
        taps::finish(taken)
    }
}

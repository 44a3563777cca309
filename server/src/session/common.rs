//! The session type and what both kinds share: the taps on the cell's output.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use robot_bridge::{CellEvent, Sample};

use super::taps::{self, FinishedRecording, Taps};
use crate::recording::{RecorderOptions, RecordingError};

/// A cell and its loop, run headless or live (see the module documentation).
#[derive(Debug)]
pub struct Session<M> {
    pub(super) mode: M,
    pub(super) taps: Arc<Mutex<Taps>>,
    /// The scene file of the cell (a live session loads others).
    pub(super) scene: Mutex<PathBuf>,
}

/// Locks a session's shared data.
pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic while holding the lock leaves plain data behind; keep serving it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl<M> Session<M> {
    /// The scene file of the cell.
    pub fn scene(&self) -> PathBuf {
        lock(&self.scene).clone()
    }

    /// The most recent telemetry sample.
    pub fn latest(&self) -> Option<Sample> {
        lock(&self.taps).latest
    }

    /// Events with id ≥ `since`, oldest first, with their ids.
    pub fn events_since(&self, since: u64) -> Vec<(u64, CellEvent)> {
        lock(&self.taps).events_since(since)
    }

    /// Starts recording into `path`; refused while one runs (`AlreadyRunning`), and over an
    /// existing file when `options.overwrite` is false (`Exists`), both atomically.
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

//! What a session keeps of its cell's output: the latest sample, the recent events with ids,
//! and the recording in progress.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use robot_bridge::{CellEvent, LoopReport, Sample};
use serde::Serialize;

use crate::recording::{Recorder, RecorderOptions, RecordingError};

/// Events kept for the UI.
const RECENT_EVENTS: usize = 500;

/// Stops and recoveries kept for the session beside the recent events, never pushed out by a
/// burst of others (a bound only against a runaway: a stop a millisecond for half a minute).
const SAFETY_EVENTS: usize = 30_000;

/// Whether an event is a stop or a recovery: what a person must be able to see afterwards.
fn is_safety(e: &CellEvent) -> bool {
    matches!(
        e.kind,
        robot_bridge::CellEventKind::Stopped { .. } | robot_bridge::CellEventKind::Recovered
    )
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

/// The session's taps on the cell.
#[derive(Debug, Default)]
pub(super) struct Taps {
    pub(super) latest: Option<Sample>,
    events: VecDeque<(u64, CellEvent)>,
    /// Stops and recoveries, also when `events` no longer has them.
    safety_events: VecDeque<(u64, CellEvent)>,
    next_event_id: u64,
    recording: Option<Recorder>,
    /// The first write error of the recording in progress, when the writer cannot return it
    /// (the live monitor).
    recording_error: Option<String>,
}

impl Taps {
    /// Takes in one telemetry sample: the latest, and the recording's next tick.
    pub(super) fn sample(&mut self, sample: &Sample) -> Result<(), RecordingError> {
        self.latest = Some(*sample);
        match self.recording.as_mut() {
            Some(rec) => rec.write_sample(sample),
            None => Ok(()),
        }
    }

    /// Takes in one cell event: kept with the next id, and recorded.
    pub(super) fn event(&mut self, event: &CellEvent) -> Result<(), RecordingError> {
        let written = match self.recording.as_mut() {
            Some(rec) => rec.write_event(event),
            None => Ok(()),
        };
        let id = self.next_event_id;
        self.next_event_id += 1;
        self.events.push_back((id, *event));
        if self.events.len() > RECENT_EVENTS {
            self.events.pop_front();
        }
        if is_safety(event) {
            self.safety_events.push_back((id, *event));
            if self.safety_events.len() > SAFETY_EVENTS {
                self.safety_events.pop_front();
            }
        }
        written
    }

    /// Keeps a write error that nobody can be told of now, for when the recording stops.
    pub(super) fn note_recording_error(&mut self, e: RecordingError) {
        self.recording_error.get_or_insert(e.to_string());
    }

    /// The events from id `since` on, in id order: the recent ones, and every stop and
    /// recovery before them.
    pub(super) fn events_since(&self, since: u64) -> Vec<(u64, CellEvent)> {
        let recent_from = self.events.front().map_or(u64::MAX, |(id, _)| *id);
        self.safety_events
            .iter()
            .filter(|(id, _)| *id >= since && *id < recent_from)
            .chain(self.events.iter().filter(|(id, _)| *id >= since))
            .copied()
            .collect()
    }

    pub(super) fn start_recording(
        &mut self,
        path: &Path,
        options: RecorderOptions,
    ) -> Result<(), RecordingError> {
        // Checked under the taps' lock, with the file created in the same critical section:
        // two starts cannot both succeed, and a running recording is never replaced.
        if let Some(r) = &self.recording {
            return Err(RecordingError::AlreadyRunning {
                path: r.path().display().to_string(),
            });
        }
        let rec = Recorder::create(path, options)?;
        self.recording_error = None;
        self.recording = Some(rec);
        Ok(())
    }

    pub(super) fn write_log(
        &mut self,
        time_secs: f64,
        name: &str,
        message: String,
    ) -> Result<(), RecordingError> {
        match self.recording.as_mut() {
            Some(rec) => rec.write_log(time_secs, name, message),
            None => Ok(()),
        }
    }

    pub(super) fn recording_path(&self) -> Option<PathBuf> {
        self.recording.as_ref().map(|r| r.path().to_path_buf())
    }

    /// The recording in progress and its kept write error, taken out (to be finished outside
    /// the lock).
    pub(super) fn take_recording(&mut self) -> Option<(Recorder, Option<String>)> {
        let rec = self.recording.take()?;
        Some((rec, self.recording_error.take()))
    }
}

impl Drop for Taps {
    /// A session that ends with a recording running closes it, so the file is complete.
    fn drop(&mut self) {
        if let Err(e) = finish(self.take_recording()) {
            tracing::warn!("closing the recording: {e}");
        }
    }
}

/// Closes a recording taken out of the taps.
pub(super) fn finish(
    taken: Option<(Recorder, Option<String>)>,
) -> Result<Option<FinishedRecording>, RecordingError> {
    let Some((rec, err)) = taken else {
        return Ok(None);
    };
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

#[cfg(test)]
mod tests {
    use super::*;
    use robot_bridge::{CellEventKind, StopReason};

    #[test]
    fn a_burst_of_events_does_not_push_out_a_stop_or_a_recovery() {
        let mut taps = Taps::default();
        let ev = |t: f64, kind| CellEvent { time_secs: t, kind };
        taps.event(&ev(
            0.0,
            CellEventKind::Stopped {
                stop: StopReason::EStop,
            },
        ))
        .expect("no recording");
        taps.event(&ev(0.1, CellEventKind::Recovered))
            .expect("no recording");
        for k in 0..2000 {
            taps.event(&ev(
                0.2 + k as f64 * 1e-3,
                CellEventKind::GripperCommanded { g: 0.5 },
            ))
            .expect("no recording");
        }
        let all = taps.events_since(0);
        assert_eq!(all.len(), 2 + RECENT_EVENTS);
        assert!(matches!(all[0].1.kind, CellEventKind::Stopped { .. }));
        assert!(matches!(all[1].1.kind, CellEventKind::Recovered));
        let ids: Vec<u64> = all.iter().map(|(id, _)| *id).collect();
        assert!(ids.windows(2).all(|w| w[0] < w[1]), "in id order");
        assert_eq!(ids[2], 2002 - RECENT_EVENTS as u64);
        // Asking from after the stop leaves it out; from the newest, only the newest.
        assert!(matches!(
            taps.events_since(1)[0].1.kind,
            CellEventKind::Recovered
        ));
        assert_eq!(taps.events_since(2001).len(), 1);
    }
}

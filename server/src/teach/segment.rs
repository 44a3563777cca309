//! `studio segment`: a recording in, its segmentation, fitted models and un-augmented policy
//! out (JSON for programs, a Fig. 3-style PNG for people).

use std::path::Path;

use lfd::fitting::PhaseFit;
use lfd::policy::PolicyGraph;
use lfd::{Segmentation, SegmentationParams};
use serde::Serialize;

use crate::recording::{RecordingError, read_recording};

/// Everything `studio segment --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct SegmentReport {
    pub recording: String,
    pub waypoints: usize,
    pub duration_secs: f64,
    /// Why the recording was read only in part, when it was.
    pub truncated: Option<String>,
    pub params: SegmentationParams,
    /// One fit per segment, in order.
    pub fits: Vec<PhaseFit>,
    /// The un-augmented policy graph, when there are segments.
    pub policy: Option<PolicyGraph>,
    /// Segments, boundaries, plot data and diagnostics.
    pub segmentation: Segmentation,
}

/// Reads and segments the recording at `path`.
pub fn segment_recording(
    path: &Path,
    params: &SegmentationParams,
) -> Result<SegmentReport, RecordingError> {
    let readout = read_recording(path)?;
    let demo = &readout.demonstration;
    let segmentation = lfd::segment(demo, params);
    let fits = lfd::policy::fit_segments(demo, &segmentation);
    let task = readout
        .metadata
        .get("ecstudio")
        .and_then(|m| m.get("task"))
        .map(String::as_str);
    let policy = lfd::policy::initial_policy(demo, &segmentation, task);
    Ok(SegmentReport {
        recording: path.display().to_string(),
        waypoints: demo.len(),
        duration_secs: demo.duration_secs(),
        truncated: readout.truncated,
        params: *params,
        fits,
        policy,
        segmentation,
    })
}

//! Headless runs of a cell in lockstep with an in-loop source, optionally recorded.
//!
//! The loop runs in short stretches into a telemetry ring large enough for one stretch, and
//! the ring is drained into the recorder between stretches: nothing is dropped, and simulated
//! time only advances as fast as the recording keeps up.

use robot_bridge::{
    LoopConfig, LoopIo, LoopReport, LoopStats, SetpointSource, SimCell, TelemetryRing, control_loop,
};

use crate::recording::{Recorder, RecordingError};

/// Ticks per stretch between drains.
const STRETCH_TICKS: u64 = 250;

/// Runs `cell` with `source` for at most `max_ticks` (or until the source finishes), writing
/// every tick and event into `recorder` when given.
pub fn run_headless(
    cell: &mut SimCell,
    mut source: Option<&mut dyn SetpointSource>,
    max_ticks: u64,
    mut recorder: Option<&mut Recorder>,
) -> Result<LoopReport, RecordingError> {
    let ring = TelemetryRing::new(STRETCH_TICKS as usize);
    let stats = LoopStats::default();
    let events = cell.events();
    let mut done = 0;
    while done < max_ticks {
        let n = STRETCH_TICKS.min(max_ticks - done);
        let cfg = LoopConfig {
            max_ticks: Some(n),
            ..LoopConfig::default()
        };
        let before = stats.report().ticks;
        let io = LoopIo {
            telemetry: Some(&ring),
            stats: Some(&stats),
            ..LoopIo::default()
        };
        control_loop::run(cell, source.as_deref_mut(), &cfg, io);
        let ran = stats.report().ticks - before;
        while let Some(sample) = ring.pop() {
            if let Some(r) = recorder.as_deref_mut() {
                r.write_sample(&sample)?;
            }
        }
        while let Some(e) = events.pop() {
            if let Some(r) = recorder.as_deref_mut() {
                r.write_event(&e)?;
            }
        }
        done += ran;
        if ran < n {
            break; // the source finished
        }
    }
    Ok(stats.report())
}

//! The headless session: free-running on the caller's thread, in lockstep with its source.

use std::sync::{Arc, Mutex};

use robot_bridge::{
    Command, LoopConfig, LoopIo, LoopReport, LoopStats, Robot, SetpointSource, SimCell,
    TelemetryRing, runtime,
};

use super::common::{Session, lock};
use super::taps::Taps;
use crate::recording::RecordingError;

/// Ticks per stretch between drains of the telemetry ring.
const STRETCH_TICKS: u64 = 250;

/// A session whose cell runs headless on the caller's thread.
#[derive(Debug)]
pub struct Headless {
    cell: SimCell,
}

impl Session<Headless> {
    /// A headless session of `cell` (staged for its episode).
    pub fn headless(cell: SimCell) -> Self {
        Session {
            scene: Mutex::new(cell.config().scene.clone()),
            mode: Headless { cell },
            taps: Arc::new(Mutex::new(Taps::default())),
        }
    }

    /// The cell, between runs.
    pub fn cell(&self) -> &SimCell {
        &self.mode.cell
    }

    /// The cell, between runs (for staging an episode).
    pub fn cell_mut(&mut self) -> &mut SimCell {
        &mut self.mode.cell
    }

    /// The cell, the session done with.
    pub fn into_cell(self) -> SimCell {
        self.mode.cell
    }

    /// Applies a command at the next tick (invalid ones change nothing).
    pub fn send(&mut self, command: &Command) -> robot_bridge::Result<()> {
        self.mode.cell.command(command)
    }

    /// Runs the cell with `source` for at most `max_ticks` (or until the source finishes),
    /// free-running, every tick and cell event into the taps and the recording. Tick numbers
    /// (and with them the source's polling) start at 0 for each run.
    pub fn run(
        &mut self,
        mut source: Option<&mut dyn SetpointSource>,
        max_ticks: u64,
    ) -> Result<LoopReport, RecordingError> {
        let cell = &mut self.mode.cell;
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
            runtime::run(cell, source.as_deref_mut(), &cfg, io);
            let ran = stats.report().ticks - before;
            {
                let mut taps = lock(&self.taps);
                while let Some(sample) = ring.pop() {
                    taps.sample(&sample)?;
                }
                while let Some(e) = events.pop() {
                    taps.event(&e)?;
                }
            }
            done += ran;
            if ran < n {
                break; // the source finished
            }
        }
        Ok(stats.report())
    }
}

//! Recorded runs of the cell (used by `studio record` and the recording tests).

use std::path::Path;

use robot_bridge::{CellConfig, Gains, Robot, SimCell};

use crate::recording::{Recorder, RecorderOptions};
use crate::runner;
use crate::sources::GoalTour;

/// Records `secs` of free-space motion (a square tour above the ready pose, gripper toggled)
/// to `out`. Returns the number of ticks recorded.
pub fn free_space_run(scene: &Path, out: &Path, secs: f64) -> anyhow::Result<u64> {
    let mut cell = SimCell::new(CellConfig::new(scene))?;
    let start = cell.state().base_from_ee;
    let mut tour = GoalTour::square_around(start, Gains::TABLE_I, secs / 5.0);
    let mut options = RecorderOptions::default();
    options.metadata.insert("kind".into(), "execution".into());
    options
        .metadata
        .insert("scene".into(), scene.display().to_string());
    options
        .metadata
        .insert("profile".into(), cell.profile().name.into());
    let mut rec = Recorder::create(out, options)?;
    cell.command(&robot_bridge::Command::Gripper { g: 0.5 })?;
    let ticks = (secs * 1000.0).round() as u64;
    let report = runner::run_headless(&mut cell, Some(&mut tour), ticks, Some(&mut rec))?;
    rec.finish()?;
    Ok(report.ticks)
}

//! Shared helpers of the end-to-end tests: scenes, sources and short headless runs.

use std::path::PathBuf;

use nalgebra::Isometry3;
use robot_bridge::{
    CellConfig, Command, Flow, Gains, LoopConfig, LoopIo, RobotState, Setpoint, SetpointSource,
    SimCell, TelemetryRing, runtime,
};

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// A scene under `assets/scenes`.
pub fn scene(name: &str) -> PathBuf {
    repo_root().join("assets/scenes").join(name)
}

/// A fresh cell on a scene with the default profile.
pub fn cell(name: &str) -> SimCell {
    SimCell::new(CellConfig::new(scene(name))).expect("the shipped scenes load")
}

/// Where tests write pictures for people to look at (`target/figures`).
pub fn figures_dir() -> PathBuf {
    let d = repo_root().join("target/figures");
    std::fs::create_dir_all(&d).expect("target/ is writable");
    d
}

/// Sends one setpoint every poll, forever.
#[derive(Debug, Clone, Copy)]
pub struct HoldGoal(pub Setpoint);

impl SetpointSource for HoldGoal {
    fn poll(
        &mut self,
        _: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let _ = send(Command::Setpoint(self.0));
        Flow::Continue
    }
}

/// A setpoint to `goal` with the given gains.
pub fn goal(goal: Isometry3<f64>, gains: Gains) -> HoldGoal {
    HoldGoal(Setpoint {
        base_from_goal: goal,
        gains,
    })
}

/// Runs `ticks` ticks headless with an optional source; returns every tick's sample.
pub fn run<S: SetpointSource>(
    cell: &mut SimCell,
    source: Option<&mut S>,
    ticks: u64,
) -> Vec<robot_bridge::Sample> {
    let ring = TelemetryRing::new(ticks as usize);
    let cfg = LoopConfig {
        max_ticks: Some(ticks),
        ..LoopConfig::default()
    };
    runtime::run(
        cell,
        source,
        &cfg,
        LoopIo {
            telemetry: Some(&ring),
            ..LoopIo::default()
        },
    );
    std::iter::from_fn(|| ring.pop()).collect()
}

/// Runs `ticks` ticks with no source.
pub fn idle(cell: &mut SimCell, ticks: u64) -> Vec<robot_bridge::Sample> {
    run::<HoldGoal>(cell, None, ticks)
}

/// Distance between two positions, m.
pub fn dist(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
}

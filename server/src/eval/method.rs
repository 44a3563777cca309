//! What a trial runs: the EC policy or one of the paper's baselines, each a policy graph the
//! executor runs. The method is chosen by its type (`--method`), never read off the graph.

use std::path::Path;

use anyhow::Context;
use lfd::Demonstration;
use lfd::policy::{
    Node, PolicyGraph, PrimitiveKind, PrimitiveParams, SCHEMA_VERSION, TransitionEvent,
    sample_trajectory,
};
use serde::{Deserialize, Serialize};

use crate::tasks::Task;
use crate::teach::{DemoOptions, read_demonstration, record_demo, teach};

/// How a trial acts.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The EC policy.
    Ec,
    /// Trajectory transfer (Vitiello et al. 2023): align, then replay the demonstrated
    /// Cartesian trajectory transformed; no EC logic.
    TrajectoryTransfer,
    /// The raw demonstration replayed at its own timing.
    Replay,
}

impl Method {
    /// The method's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ec => "ec",
            Method::TrajectoryTransfer => "trajectory-transfer",
            Method::Replay => "replay",
        }
    }
}

/// A baseline as a one-node policy: the whole demonstration as one free-space primitive.
pub fn baseline_policy(demo: &Demonstration, task: &str) -> PolicyGraph {
    let node = Node {
        id: "trajectory".into(),
        kind: PrimitiveKind::FreeSpace,
        params: PrimitiveParams::FreeSpace {
            waypoints: [0, demo.len()],
            trajectory: sample_trajectory(demo, 0, demo.len()),
            visual_reference: None,
        },
        source_segment: None,
        expected_event: TransitionEvent::Done,
        evidence: Vec::new(),
        recovery: Vec::new(),
        corrected_by: None,
    };
    PolicyGraph {
        schema_version: SCHEMA_VERSION,
        version: 1,
        parent_version: None,
        task: Some(task.into()),
        taught_from: None,
        start: node.id.clone(),
        nodes: vec![node],
        edges: Vec::new(),
        release_at_end: false,
    }
}

/// Reads and validates a policy graph file.
pub fn read_policy(path: &Path) -> anyhow::Result<PolicyGraph> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    PolicyGraph::from_json(&text).with_context(|| path.display().to_string())
}

/// The policy graph `method` runs on `task`: for the EC method the policy at `policy`, or one
/// taught from the task's scripted demonstration (seed 0) when none is given; for a baseline
/// the demonstration at `demo` (the scripted one, seed 0, when none is given) as one
/// free-space node. Recordings made on the way go into `work_dir`.
pub fn policy_for(
    method: Method,
    task: &Task,
    policy: Option<&Path>,
    demo: Option<&Path>,
    work_dir: &Path,
) -> anyhow::Result<PolicyGraph> {
    let demo_variant = task.file.demo.variant.clone();
    match (method, policy) {
        (Method::Ec, Some(p)) => read_policy(p),
        (Method::Ec, None) => {
            Ok(teach(task, &demo_variant, demo, &DemoOptions::seeded(0), work_dir)?.policy)
        }
        (Method::TrajectoryTransfer | Method::Replay, _) => {
            let path = match demo {
                Some(d) => d.to_path_buf(),
                None => {
                    let out = work_dir.join("demo.mcap");
                    record_demo(task, &demo_variant, &DemoOptions::seeded(0), &out)?;
                    out
                }
            };
            let (d, from) = read_demonstration(&path)?;
            let mut g = baseline_policy(&d, &task.file.name);
            g.taught_from = Some(from);
            if method == Method::TrajectoryTransfer {
                // Trajectory transfer aligns with the same visual aligner as the EC policy:
                // reference features at the demonstration's reference waypoint.
                let v = task.variant(&demo_variant)?;
                let cell = crate::tasks::task_cell(task, v, robot_bridge::SensorModel::IDEAL)?;
                match crate::vision::take_references(cell, &mut g) {
                    Ok(said) => tracing::info!("trajectory transfer: {said}"),
                    Err(e) => tracing::warn!("trajectory transfer without visual alignment: {e:#}"),
                }
            }
            Ok(g)
        }
    }
}

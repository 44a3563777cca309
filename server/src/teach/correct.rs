//! A correction folded into the policy with the scene around it (paper Sec. V-E): the
//! teaching core's [`fold_correction`] decides what changes; this takes the reference image
//! the corrected node will look for, in a cell staged as the failed run's scene (the same
//! variant, its fixtures where they were), and folds again with it.
//!
//! Where it looks: a free-space node's new reference waypoint (scored by the viewpoint sweep,
//! as teaching scores its reference), a plane recovery's last waypoint (where the technician
//! brought the part; unscored, as teaching leaves a plane's). The other kinds look nowhere.
//! A reference that cannot be taken (too few features) is said, and the node keeps none: a
//! free-space node then replays unaligned, a plane spirals from where its recovery ends.

use anyhow::Context;
use lfd::Demonstration;
use lfd::correction::{CorrectionConfig, CorrectionError, Folded, fold_correction};
use lfd::executor::CorrectionRequest;
use lfd::policy::{PolicyGraph, PrimitiveParams};
use lfd::primitives::reference_waypoint;
use robot_bridge::SimCell;

use crate::vision::{SweepSettings, WristCamera, move_to, reference_here, score_reference};

/// Why a correction was not folded in.
#[derive(Debug, thiserror::Error)]
pub enum CorrectError {
    /// The correction or the request was refused by the teaching core.
    #[error(transparent)]
    Refused(#[from] CorrectionError),
    /// The cell failed.
    #[error("{0:#}")]
    Cell(anyhow::Error),
}

/// What was folded, with what the camera found.
#[derive(Debug, Clone)]
pub struct Corrected {
    pub folded: Folded,
    /// The reference image taken for the corrected node, in words.
    pub vision: String,
}

/// Where the corrected node `node` of `g` looks, if anywhere.
fn look_pose(g: &PolicyGraph, node: &str) -> Option<lfd::policy::TrajectoryPoint> {
    match &g.node(node)?.params {
        PrimitiveParams::FreeSpace { trajectory, .. } if !trajectory.is_empty() => {
            Some(trajectory[reference_waypoint(trajectory)])
        }
        PrimitiveParams::Plane { trajectory, .. } => trajectory.last().copied(),
        _ => None,
    }
}

/// `request` answered by `recording` for `node` of `graph`, the reference image taken in
/// the cell `scene` stages (the failed run's scene, the hand free to move) — staged only once the
/// correction has passed its checks and the corrected node looks somewhere.
pub fn correct_in_scene(
    scene: impl FnOnce() -> anyhow::Result<SimCell>,
    graph: &PolicyGraph,
    node: &str,
    request: &CorrectionRequest,
    recording: &Demonstration,
    origin: (Option<String>, Option<i64>),
) -> Result<Corrected, CorrectError> {
    let c = CorrectionConfig::default();
    // First without a reference: it checks everything and says where the node looks.
    let plain = fold_correction(graph, node, request, recording, None, origin.clone(), &c)?;
    let Some(at) = look_pose(&plain.graph, &plain.node) else {
        return Ok(Corrected {
            folded: plain,
            vision: "the corrected node looks for nothing".into(),
        });
    };
    let free_space = plain
        .graph
        .node(&plain.node)
        .is_some_and(|n| n.kind == lfd::policy::PrimitiveKind::FreeSpace);
    let reference = (|| -> anyhow::Result<_> {
        // The node keeps its trajectory in the policy's frame; the failed scene is the run's.
        let here = request.scene_from_demo * at.pose();
        let mut cell = move_to(scene().context("staging the failed scene")?, here)?;
        let cam = WristCamera::of(&mut cell)?;
        let mut r = reference_here(&mut cell, &cam)?;
        if free_space {
            score_reference(cell, &cam, &mut r, &SweepSettings::default())?;
        }
        // Taken where the run's frame puts the waypoint, kept where the policy's does (as the
        // trajectory is): the transform a later run's servo finds from it is then the scene's
        // from the demonstration's, the one the node's trajectory is carried by.
        r.base_from_ee
            .set_pose(&(request.scene_from_demo.inverse() * r.base_from_ee.pose()));
        Ok(r)
    })();
    match reference {
        Ok(r) => {
            let vision = format!(
                "{}: {} reference features where it looks ({:.3} m up)",
                plain.node,
                r.len(),
                (request.scene_from_demo * at.pose()).translation.z
            );
            let folded = fold_correction(graph, node, request, recording, Some(r), origin, &c)?;
            Ok(Corrected { folded, vision })
        }
        Err(e) => {
            tracing::warn!("correction of {node}: no reference image: {e:#}");
            Ok(Corrected {
                vision: format!("{}: no reference image ({e:#})", plain.node),
                folded: plain,
            })
        }
    }
}

/// The cell of the scene a run failed in: `variant` of `task` staged unperturbed with its
/// episode's sensor, the fixtures moved by `fixture_shift` (`[dx m, dy m, dyaw °]`) when the
/// run moved them.
pub fn failed_scene(
    task: &crate::tasks::Task,
    variant: &str,
    seed: u64,
    fixture_shift: Option<[f64; 3]>,
) -> anyhow::Result<SimCell> {
    let v = task.variant(variant)?;
    let mut cell = crate::tasks::task_cell(task, v, crate::tasks::Sensor::Wrist.model(seed))?;
    crate::tasks::rest_joints(v, &mut cell, seed)?;
    if let Some([dx, dy, dyaw]) = fixture_shift {
        crate::tasks::shift_fixtures(task, &mut cell, dx, dy, dyaw.to_radians())?;
    }
    Ok(cell)
}

impl From<anyhow::Error> for CorrectError {
    fn from(e: anyhow::Error) -> Self {
        CorrectError::Cell(e)
    }
}

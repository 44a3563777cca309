//! From a segmentation to the un-augmented policy graph (paper Sec. V-B/V-C, before the
//! robot's augmentation): free-space segments become free-space primitives; in-contact ones
//! become rotation primitives when the hand turns more than `rotation_threshold_rad` (the
//! paper's 30° rule) and translation primitives otherwise, with the fitted models as
//! parameters. Augmentation (next) decides plane vs translation and verifies the transitions.

use nalgebra::Isometry3;

use crate::demonstration::Demonstration;
use crate::fitting::{PhaseFit, fit_phase};
use crate::policy::{
    Node, PolicyGraph, PrimitiveKind, PrimitiveParams, SCHEMA_VERSION, SourceSegment,
    TrajectoryPoint, TransitionEvent,
};
use crate::segmentation::{BoundarySource, SegmentLabel, Segmentation};

/// The paper's angular-displacement threshold between translation and rotation, rad (30°).
pub const ROTATION_THRESHOLD_RAD: f64 = std::f64::consts::PI / 6.0;

/// How far the fitted axis may lean from the tool's own z, rad (10°), and how far its point
/// may lie from the tool's axis line, m (2 cm), for a turn to count as the grasped part turning
/// about its own axis ([`turns_about_the_tool_axis`]).
pub const TOOL_AXIS_MAX_TILT_RAD: f64 = std::f64::consts::PI / 18.0;
pub const TOOL_AXIS_MAX_OFFSET_M: f64 = 0.02;

/// Whether a demonstrated turn is the grasped part turning about its own axis: the fitted
/// revolute axis lies within [`TOOL_AXIS_MAX_TILT_RAD`] of the tool's z at the phase's start
/// and passes within [`TOOL_AXIS_MAX_OFFSET_M`] of the TCP (a knob, a key, a bayonet, the
/// puzzle's part; not a lever, a door or a portafilter held by its handle, whose axes lie
/// decimetres from the hand).
///
/// Why it matters: a person turning a part leans on it, and the demonstrated hand then tilts
/// a few degrees and orbits millimetres about the bore (the natural style's 13 N lean gives an
/// axis 2–3° from the tool's z and a point 6–10 mm from the TCP). Turning by θ about an axis
/// tilted α from the part's own tilts the part by up to 2α·sin(θ/2) — 5–6° after the puzzle's
/// 180–270° turns, enough to catch the shaft on the next ledge 35 mm below — and orbiting
/// about a point off the part drags it across the bore. The bore does not resist either (the
/// part pivots in the fingers), so the tracker cannot learn them away: the observed motion is
/// the commanded one. The part's own axis is known better than the lean-corrupted fit: the
/// fingers centre the part to a few millimetres and the grasp holds its tilt to a degree or two.
pub fn turns_about_the_tool_axis(
    hand_start: &Isometry3<f64>,
    axis: &[f64; 3],
    point_m: &[f64; 3],
) -> bool {
    let Some(u) = nalgebra::Vector3::from(*axis).try_normalize(1e-9) else {
        return false;
    };
    let u_tool = hand_start.rotation.inverse() * u;
    let tilt = u_tool.z.abs().clamp(0.0, 1.0).acos();
    let p_tool = hand_start.inverse() * nalgebra::Point3::from(*point_m);
    let offset = (p_tool.x.powi(2) + p_tool.y.powi(2)).sqrt();
    tilt < TOOL_AXIS_MAX_TILT_RAD && offset < TOOL_AXIS_MAX_OFFSET_M
}

/// The fitted models of every segment, in order.
pub fn fit_segments(demo: &Demonstration, seg: &Segmentation) -> Vec<PhaseFit> {
    seg.segments
        .iter()
        .map(|s| {
            let poses: Vec<Isometry3<f64>> = demo.waypoints
                [s.start..s.end.min(demo.waypoints.len())]
                .iter()
                .map(|w| w.base_from_ee)
                .collect();
            fit_phase(&poses)
        })
        .collect()
}

/// Period at which policies keep a demonstrated trajectory, s.
pub const TRAJECTORY_PERIOD_SECS: f64 = 0.01;

/// The demonstration's waypoints `[start, end)` sampled every [`TRAJECTORY_PERIOD_SECS`] (and
/// the last one), as a policy carries them.
pub fn sample_trajectory(demo: &Demonstration, start: usize, end: usize) -> Vec<TrajectoryPoint> {
    let end = end.min(demo.waypoints.len());
    let mut out = Vec::new();
    let mut next_t = f64::NEG_INFINITY;
    for (k, w) in demo.waypoints.iter().enumerate().take(end).skip(start) {
        if w.time_secs >= next_t || k + 1 == end {
            let f = [w.wrench_base[0], w.wrench_base[1], w.wrench_base[2]];
            out.push(
                TrajectoryPoint::new(w.time_secs, &w.base_from_ee, w.gripper_g.clamp(0.0, 1.0))
                    .with_force(f),
            );
            next_t = w.time_secs + TRAJECTORY_PERIOD_SECS - 1e-9;
        }
    }
    out
}

/// The event at the boundary that ends segment `i` (what the next phase starts with).
fn event_after(seg: &Segmentation, i: usize) -> TransitionEvent {
    let Some(next) = seg.segments.get(i + 1) else {
        return TransitionEvent::Done;
    };
    let at = next.start;
    let b = seg.boundaries.iter().find(|b| b.survived && b.index == at);
    match b.map(|b| b.source) {
        Some(BoundarySource::Gripper) => {
            let before = seg
                .gripper_g
                .get(at.saturating_sub(1))
                .copied()
                .unwrap_or(0.0);
            let after = seg
                .gripper_g
                .get((at + 50).min(seg.gripper_g.len().saturating_sub(1)))
                .copied()
                .unwrap_or(0.0);
            if after < before {
                TransitionEvent::GripperClose
            } else {
                TransitionEvent::GripperOpen
            }
        }
        Some(BoundarySource::ForceFalling) => TransitionEvent::BreakingContact,
        Some(BoundarySource::ForceRising) => TransitionEvent::MakingContact,
        // A zero-velocity crossing inside contact: the constraint changed. Whether a new
        // contact was made or one was broken is decided by augmentation; until then, the label
        // of the next segment says which is likelier.
        _ => match next.label {
            SegmentLabel::FreeSpace => TransitionEvent::BreakingContact,
            SegmentLabel::InContact => TransitionEvent::MakingContact,
        },
    }
}

/// Builds the un-augmented policy graph of a segmented demonstration (version 1).
pub fn initial_policy(
    demo: &Demonstration,
    seg: &Segmentation,
    task: Option<&str>,
) -> Option<PolicyGraph> {
    if seg.segments.is_empty() {
        return None;
    }
    let fits = fit_segments(demo, seg);
    let mut nodes = Vec::new();
    for (i, (s, fit)) in seg.segments.iter().zip(&fits).enumerate() {
        let (kind, params) = match s.label {
            SegmentLabel::FreeSpace => (
                PrimitiveKind::FreeSpace,
                PrimitiveParams::FreeSpace {
                    waypoints: [s.start, s.end],
                    trajectory: sample_trajectory(demo, s.start, s.end),
                    visual_reference: None,
                },
            ),
            SegmentLabel::InContact => match (
                fit.angular_displacement_rad > ROTATION_THRESHOLD_RAD,
                fit.revolute,
                fit.line,
            ) {
                (true, Some(r), _) => (
                    PrimitiveKind::Rotation,
                    PrimitiveParams::Rotation {
                        axis: r.axis,
                        point_m: r.point_m,
                        angle_rad: r.angle_rad,
                        residual_m: r.residual_m,
                        hand_start: demo.waypoints.get(s.start).map(|w| {
                            TrajectoryPoint::new(
                                w.time_secs,
                                &w.base_from_ee,
                                w.gripper_g.clamp(0.0, 1.0),
                            )
                        }),
                        about_tool_axis: demo.waypoints.get(s.start).is_some_and(|w| {
                            turns_about_the_tool_axis(&w.base_from_ee, &r.axis, &r.point_m)
                        }),
                    },
                ),
                (_, _, Some(l)) => (
                    PrimitiveKind::Translation,
                    PrimitiveParams::Translation {
                        direction: l.direction,
                        residual_m: l.residual_m,
                    },
                ),
                // Too little motion for any model: replay it.
                _ => (
                    PrimitiveKind::FreeSpace,
                    PrimitiveParams::FreeSpace {
                        waypoints: [s.start, s.end],
                        trajectory: sample_trajectory(demo, s.start, s.end),
                        visual_reference: None,
                    },
                ),
            },
        };
        nodes.push(Node {
            id: format!("p{}", i + 1),
            kind,
            params,
            source_segment: Some(SourceSegment {
                index: i,
                start_secs: s.start_secs,
                end_secs: s.end_secs,
            }),
            expected_event: event_after(seg, i),
            evidence: Vec::new(),
            recovery: Vec::new(),
            corrected_by: None,
        });
    }
    let edges = PolicyGraph::chain_edges(&nodes);
    let release_at_end = released_at_end(demo, seg);
    Some(PolicyGraph {
        schema_version: SCHEMA_VERSION,
        version: 1,
        parent_version: None,
        task: task.map(str::to_string),
        taught_from: None,
        start: nodes[0].id.clone(),
        nodes,
        edges,
        release_at_end,
    })
}

/// How much further the gripper must open by the end of the demonstration than it was at the
/// start of the last phase, for the demonstration to have let go (g, 0 closed to 1 open).
const RELEASE_MIN_G: f64 = 0.3;

/// Whether the demonstration ended by letting go: the hand withdrew after a release (the
/// segmentation's withdrawal), or it held something during the last phase (the gripper not
/// open at its start) and the gripper opened after it — a release without motion is too short
/// to be a phase of its own (segmentation merges it into the last one).
fn released_at_end(demo: &Demonstration, seg: &Segmentation) -> bool {
    if seg.withdrawal.is_some() {
        return true;
    }
    let (Some(last), Some(end)) = (seg.segments.last(), demo.waypoints.last()) else {
        return false;
    };
    let Some(at_start) = demo.waypoints.get(last.start) else {
        return false;
    };
    at_start.gripper_g < 1.0 - RELEASE_MIN_G && end.gripper_g - at_start.gripper_g > RELEASE_MIN_G
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn a_turn_of_the_grasped_part_about_its_own_axis_is_told_from_a_hinge() {
        // The hand pointing down, turned −100° about the vertical (the puzzle's start).
        let hand = Isometry3::from_parts(
            Translation3::new(0.45, 0.0, 0.1),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, -1.745),
        );
        let tilt = |deg: f64| {
            let u =
                UnitQuaternion::from_scaled_axis(Vector3::y() * deg.to_radians()) * Vector3::z();
            [u.x, u.y, u.z]
        };
        let about =
            |axis: [f64; 3], point: [f64; 3]| turns_about_the_tool_axis(&hand, &axis, &point);
        // The natural demonstration's fit: 3° off the vertical, 9.5 mm from the TCP; either sign.
        assert!(about(tilt(3.0), [0.4595, 0.0, 0.2]));
        assert!(about(tilt(183.0), [0.45, 0.005, 0.0]));
        // A lever's hinge 10 cm from the hand, a knob turned about an axis 20° off the tool,
        // a door's horizontal axis, no axis at all.
        assert!(!about(tilt(0.0), [0.55, 0.0, 0.1]));
        assert!(!about(tilt(20.0), [0.45, 0.0, 0.1]));
        assert!(!about(tilt(90.0), [0.45, 0.0, 0.1]));
        assert!(!about([0.0; 3], [0.45, 0.0, 0.1]));
    }
}

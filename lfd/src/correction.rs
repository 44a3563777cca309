//! Folding a technician's correction into the policy (paper Sec. V-E). When execution stops
//! with a [`CorrectionRequest`], the technician demonstrates from the failed state, and the
//! demonstration becomes part of the policy in one of the paper's two ways, chosen by the
//! kind of the node that failed:
//!
//! - **a free-space node** (a lost grasp, a premature contact, a scene the camera did not
//!   find): the correction replaces its trajectory from where it failed — the demonstrated
//!   trajectory up to the waypoint nearest the failed pose, then the correction — and its
//!   reference image, which the caller takes in the scene the correction was shown in
//!   ([`CorrectionKind::Replace`]);
//! - **a contact node** (plane, translation, rotation): the correction is a recovery from the
//!   failed state to where the EC can resume. It becomes a new node of the same EC type, taken
//!   from the failed node on the event that node observed, with the failed node's transitions;
//!   when that event comes, the new node runs the recovery and then the EC motion
//!   ([`CorrectionKind::Recovery`]). A plane's recovery is its demonstrated motion on the
//!   plane (replayed from where the node starts, pressing, then its servo and spiral), with the
//!   reference image taken at the recovery's end; the others replay the recovery
//!   ([`crate::policy::Node::recovery`]) before their tracker takes over.
//!
//! A correction is checked before anything changes: it must answer the request's node, in a
//! policy that has that node, start at the failed state (within
//! [`CorrectionConfig::start_tolerance_m`] / `start_tolerance_deg`), move, and — for a contact
//! node — keep the contact the EC needs. The result is a new version of the graph; the
//! old one is left as it was. Sans-IO: the recording is given as a [`Demonstration`].

use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};

use crate::Demonstration;
use crate::executor::{CorrectionRequest, Observed};
use crate::policy::{
    CorrectionKind, CorrectionOrigin, Edge, GraphError, PolicyGraph, PrimitiveKind,
    PrimitiveParams, TrajectoryPoint, sample_trajectory,
};
use crate::primitives::VisualReference;

/// The checks a correction must pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionConfig {
    /// How far the recording's first pose may be from the failed pose, m.
    pub start_tolerance_m: f64,
    /// How far it may be turned from it, °.
    pub start_tolerance_deg: f64,
    /// The shortest recording that is a correction, s.
    pub min_secs: f64,
    /// It must move the hand this far from its start at some point, m, or turn it
    /// `min_turn_deg`.
    pub min_moved_m: f64,
    pub min_turn_deg: f64,
    /// A contact force at least this large is contact, N (the executor's `contact_n`).
    pub contact_n: f64,
    /// A contact node's recovery must be in contact over at least this fraction of its
    /// samples, and at its end (where the EC resumes).
    pub min_contact_fraction: f64,
}

impl Default for CorrectionConfig {
    fn default() -> Self {
        CorrectionConfig {
            start_tolerance_m: 0.01,
            start_tolerance_deg: 5.0,
            min_secs: 0.3,
            min_moved_m: 0.002,
            min_turn_deg: 2.0,
            contact_n: 3.0,
            min_contact_fraction: 0.5,
        }
    }
}

/// Why a correction was refused. [`CorrectionError::is_conflict`] says which are about the
/// policy's state (the request no longer fits it) rather than the recording.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CorrectionError {
    #[error("node '{node}' did not fail: the request is for '{failed}'")]
    NotTheFailedNode { node: String, failed: String },
    #[error("the policy has no node '{0}': the request is for another policy")]
    UnknownNode(String),
    #[error(
        "node '{node}' is a {found:?} node, but the request was raised by a {requested:?} node"
    )]
    KindMismatch {
        node: String,
        found: PrimitiveKind,
        requested: PrimitiveKind,
    },
    #[error("node '{node}' already goes on {observed} to '{to}': the correction was folded in")]
    AlreadyCorrected {
        node: String,
        observed: String,
        to: String,
    },
    #[error(
        "node '{node}' ended with {observed}, not an event: a contact node's correction is \
         taken on the event it observed"
    )]
    NotAnEvent { node: String, observed: String },
    #[error("the correction's recording is empty ({0})")]
    Empty(String),
    #[error(
        "the correction does not start at the failed state: its first pose is {off_m_cm:.1} cm \
         and {off_deg:.1}° from where execution stopped (at most {tol_cm:.1} cm and {tol_deg}°)"
    )]
    NotAtFailedState {
        off_m_cm: f64,
        off_deg: f64,
        tol_cm: f64,
        tol_deg: f64,
    },
    #[error(
        "the correction of {kind:?} node '{node}' has no contact where the EC needs it: {what}"
    )]
    NoContact {
        node: String,
        kind: PrimitiveKind,
        what: String,
    },
    #[error("the corrected policy does not validate: {0}")]
    Invalid(#[from] GraphError),
}

impl CorrectionError {
    /// A refusal because the request does not fit the policy (HTTP 409), not because of the
    /// recording (422).
    pub fn is_conflict(&self) -> bool {
        matches!(
            self,
            CorrectionError::NotTheFailedNode { .. }
                | CorrectionError::UnknownNode(_)
                | CorrectionError::KindMismatch { .. }
                | CorrectionError::AlreadyCorrected { .. }
        )
    }
}

/// What a correction did.
#[derive(Debug, Clone, PartialEq)]
pub struct Folded {
    /// The new version (its `parent_version` the old one's).
    pub graph: PolicyGraph,
    pub kind: CorrectionKind,
    /// The node replaced or added.
    pub node: String,
    /// The edges added.
    pub edges_added: Vec<Edge>,
    /// What was done, in words.
    pub summary: String,
}

/// Where the correction's hand was, and everything it did, checked against the request.
struct Checked {
    trajectory: Vec<TrajectoryPoint>,
}

fn request_pose(r: &CorrectionRequest) -> Isometry3<f64> {
    let [x, y, z, w] = r.quaternion_xyzw;
    Isometry3::from_parts(
        nalgebra::Translation3::from(Vector3::from(r.position_m)),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

fn contact(w: &crate::Waypoint, c: &CorrectionConfig) -> bool {
    Vector3::new(w.wrench_base[0], w.wrench_base[1], w.wrench_base[2]).norm() >= c.contact_n
}

fn check_recording(
    request: &CorrectionRequest,
    recording: &Demonstration,
    c: &CorrectionConfig,
) -> Result<Checked, CorrectionError> {
    let w = &recording.waypoints;
    let (Some(first), Some(_)) = (w.first(), w.get(1)) else {
        return Err(CorrectionError::Empty(format!(
            "{} waypoints",
            recording.waypoints.len()
        )));
    };
    if recording.duration_secs() < c.min_secs {
        return Err(CorrectionError::Empty(format!(
            "{:.2} s long; at least {} s",
            recording.duration_secs(),
            c.min_secs
        )));
    }
    let failed = request_pose(request);
    let off_m = (first.base_from_ee.translation.vector - failed.translation.vector).norm();
    let off_deg = first
        .base_from_ee
        .rotation
        .angle_to(&failed.rotation)
        .to_degrees();
    if off_m > c.start_tolerance_m || off_deg > c.start_tolerance_deg {
        return Err(CorrectionError::NotAtFailedState {
            off_m_cm: off_m * 100.0,
            off_deg,
            tol_cm: c.start_tolerance_m * 100.0,
            tol_deg: c.start_tolerance_deg,
        });
    }
    let (moved, turned) = w.iter().fold((0.0f64, 0.0f64), |(m, t), p| {
        (
            m.max(
                (p.base_from_ee.translation.vector - first.base_from_ee.translation.vector).norm(),
            ),
            t.max(
                p.base_from_ee
                    .rotation
                    .angle_to(&first.base_from_ee.rotation),
            ),
        )
    });
    if moved < c.min_moved_m && turned.to_degrees() < c.min_turn_deg {
        return Err(CorrectionError::Empty(format!(
            "the hand moved {:.1} mm and turned {:.1}°: at least {} mm or {}°",
            moved * 1000.0,
            turned.to_degrees(),
            c.min_moved_m * 1000.0,
            c.min_turn_deg
        )));
    }
    if request.kind != PrimitiveKind::FreeSpace {
        let in_contact = w.iter().filter(|p| contact(p, c)).count();
        let fraction = in_contact as f64 / w.len() as f64;
        // The end: the last tenth of a second (or the last sample).
        let end_t = recording.waypoints.last().map_or(0.0, |p| p.time_secs) - 0.1;
        let tail: Vec<_> = w.iter().filter(|p| p.time_secs >= end_t).collect();
        let at_end = tail.iter().filter(|p| contact(p, c)).count() * 2 >= tail.len().max(1);
        if fraction < c.min_contact_fraction || !at_end {
            return Err(CorrectionError::NoContact {
                node: request.node.clone(),
                kind: request.kind,
                what: format!(
                    "in contact (≥ {} N) over {:.0} % of it (at least {:.0} %){}",
                    c.contact_n,
                    fraction * 100.0,
                    c.min_contact_fraction * 100.0,
                    if at_end { "" } else { ", and not at its end" }
                ),
            });
        }
    }
    let mut trajectory = sample_trajectory(recording, 0, w.len());
    let t0 = first.time_secs;
    // Checked in the run's frame; kept in the policy's (the demonstration's), as its other
    // nodes are, so that each run carries it by what its own alignment finds.
    let demo_from_scene = request.scene_from_demo.inverse();
    for p in &mut trajectory {
        p.time_secs -= t0;
        p.set_pose(&(demo_from_scene * p.pose()));
        p.force_n = (demo_from_scene.rotation * Vector3::from(p.force_n)).into();
    }
    Ok(Checked { trajectory })
}

/// The index of the waypoint of `trajectory` nearest to `p`.
fn nearest(trajectory: &[TrajectoryPoint], p: &Vector3<f64>) -> Option<usize> {
    trajectory
        .iter()
        .enumerate()
        .map(|(k, q)| (k, (Vector3::from(q.position_m) - p).norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// The first free id for a node corrected from `failed`: `p3c1`, `p3c2`, ….
fn new_id(graph: &PolicyGraph, failed: &str) -> String {
    (1..)
        .map(|k| format!("{failed}c{k}"))
        .find(|id| graph.node(id).is_none())
        .unwrap_or_else(|| format!("{failed}c"))
}

/// `request` answered by `recording` (the technician's demonstration from the failed state)
/// for `node` of `graph`: the new version, or why not. `reference` is the reference image the
/// caller took where the corrected node will look (a free-space node's reference waypoint, a
/// plane's recovery's end), if it could take one; `origin` names the recording and request.
pub fn fold_correction(
    graph: &PolicyGraph,
    node: &str,
    request: &CorrectionRequest,
    recording: &Demonstration,
    reference: Option<VisualReference>,
    origin: (Option<String>, Option<i64>),
    c: &CorrectionConfig,
) -> Result<Folded, CorrectionError> {
    if node != request.node {
        return Err(CorrectionError::NotTheFailedNode {
            node: node.into(),
            failed: request.node.clone(),
        });
    }
    let failed = graph
        .node(node)
        .ok_or_else(|| CorrectionError::UnknownNode(node.into()))?;
    if failed.kind != request.kind {
        return Err(CorrectionError::KindMismatch {
            node: node.into(),
            found: failed.kind,
            requested: request.kind,
        });
    }
    let observed = request.observed.to_string();
    let event = match request.observed {
        Observed::Event(e) => Some(e),
        _ => None,
    };
    if let Some(e) = event
        && let Some(to) = graph.next(node, e)
    {
        return Err(CorrectionError::AlreadyCorrected {
            node: node.into(),
            observed,
            to: to.id.clone(),
        });
    }
    let kind = if failed.kind == PrimitiveKind::FreeSpace {
        CorrectionKind::Replace
    } else {
        CorrectionKind::Recovery
    };
    let on = match (kind, event) {
        (CorrectionKind::Recovery, None) => {
            return Err(CorrectionError::NotAnEvent {
                node: node.into(),
                observed,
            });
        }
        (_, e) => e,
    };
    let checked = check_recording(request, recording, c)?;
    let corrected_by = CorrectionOrigin {
        kind,
        failed_node: node.into(),
        observed: observed.clone(),
        recording: origin.0,
        request: origin.1,
    };
    let n_corr = checked.trajectory.len();
    match (kind, on) {
        (CorrectionKind::Replace, _) => {
            let graph = graph.revise(|g| {
                let Some(n) = g.nodes.iter_mut().find(|n| n.id == node) else {
                    return;
                };
                if let PrimitiveParams::FreeSpace {
                    trajectory,
                    visual_reference,
                    ..
                } = &mut n.params
                {
                    let failed_at = request.scene_from_demo.inverse()
                        * nalgebra::Point3::from(Vector3::from(request.position_m));
                    let failed_at = failed_at.coords;
                    let keep = nearest(trajectory, &failed_at).map_or(0, |k| k + 1);
                    trajectory.truncate(keep);
                    let shift = trajectory.last().map_or(0.0, |p| p.time_secs + 0.01);
                    trajectory.extend(checked.trajectory.iter().map(|p| {
                        let mut p = *p;
                        p.time_secs += shift;
                        p
                    }));
                    *visual_reference = reference.map(Box::new);
                }
                n.corrected_by = Some(corrected_by);
            })?;
            let with_ref = matches!(
                graph.node(node).map(|n| &n.params),
                Some(PrimitiveParams::FreeSpace {
                    visual_reference: Some(_),
                    ..
                })
            );
            Ok(Folded {
                summary: format!(
                    "'{node}' replays the correction ({n_corr} samples) from where it observed \
                     {observed}; {}",
                    if with_ref {
                        "its reference image is the corrected scene's"
                    } else {
                        "it has no reference image now (none could be taken): it replays unaligned"
                    }
                ),
                graph,
                kind,
                node: node.into(),
                edges_added: Vec::new(),
            })
        }
        (CorrectionKind::Recovery, None) => Err(CorrectionError::NotAnEvent {
            node: node.into(),
            observed,
        }),
        (CorrectionKind::Recovery, Some(on)) => {
            let id = new_id(graph, node);
            let mut added = failed.clone();
            added.id = id.clone();
            added.evidence = Vec::new();
            added.corrected_by = Some(corrected_by);
            let plane = matches!(added.params, PrimitiveParams::Plane { .. });
            if let PrimitiveParams::Plane {
                trajectory,
                visual_reference,
                ..
            } = &mut added.params
            {
                *trajectory = checked.trajectory.clone();
                *visual_reference = reference.map(Box::new);
                added.recovery = Vec::new();
            } else {
                added.recovery = checked.trajectory.clone();
            }
            let mut edges = vec![Edge {
                from: node.into(),
                to: id.clone(),
                on,
            }];
            edges.extend(graph.edges.iter().filter(|e| e.from == node).map(|e| Edge {
                from: id.clone(),
                to: e.to.clone(),
                on: e.on,
            }));
            let add = edges.clone();
            let graph = graph.revise(|g| {
                let at = g
                    .nodes
                    .iter()
                    .position(|n| n.id == node)
                    .map_or(0, |k| k + 1);
                g.nodes.insert(at, added);
                g.edges.extend(add);
            })?;
            Ok(Folded {
                summary: format!(
                    "new {:?} node '{id}', taken from '{node}' on {on:?}: {}",
                    failed.kind,
                    if plane {
                        format!(
                            "the recovery ({n_corr} samples) is its motion on the plane, then \
                             its servo and spiral"
                        )
                    } else {
                        format!("replays the recovery ({n_corr} samples), then its EC motion")
                    }
                ),
                graph,
                kind,
                node: id,
                edges_added: edges,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Node, SCHEMA_VERSION, TransitionEvent};
    use crate::{DemoEvent, Waypoint};
    use nalgebra::Translation3;

    fn node(id: &str, params: PrimitiveParams, kind: PrimitiveKind, e: TransitionEvent) -> Node {
        Node {
            id: id.into(),
            kind,
            params,
            source_segment: None,
            expected_event: e,
            evidence: Vec::new(),
            recovery: Vec::new(),
            corrected_by: None,
        }
    }

    fn point(t: f64, x: f64, z: f64) -> TrajectoryPoint {
        TrajectoryPoint::new(t, &Isometry3::translation(x, 0.0, z), 1.0)
    }

    /// Free space down to the board, a slide on it that drops into a hole, a push down.
    fn policy() -> PolicyGraph {
        let nodes = vec![
            node(
                "p1",
                PrimitiveParams::FreeSpace {
                    waypoints: [0, 3],
                    trajectory: vec![
                        point(0.0, 0.5, 0.3),
                        point(1.0, 0.5, 0.25),
                        point(2.0, 0.5, 0.2),
                    ],
                    visual_reference: None,
                },
                PrimitiveKind::FreeSpace,
                TransitionEvent::MakingContact,
            ),
            node(
                "p2",
                PrimitiveParams::Plane {
                    normal: [0.0, 0.0, 1.0],
                    residual_m: 0.0,
                    trajectory: vec![point(2.0, 0.5, 0.2), point(3.0, 0.55, 0.2)],
                    visual_reference: None,
                },
                PrimitiveKind::Plane,
                TransitionEvent::BreakingContact,
            ),
            node(
                "p3",
                PrimitiveParams::Translation {
                    direction: [0.0, 0.0, -1.0],
                    residual_m: 0.0,
                },
                PrimitiveKind::Translation,
                TransitionEvent::Done,
            ),
        ];
        PolicyGraph {
            schema_version: SCHEMA_VERSION,
            version: 1,
            parent_version: None,
            task: None,
            taught_from: None,
            start: "p1".into(),
            edges: PolicyGraph::chain_edges(&nodes),
            nodes,
            release_at_end: false,
        }
    }

    fn request(
        node: &str,
        kind: PrimitiveKind,
        observed: Observed,
        at: [f64; 3],
    ) -> CorrectionRequest {
        CorrectionRequest {
            node: node.into(),
            kind,
            expected: TransitionEvent::BreakingContact,
            observed,
            time_secs: 10.0,
            position_m: at,
            quaternion_xyzw: [0.0, 0.0, 0.0, 1.0],
            wrench_base: [0.0; 6],
            gripper_g: 1.0,
            message: String::new(),
            scene_from_demo: Isometry3::identity(),
        }
    }

    /// A recording from `from` moving by `by` over `secs`, pressing with `force_z` N.
    fn recording(from: [f64; 3], by: [f64; 3], secs: f64, force_z: f64) -> Demonstration {
        let n = (secs / 0.01) as usize + 1;
        let waypoints = (0..n)
            .map(|k| {
                let s = k as f64 / (n - 1).max(1) as f64;
                let p = Vector3::from(from) + Vector3::from(by) * s;
                Waypoint {
                    time_secs: 100.0 + k as f64 * 0.01,
                    base_from_ee: Isometry3::from_parts(
                        Translation3::from(p),
                        UnitQuaternion::identity(),
                    ),
                    wrench_ee: [0.0, 0.0, -force_z, 0.0, 0.0, 0.0],
                    wrench_base: [0.0, 0.0, force_z, 0.0, 0.0, 0.0],
                    gripper_g: 1.0,
                    q: [0.0; 7],
                    dq: [0.0; 7],
                }
            })
            .collect();
        Demonstration {
            waypoints,
            events: Vec::<DemoEvent>::new(),
        }
    }

    fn fold(
        g: &PolicyGraph,
        node: &str,
        r: &CorrectionRequest,
        d: &Demonstration,
    ) -> Result<Folded, CorrectionError> {
        fold_correction(
            g,
            node,
            r,
            d,
            None,
            (Some("correction-1.mcap".into()), Some(1)),
            &CorrectionConfig::default(),
        )
    }

    #[test]
    fn a_failed_plane_grows_a_plane_taken_on_the_event_it_observed() {
        let g = policy();
        let at = [0.52, 0.0, 0.2];
        let r = request(
            "p2",
            PrimitiveKind::Plane,
            Observed::Event(TransitionEvent::NoContact),
            at,
        );
        let f = fold(&g, "p2", &r, &recording(at, [0.04, 0.0, 0.0], 2.0, 6.0)).unwrap();
        assert_eq!(f.kind, CorrectionKind::Recovery);
        assert_eq!(f.node, "p2c1");
        assert_eq!((f.graph.version, f.graph.parent_version), (2, Some(1)));
        let n = f.graph.node("p2c1").unwrap();
        let PrimitiveParams::Plane {
            trajectory, normal, ..
        } = &n.params
        else {
            panic!("p2c1 is not a plane: {:?}", n.params);
        };
        assert_eq!(*normal, [0.0, 0.0, 1.0]);
        assert_eq!(
            trajectory.len(),
            201,
            "the recovery is its motion on the plane"
        );
        assert!((trajectory[200].position_m[0] - 0.56).abs() < 1e-9);
        assert_eq!(trajectory[0].time_secs, 0.0);
        assert!(n.recovery.is_empty());
        assert_eq!(n.expected_event, TransitionEvent::BreakingContact);
        let o = n.corrected_by.as_ref().unwrap();
        assert_eq!((o.failed_node.as_str(), o.request), ("p2", Some(1)));
        assert_eq!(
            f.graph
                .next("p2", TransitionEvent::NoContact)
                .map(|n| n.id.as_str()),
            Some("p2c1")
        );
        assert_eq!(
            f.graph
                .next("p2c1", TransitionEvent::BreakingContact)
                .map(|n| n.id.as_str()),
            Some("p3"),
            "the new node continues as the failed one would have"
        );
        assert_eq!(f.edges_added.len(), 2);
        assert_eq!(g, policy(), "the old version is unchanged");
        // The same request again: folded in already.
        let again = fold(
            &f.graph,
            "p2",
            &r,
            &recording(at, [0.04, 0.0, 0.0], 2.0, 6.0),
        );
        assert!(
            matches!(&again, Err(e @ CorrectionError::AlreadyCorrected { .. }) if e.is_conflict()),
            "{again:?}"
        );
    }

    #[test]
    fn a_correction_after_an_alignment_is_kept_in_the_demonstrations_frame() {
        // The run had found the scene 3 cm along y and turned 10° about z from the
        // demonstration's; the technician's recovery, recorded in the run's frame, is kept in
        // the policy's, where the run's own alignment carries it back.
        let g = policy();
        let d = Isometry3::new(
            Vector3::new(0.0, 0.03, 0.0),
            Vector3::z() * 10f64.to_radians(),
        );
        let at = [0.52, 0.03, 0.2];
        let mut r = request(
            "p2",
            PrimitiveKind::Plane,
            Observed::Event(TransitionEvent::NoContact),
            at,
        );
        r.scene_from_demo = d;
        let rec = recording(at, [0.04, 0.0, 0.0], 2.0, 6.0);
        let f = fold(&g, "p2", &r, &rec).unwrap();
        let Some(PrimitiveParams::Plane { trajectory, .. }) =
            f.graph.node("p2c1").map(|n| &n.params)
        else {
            panic!("no plane p2c1");
        };
        for (k, p) in [(0, 0), (200, 200)] {
            let back = d * trajectory[k].pose();
            let recorded = rec.waypoints[p].base_from_ee;
            assert!(
                (back.translation.vector - recorded.translation.vector).norm() < 1e-9
                    && back.rotation.angle_to(&recorded.rotation) < 1e-9,
                "waypoint {k}: {back} carried back, {recorded} recorded"
            );
        }
        let f_demo = Vector3::from(trajectory[0].force_n);
        assert!((d.rotation * f_demo - Vector3::new(0.0, 0.0, 6.0)).norm() < 1e-9);
        // Far from where it was recorded in the policy's frame: carried, not copied.
        assert!((Vector3::from(trajectory[0].position_m) - Vector3::from(at)).norm() > 0.02);
    }

    #[test]
    fn a_failed_translation_replays_its_recovery_before_its_motion() {
        let g = policy();
        let at = [0.55, 0.0, 0.19];
        let r = request(
            "p3",
            PrimitiveKind::Translation,
            Observed::Event(TransitionEvent::MakingContact),
            at,
        );
        let f = fold(&g, "p3", &r, &recording(at, [0.0, 0.0, -0.005], 1.0, 8.0)).unwrap();
        let n = f.graph.node("p3c1").unwrap();
        assert_eq!(n.kind, PrimitiveKind::Translation);
        assert_eq!(n.recovery.len(), 101);
        assert_eq!(f.graph.nodes.len(), 4);
        assert!(
            f.edges_added.len() == 1,
            "p3 was the last node: {:?}",
            f.edges_added
        );
    }

    #[test]
    fn a_failed_free_space_node_replays_the_correction_from_where_it_failed() {
        let g = policy();
        let at = [0.5, 0.0, 0.25];
        let r = request(
            "p1",
            PrimitiveKind::FreeSpace,
            Observed::AlignmentFailed,
            at,
        );
        let f = fold(&g, "p1", &r, &recording(at, [0.1, 0.0, -0.05], 2.0, 0.0)).unwrap();
        assert_eq!((f.kind, f.node.as_str()), (CorrectionKind::Replace, "p1"));
        assert_eq!(f.graph.nodes.len(), 3, "no node added");
        let PrimitiveParams::FreeSpace { trajectory, .. } = &f.graph.nodes[0].params else {
            panic!()
        };
        // The demonstration up to the failed pose (two samples), then the correction.
        assert_eq!(trajectory.len(), 2 + 201);
        assert_eq!(trajectory[1].position_m, [0.5, 0.0, 0.25]);
        assert!((trajectory.last().unwrap().position_m[0] - 0.6).abs() < 1e-9);
        assert!(
            trajectory
                .windows(2)
                .all(|w| w[0].time_secs <= w[1].time_secs)
        );
        assert!(f.summary.contains("unaligned"), "{}", f.summary);
    }

    #[test]
    fn corrections_that_do_not_fit_are_refused_and_change_nothing() {
        let g = policy();
        let at = [0.52, 0.0, 0.2];
        let no_contact = Observed::Event(TransitionEvent::NoContact);
        let r = request("p2", PrimitiveKind::Plane, no_contact, at);
        let good = recording(at, [0.04, 0.0, 0.0], 2.0, 6.0);
        let refusal = |node: &str, r: &CorrectionRequest, d: &Demonstration| {
            fold(&g, node, r, d).expect_err("refused")
        };
        let e = refusal("p3", &r, &good);
        assert!(
            e.is_conflict() && e.to_string().contains("did not fail"),
            "{e}"
        );
        let e = refusal(
            "p9",
            &request("p9", PrimitiveKind::Plane, no_contact, at),
            &good,
        );
        assert!(
            e.is_conflict() && e.to_string().contains("no node 'p9'"),
            "{e}"
        );
        let e = refusal(
            "p2",
            &request("p2", PrimitiveKind::Rotation, no_contact, at),
            &good,
        );
        assert!(e.is_conflict(), "{e}");
        let e = refusal("p2", &r, &recording(at, [0.04, 0.0, 0.0], 0.0, 6.0));
        assert!(!e.is_conflict() && e.to_string().contains("empty"), "{e}");
        let e = refusal("p2", &r, &recording(at, [0.0; 3], 2.0, 6.0));
        assert!(e.to_string().contains("moved 0.0 mm"), "{e}");
        let e = refusal(
            "p2",
            &r,
            &recording([0.54, 0.0, 0.2], [0.04, 0.0, 0.0], 2.0, 6.0),
        );
        assert!(e.to_string().contains("2.0 cm"), "{e}");
        let e = refusal("p2", &r, &recording(at, [0.04, 0.0, 0.0], 2.0, 0.5));
        assert!(
            e.to_string().contains("no contact where the EC needs it"),
            "{e}"
        );
        let timeout = request("p2", PrimitiveKind::Plane, Observed::Timeout, at);
        let e = refusal("p2", &timeout, &good);
        assert!(e.to_string().contains("not an event"), "{e}");
        assert_eq!(g, policy());
    }
}

//! The policy graph: the hybrid automaton of paper Sec. IV-B. Nodes are EC primitives (their
//! kind, fitted parameters, the segment they came from and the event expected to end them);
//! edges are transitions on events (making-contact, breaking-contact, no-contact, gripper
//! close/open).
//!
//! Serialised as versioned JSON (`schema_version` for the format, `version` for the graph);
//! the JSON Schema is generated from these types (`policy_graph_schema`) and committed as
//! `lfd/schema/policy_graph.schema.json`. Loading validates: unknown kinds or fields, dangling
//! edges, a missing start node and bad parameters are errors naming the path to the field.
//! Graphs are values: every change makes a new version whose `parent_version` is the old one.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use schemars::JsonSchema;

use crate::primitives::VisualReference;
use serde::{Deserialize, Serialize};

/// The JSON format version this code reads and writes.
pub const SCHEMA_VERSION: u32 = 2;

/// The four EC primitive kinds (paper Sec. V-B).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PrimitiveKind {
    FreeSpace,
    Plane,
    Translation,
    Rotation,
}

/// Events that end a primitive and trigger a transition.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum TransitionEvent {
    MakingContact,
    BreakingContact,
    NoContact,
    GripperClose,
    GripperOpen,
    /// The primitive ran to its end (the last phase of a task).
    Done,
}

/// Parameters fitted to a primitive's segment. Vectors are base frame; unit vectors unitless,
/// points in m, angles in rad.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", tag = "model", deny_unknown_fields)]
pub enum PrimitiveParams {
    /// Trajectory transfer over the segment's waypoints.
    FreeSpace {
        /// Waypoint range of the demonstration, `[start, end)`.
        waypoints: [usize; 2],
        /// The demonstrated trajectory to transfer, with gripper states.
        #[serde(default)]
        trajectory: Vec<TrajectoryPoint>,
        /// The features the visual aligner finds the scene by at the reference waypoint (the
        /// highest), once teaching took them; without them the node replays unaligned.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        visual_reference: Option<Box<VisualReference>>,
    },
    /// A plane with this unit normal (pointing from the surface towards the hand).
    Plane {
        normal: [f64; 3],
        residual_m: f64,
        /// The demonstrated motion on the plane, replayed from where contact is made.
        #[serde(default)]
        trajectory: Vec<TrajectoryPoint>,
        /// The features of the wrist camera's frame at the phase's last waypoint, which the
        /// primitive servoes towards on the surface after the replay, once teaching took them.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        visual_reference: Option<Box<VisualReference>>,
    },
    /// A prismatic constraint along this unit direction.
    Translation {
        direction: [f64; 3],
        residual_m: f64,
    },
    /// A revolute constraint: unit axis through a point.
    Rotation {
        axis: [f64; 3],
        point_m: [f64; 3],
        angle_rad: f64,
        residual_m: f64,
        /// The demonstrated hand pose at the phase's start: the executor instantiates the axis
        /// where it is relative to the hand then (object-centric, like the plane).
        #[serde(default)]
        hand_start: Option<TrajectoryPoint>,
        /// The turn is of the grasped part about its own axis (the tool's z through the TCP),
        /// and the fitted axis is that axis seen through the demonstrator's lean (the fit lies
        /// within 10° and 2 cm of it; `turns_about_the_tool_axis`). The executor then turns
        /// about the tool's axis where the hand is, with a belief as tight as a grasp is
        /// known.
        #[serde(default)]
        about_tool_axis: bool,
    },
}

/// One sample of a demonstrated trajectory carried by a policy (base frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryPoint {
    /// Time since the start of the demonstration, s.
    pub time_secs: f64,
    /// TCP position, m.
    pub position_m: [f64; 3],
    /// TCP orientation as a unit quaternion `[x, y, z, w]`.
    pub quaternion_xyzw: [f64; 4],
    /// Gripper opening g ∈ [0, 1] as measured.
    pub gripper_g: f64,
    /// The contact force measured on the hand (environment on hand), base frame, N.
    #[serde(default)]
    pub force_n: [f64; 3],
}

impl TrajectoryPoint {
    /// The pose `T_BE` of this sample.
    pub fn pose(&self) -> nalgebra::Isometry3<f64> {
        let [x, y, z, w] = self.quaternion_xyzw;
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(self.position_m[0], self.position_m[1], self.position_m[2]),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
        )
    }

    /// Puts the sample at `pose` (its time, gripper and force stay).
    pub fn set_pose(&mut self, pose: &nalgebra::Isometry3<f64>) {
        let q = pose.rotation.coords;
        let t = pose.translation.vector;
        self.position_m = [t.x, t.y, t.z];
        self.quaternion_xyzw = [q.x, q.y, q.z, q.w];
    }

    /// A sample of `pose` at `time_secs`.
    pub fn new(time_secs: f64, pose: &nalgebra::Isometry3<f64>, gripper_g: f64) -> Self {
        let q = pose.rotation.coords;
        let t = pose.translation.vector;
        TrajectoryPoint {
            time_secs,
            position_m: [t.x, t.y, t.z],
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
            gripper_g,
            force_n: [0.0; 3],
        }
    }

    /// The same sample with the measured contact force.
    pub fn with_force(mut self, force_n: [f64; 3]) -> Self {
        self.force_n = force_n;
        self
    }
}

/// The evidence of one exploratory action of augmentation (paper Sec. V-C-1): where the robot
/// probed or tried the next motion, how far it was asked to move and how far it moved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Evidence {
    /// `probe` (EC type) or `transition` (the event ending the node).
    pub action: String,
    /// Unit direction of the motion, base frame (for a turn: the axis).
    pub direction: [f64; 3],
    /// What was commanded, m (rad for a turn).
    pub commanded: f64,
    /// What the hand moved along it, m (rad for a turn).
    pub moved: f64,
    /// The force the environment pushed back with against the motion at its end, N.
    #[serde(default)]
    pub resisting_n: f64,
    pub blocked: bool,
    /// What was decided from it, in words.
    pub decision: String,
}

/// Where in the demonstration a node came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SourceSegment {
    /// Index of the segment in the segmentation.
    pub index: usize,
    pub start_secs: f64,
    pub end_secs: f64,
}

/// An EC primitive in the graph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Node {
    /// Unique within the graph.
    pub id: String,
    pub kind: PrimitiveKind,
    pub params: PrimitiveParams,
    pub source_segment: Option<SourceSegment>,
    /// The event expected to end this primitive.
    pub expected_event: TransitionEvent,
    /// What augmentation observed to decide this node's kind and event (empty before).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub evidence: Vec<Evidence>,
    /// A recovery a correction demonstrated (paper Sec. V-E): replayed from where the node
    /// starts, relative to that pose and pushing as it was demonstrated, before the
    /// primitive's EC motion. Empty for a node taught from the demonstration (a plane made by
    /// a correction carries its recovery as its trajectory instead).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recovery: Vec<TrajectoryPoint>,
    /// The correction that made or changed this node.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrected_by: Option<CorrectionOrigin>,
}

/// How a correction changed a policy (paper Sec. V-E).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CorrectionKind {
    /// A free-space node that ended wrongly: the correction's demonstration replaced its
    /// trajectory from where it failed, and its reference image.
    Replace,
    /// A contact node that ended wrongly: the correction's recovery became a new node of the
    /// same EC type, taken from the failed node on the event it observed.
    Recovery,
}

/// Where a node's correction came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CorrectionOrigin {
    pub kind: CorrectionKind,
    /// The node that failed.
    pub failed_node: String,
    /// What it observed instead of its expected event, in words.
    pub observed: String,
    /// The correction's recording, when it was recorded to a file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
    /// The correction request it answers, when the catalogue keeps one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub request: Option<i64>,
}

/// A transition: when `from` ends with `on`, continue with `to`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Edge {
    pub from: String,
    pub to: String,
    pub on: TransitionEvent,
}

/// A policy: EC primitives and the transitions between them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PolicyGraph {
    /// Format version; this code reads [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Version of this graph; each change makes a new one.
    pub version: u64,
    /// The version this one was made from.
    pub parent_version: Option<u64>,
    /// Task the policy was taught on, if known.
    pub task: Option<String>,
    /// The demonstration it was taught from, as its recording says, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub taught_from: Option<TaughtFrom>,
    /// Id of the first node.
    pub start: String,
    pub nodes: Vec<Node>,
    pub edges: Vec<Edge>,
    /// The demonstration ended by letting go of what the hand held (its gripper opened after
    /// the last phase): once the last node has run, the executor opens the gripper and backs
    /// off along the tool axis, as a person takes their hand away.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub release_at_end: bool,
}

/// Where a policy's demonstration came from, as its recording's metadata says: for an
/// evaluation report, which demonstration a policy was taught from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TaughtFrom {
    /// The recording's file name.
    pub recording: String,
    /// The variant it was demonstrated on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
    /// The scripted demonstration's seed, for a scripted one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The scripted person's style as drawn (preset or ranges, and the draws).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub style: Option<String>,
    /// The F/T sensor it was recorded with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<String>,
}

/// A graph that does not load, with the path to the offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("policy graph: {path}: {reason}")]
pub struct GraphError {
    /// JSON path, e.g. `nodes[2].kind`.
    pub path: String,
    pub reason: String,
}

fn gerr(path: impl Into<String>, reason: impl Into<String>) -> GraphError {
    GraphError {
        path: path.into(),
        reason: reason.into(),
    }
}

fn check_trajectory(node: usize, field: &str, t: &[TrajectoryPoint]) -> Result<(), GraphError> {
    let mut last = f64::NEG_INFINITY;
    for (k, p) in t.iter().enumerate() {
        let path = if field == "recovery" {
            format!("nodes[{node}].recovery[{k}]")
        } else {
            format!("nodes[{node}].params.{field}[{k}]")
        };
        let finite = p
            .position_m
            .iter()
            .chain(&p.quaternion_xyzw)
            .chain([&p.time_secs, &p.gripper_g])
            .all(|x| x.is_finite());
        if !finite {
            return Err(gerr(path, "must be finite"));
        }
        if let Some(i) = ec_params::outside_reach(&p.position_m) {
            return Err(gerr(
                format!("{path}.position_m"),
                format!(
                    "{} = {} m is outside the arm's reach [{}, {}] m",
                    ["x", "y", "z"][i],
                    p.position_m[i],
                    ec_params::REACH_MIN_M[i],
                    ec_params::REACH_MAX_M[i]
                ),
            ));
        }
        if p.time_secs < last {
            return Err(gerr(
                format!("{path}.time_secs"),
                format!("{} is before the previous sample's {last}", p.time_secs),
            ));
        }
        last = p.time_secs;
        let qn = p.quaternion_xyzw.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (qn - 1.0).abs() > 1e-3 {
            return Err(gerr(
                format!("{path}.quaternion_xyzw"),
                format!("must be a unit quaternion (norm {qn})"),
            ));
        }
        if !(0.0..=1.0).contains(&p.gripper_g) {
            return Err(gerr(
                format!("{path}.gripper_g"),
                format!("{} is outside [0, 1]", p.gripper_g),
            ));
        }
    }
    Ok(())
}

impl PolicyGraph {
    /// The node with this id.
    pub fn node(&self, id: &str) -> Option<&Node> {
        self.nodes.iter().find(|n| n.id == id)
    }

    /// Where `from` goes on `on`.
    pub fn next(&self, from: &str, on: TransitionEvent) -> Option<&Node> {
        self.edges
            .iter()
            .find(|e| e.from == from && e.on == on)
            .and_then(|e| self.node(&e.to))
    }

    /// Edges chaining the nodes in order, each on its node's expected event.
    pub fn chain_edges(nodes: &[Node]) -> Vec<Edge> {
        nodes
            .windows(2)
            .map(|w| Edge {
                from: w[0].id.clone(),
                to: w[1].id.clone(),
                on: w[0].expected_event,
            })
            .collect()
    }

    /// The node `from` is expected to go to (on its expected event).
    pub fn expected_next(&self, from: &str) -> Option<&Node> {
        let n = self.node(from)?;
        self.next(from, n.expected_event)
    }

    /// Parses and validates JSON text.
    pub fn from_json(text: &str) -> Result<Self, GraphError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let graph: PolicyGraph = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let path = if path == "." {
                "(document)".to_string()
            } else {
                path
            };
            gerr(path, e.into_inner().to_string())
        })?;
        graph.validate()?;
        Ok(graph)
    }

    /// Pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Checks the graph's structure and parameters.
    pub fn validate(&self) -> Result<(), GraphError> {
        if self.schema_version != SCHEMA_VERSION {
            return Err(gerr(
                "schema_version",
                format!(
                    "{} is not supported (this build reads {SCHEMA_VERSION})",
                    self.schema_version
                ),
            ));
        }
        if let Some(p) = self.parent_version
            && p >= self.version
        {
            return Err(gerr(
                "parent_version",
                format!("{p} must be older than version {}", self.version),
            ));
        }
        let mut ids = BTreeSet::new();
        for (i, n) in self.nodes.iter().enumerate() {
            if n.id.is_empty() {
                return Err(gerr(format!("nodes[{i}].id"), "must not be empty"));
            }
            if !ids.insert(n.id.as_str()) {
                return Err(gerr(
                    format!("nodes[{i}].id"),
                    format!("'{}' is used twice", n.id),
                ));
            }
            let model_kind = match n.params {
                PrimitiveParams::FreeSpace { .. } => PrimitiveKind::FreeSpace,
                PrimitiveParams::Plane { .. } => PrimitiveKind::Plane,
                PrimitiveParams::Translation { .. } => PrimitiveKind::Translation,
                PrimitiveParams::Rotation { .. } => PrimitiveKind::Rotation,
            };
            if model_kind != n.kind {
                return Err(gerr(
                    format!("nodes[{i}].params.model"),
                    format!("{model_kind:?} parameters on a {:?} node", n.kind),
                ));
            }
            let unit = |name: &str, v: &[f64; 3]| -> Result<(), GraphError> {
                let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                if !norm.is_finite() || (norm - 1.0).abs() > 1e-3 {
                    return Err(gerr(
                        format!("nodes[{i}].params.{name}"),
                        format!("must be a unit vector (norm {norm})"),
                    ));
                }
                Ok(())
            };
            match &n.params {
                PrimitiveParams::FreeSpace { waypoints, .. } if waypoints[0] > waypoints[1] => {
                    return Err(gerr(
                        format!("nodes[{i}].params.waypoints"),
                        "start after end",
                    ));
                }
                PrimitiveParams::Plane { normal, .. } => unit("normal", normal)?,
                PrimitiveParams::Translation { direction, .. } => unit("direction", direction)?,
                PrimitiveParams::Rotation {
                    axis,
                    point_m,
                    angle_rad,
                    ..
                } => {
                    unit("axis", axis)?;
                    if !point_m
                        .iter()
                        .chain(std::iter::once(angle_rad))
                        .all(|x| x.is_finite())
                    {
                        return Err(gerr(format!("nodes[{i}].params.point_m"), "must be finite"));
                    }
                }
                _ => {}
            }
            if let PrimitiveParams::FreeSpace {
                trajectory,
                visual_reference,
                ..
            }
            | PrimitiveParams::Plane {
                trajectory,
                visual_reference,
                ..
            } = &n.params
            {
                check_trajectory(i, "trajectory", trajectory)?;
                if let Some(r) = visual_reference {
                    r.check()
                        .map_err(|e| gerr(format!("nodes[{i}].params.visual_reference"), e))?;
                }
            }
        }
        for (i, n) in self.nodes.iter().enumerate() {
            check_trajectory(i, "recovery", &n.recovery)?;
        }
        if self.nodes.is_empty() {
            return Err(gerr("nodes", "a policy needs at least one node"));
        }
        if !ids.contains(self.start.as_str()) {
            return Err(gerr("start", format!("no node has id '{}'", self.start)));
        }
        let mut seen = BTreeSet::new();
        for (i, e) in self.edges.iter().enumerate() {
            if !ids.contains(e.from.as_str()) {
                return Err(gerr(
                    format!("edges[{i}].from"),
                    format!("no node has id '{}'", e.from),
                ));
            }
            if !ids.contains(e.to.as_str()) {
                return Err(gerr(
                    format!("edges[{i}].to"),
                    format!("no node has id '{}'", e.to),
                ));
            }
            if !seen.insert((e.from.as_str(), e.on)) {
                return Err(gerr(
                    format!("edges[{i}]"),
                    format!("'{}' already has a transition on {:?}", e.from, e.on),
                ));
            }
        }
        Ok(())
    }

    /// A new version made by `change` from this one (this one stays as it is).
    pub fn revise(&self, change: impl FnOnce(&mut PolicyGraph)) -> Result<PolicyGraph, GraphError> {
        let mut next = self.clone();
        change(&mut next);
        next.parent_version = Some(self.version);
        next.version = self.version + 1;
        next.validate()?;
        Ok(next)
    }

    /// Graphviz DOT of the graph (nodes labelled with kind and expected event).
    pub fn to_dot(&self) -> String {
        let mut s =
            String::from("digraph policy {\n  rankdir=LR;\n  node [shape=box, style=rounded];\n");
        let _ = writeln!(
            s,
            "  __start [shape=point];\n  __start -> \"{}\";",
            self.start
        );
        for n in &self.nodes {
            let _ = writeln!(
                s,
                "  \"{}\" [label=\"{}\\n{:?}\\nexpects {:?}\"];",
                n.id, n.id, n.kind, n.expected_event
            );
        }
        for e in &self.edges {
            let _ = writeln!(
                s,
                "  \"{}\" -> \"{}\" [label=\"{:?}\"];",
                e.from, e.to, e.on
            );
        }
        s.push_str("}\n");
        s
    }
}

/// The JSON Schema of the policy graph format, generated from the types.
pub fn policy_graph_schema() -> String {
    serde_json::to_string_pretty(&schemars::schema_for!(PolicyGraph)).unwrap_or_default()
}

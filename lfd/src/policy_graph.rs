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
use serde::{Deserialize, Serialize};

/// The JSON format version this code reads and writes.
pub const SCHEMA_VERSION: u32 = 1;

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
    },
    /// A plane with this unit normal.
    Plane { normal: [f64; 3], residual_m: f64 },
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
    },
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
    /// Id of the first node.
    pub start: String,
    pub nodes: Vec<Node>,
    pub edges: Vec<Edge>,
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

impl PolicyGraph {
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
                PrimitiveParams::FreeSpace { waypoints } if waypoints[0] > waypoints[1] => {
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

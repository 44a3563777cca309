//! The policy: the hybrid automaton of EC primitives (paper Sec. IV-B), the un-augmented
//! policy a segmentation gives, and its contact-based augmentation by the robot (Sec. V-C).

mod augmentation;
mod graph;
mod initial;

pub use augmentation::{AugmentConfig, Augmenter};
pub use graph::{
    CorrectionKind, CorrectionOrigin, Edge, Evidence, GraphError, Node, PolicyGraph, PrimitiveKind,
    PrimitiveParams, SCHEMA_VERSION, SourceSegment, TaughtFrom, TrajectoryPoint, TransitionEvent,
    policy_graph_schema,
};
pub use initial::{
    ROTATION_THRESHOLD_RAD, TOOL_AXIS_MAX_OFFSET_M, TOOL_AXIS_MAX_TILT_RAD, TRAJECTORY_PERIOD_SECS,
    fit_segments, initial_policy, sample_trajectory, turns_about_the_tool_axis,
};

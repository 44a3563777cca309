//! Segmentation of one demonstration into motion phases (paper Sec. V-A, Fig. 3).
//!
//! 1. Gripper state changes give boundaries (grasp, release).
//! 2. The force norm, denoised by Total Variation Denoising ([`tvd`]), gives rising and
//!    falling edges at `edge_threshold_n` (10 N), falling ones `edge_hysteresis_n` (3 N) below
//!    it, so that a press hovering about 10 N is one contact.
//! 3. Segments whose mean force is below `free_space_mean_force_n` (2 N) are free-space; the
//!    others are in-contact.
//! 4. In-contact segments are refined at zero-velocity crossings ([`zero_velocity_crossings`]) of the
//!    end-effector velocity: where the velocity along the current motion's direction comes to
//!    zero — the hand stopped, or another motion took over without a rest — hesitations
//!    excepted (the rule and why: `zvc.rs`).
//! 5. Segments that move less than `min_motion_m` (2 cm) are merged into a neighbour.
//! 6. A free-space segment after the last release (the gripper opening) is the hand's
//!    withdrawal: the demonstration's end, kept apart from the phases.
//!
//! The result keeps everything the paper's Fig. 3 plots — the denoised force, the gripper
//! state, the positions — and every candidate boundary with its source and whether it
//! survived. It never panics: bad input gives a result with diagnostics.

mod edit;
mod rules;
mod tvd;
mod zvc;

pub use edit::{EditError, MIN_SEGMENT_WAYPOINTS, SegmentEdit, apply_edit};
pub use rules::{
    Boundary, BoundarySource, Segment, SegmentLabel, Segmentation, SegmentationParams, segment,
};
pub use tvd::{tv_objective, tvd, tvd_into};
pub use zvc::{ZvcParams, speed, twist, zero_velocity_crossings};

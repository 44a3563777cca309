//! Success predicates, evaluated on simulator ground truth by the success check only (never
//! by a policy). A stage is one of:
//!
//! - a joint's position within `[min, max]` (`joint`);
//! - a body's position along a base axis within `[min, max]` (`body`, `axis`);
//! - a body's origin inside a box of another body's frame (`body`, `frame`, `min_m`, `max_m`):
//!   the puzzle's part within the bore's footprint and below its last ledge, wherever the board
//!   stands — a part dropped on the table beside the board is not inserted;
//! - the hand having let go of a body (`let_go_of`): the gripper open and neither the hand nor
//!   a finger touching the body or anything attached below it — the drawer's handle let go.

use nalgebra::Point3;
use robot_bridge::sim::SceneNames;
use robot_bridge::{Robot, SimCell};
use serde::{Deserialize, Serialize};

/// A base-frame axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

/// One stage of success ("inserted", "completed", "opened"), in one of the forms above. SI
/// units; either bound of a scalar stage may be left out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuccessStage {
    pub stage: String,
    #[serde(default)]
    pub joint: Option<String>,
    #[serde(default)]
    pub body: Option<String>,
    #[serde(default)]
    pub axis: Option<Axis>,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
    /// The body whose frame the box is in.
    #[serde(default)]
    pub frame: Option<String>,
    /// The box's lower corner in `frame`, m.
    #[serde(default)]
    pub min_m: Option<[f64; 3]>,
    /// The box's upper corner in `frame`, m.
    #[serde(default)]
    pub max_m: Option<[f64; 3]>,
    /// The body the hand must have let go of.
    #[serde(default)]
    pub let_go_of: Option<String>,
}

/// The gripper counts as open for `let_go_of` from this opening on (g, 0 closed to 1 open).
pub const LET_GO_MIN_G: f64 = 0.9;

impl SuccessStage {
    /// Checks the stage is well formed and names things that exist in `model`.
    pub fn check_against(&self, model: &SceneNames) -> Result<(), String> {
        let name = &self.stage;
        let has_box = self.frame.is_some() || self.min_m.is_some() || self.max_m.is_some();
        if let Some(b) = &self.let_go_of {
            if self.joint.is_some()
                || self.body.is_some()
                || self.axis.is_some()
                || self.min.is_some()
                || self.max.is_some()
                || has_box
            {
                return Err(format!(
                    "stage '{name}': a let_go_of stage takes only the body let go of"
                ));
            }
            if !model.has_body(b) {
                return Err(format!("stage '{name}': the scene has no body '{b}'"));
            }
            return Ok(());
        }
        match (&self.joint, &self.body) {
            (Some(j), None) => {
                if self.axis.is_some() || has_box {
                    return Err(format!(
                        "stage '{name}': a joint stage takes min and max only"
                    ));
                }
                if !model.has_joint(j) {
                    return Err(format!("stage '{name}': the scene has no joint '{j}'"));
                }
            }
            (None, Some(b)) => {
                if !model.has_body(b) {
                    return Err(format!("stage '{name}': the scene has no body '{b}'"));
                }
                if has_box {
                    return self.check_box(model);
                }
                if self.axis.is_none() {
                    return Err(format!(
                        "stage '{name}': a body stage needs an axis (x, y or z), or a frame \
                         with min_m and max_m"
                    ));
                }
            }
            _ => {
                return Err(format!("stage '{name}': give exactly one of joint or body"));
            }
        }
        match (self.min, self.max) {
            (None, None) => Err(format!("stage '{name}': give min, max or both")),
            (Some(a), Some(b)) if a > b => Err(format!("stage '{name}': min {a} is above max {b}")),
            _ => Ok(()),
        }
    }

    fn check_box(&self, model: &SceneNames) -> Result<(), String> {
        let name = &self.stage;
        if self.axis.is_some() || self.min.is_some() || self.max.is_some() {
            return Err(format!(
                "stage '{name}': a box stage takes frame, min_m and max_m, not axis, min or max"
            ));
        }
        let Some(frame) = &self.frame else {
            return Err(format!("stage '{name}': a box needs the frame it is in"));
        };
        if !model.has_body(frame) {
            return Err(format!("stage '{name}': the scene has no body '{frame}'"));
        }
        let (Some(lo), Some(hi)) = (self.min_m, self.max_m) else {
            return Err(format!("stage '{name}': a box needs both min_m and max_m"));
        };
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            if !(lo[i].is_finite() && hi[i].is_finite()) {
                return Err(format!("stage '{name}': the box's corners must be finite"));
            }
            if lo[i] > hi[i] {
                return Err(format!(
                    "stage '{name}': min_m.{axis} {} is above max_m.{axis} {}",
                    lo[i], hi[i]
                ));
            }
        }
        Ok(())
    }

    /// Whether the stage holds in the cell's ground truth.
    pub fn holds(&self, cell: &SimCell) -> bool {
        if self.let_go_of.is_some() {
            return self.value(cell) == Some(0.0);
        }
        if self.frame.is_some() {
            return self.distance_outside_m(cell).is_some_and(|d| d <= 0.0);
        }
        self.value(cell)
            .is_some_and(|v| self.min.is_none_or(|m| v >= m) && self.max.is_none_or(|m| v <= m))
    }

    /// The ground-truth value the stage is judged on, for reports (never for policies): the
    /// joint's position (rad or m), the body's coordinate (m), for a box how far the body's
    /// origin lies outside it (m, 0 inside), for `let_go_of` 0 when let go, else 1 while the
    /// hand touches it or 0.5 while the gripper is closed but the hand clear of it.
    pub fn value(&self, cell: &SimCell) -> Option<f64> {
        if let Some(b) = &self.let_go_of {
            let open = cell.state().gripper.g >= LET_GO_MIN_G;
            return cell
                .ground_truth_hand_touches(b)
                .map(|touching| match (touching, open) {
                    (true, _) => 1.0,
                    (false, false) => 0.5,
                    (false, true) => 0.0,
                });
        }
        if self.frame.is_some() {
            return self.distance_outside_m(cell);
        }
        match (&self.joint, &self.body, self.axis) {
            (Some(j), _, _) => cell.ground_truth_joint_position(j),
            (None, Some(b), Some(axis)) => cell.ground_truth_body_pose(b).map(|p| {
                let t = p.translation.vector;
                match axis {
                    Axis::X => t.x,
                    Axis::Y => t.y,
                    Axis::Z => t.z,
                }
            }),
            _ => None,
        }
    }

    /// For a box stage: how far the body's origin lies outside the box, m (0 inside).
    fn distance_outside_m(&self, cell: &SimCell) -> Option<f64> {
        let (Some(body), Some(frame), Some(lo), Some(hi)) =
            (&self.body, &self.frame, self.min_m, self.max_m)
        else {
            return None;
        };
        let base_from_body = cell.ground_truth_body_pose(body)?;
        let base_from_frame = cell.ground_truth_body_pose(frame)?;
        let p = base_from_frame.inverse() * Point3::from(base_from_body.translation.vector);
        Some(
            (0..3)
                .map(|i| (lo[i] - p[i]).max(p[i] - hi[i]).max(0.0))
                .fold(0.0, f64::max),
        )
    }
}

//! Success predicates, evaluated on simulator ground truth by the success check only (never
//! by a policy): a joint position or a body position along an axis within bounds.

use robot_bridge::sim::SceneNames;
use serde::{Deserialize, Serialize};

/// A base-frame axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

/// One stage of success ("inserted", "completed", "opened"): a joint's position or a body's
/// position along an axis, in `[min, max]` (either bound may be left out). SI units.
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
}

impl SuccessStage {
    /// Checks the stage is well formed and names things that exist in `model`.
    pub fn check_against(&self, model: &SceneNames) -> Result<(), String> {
        match (&self.joint, &self.body) {
            (Some(j), None) => {
                if self.axis.is_some() {
                    return Err("a joint stage takes no axis".into());
                }
                if !model.has_joint(j) {
                    return Err(format!(
                        "stage '{}': the scene has no joint '{j}'",
                        self.stage
                    ));
                }
            }
            (None, Some(b)) => {
                if self.axis.is_none() {
                    return Err(format!(
                        "stage '{}': a body stage needs an axis (x, y or z)",
                        self.stage
                    ));
                }
                if !model.has_body(b) {
                    return Err(format!(
                        "stage '{}': the scene has no body '{b}'",
                        self.stage
                    ));
                }
            }
            _ => {
                return Err(format!(
                    "stage '{}': give exactly one of joint or body",
                    self.stage
                ));
            }
        }
        match (self.min, self.max) {
            (None, None) => Err(format!("stage '{}': give min, max or both", self.stage)),
            (Some(a), Some(b)) if a > b => {
                Err(format!("stage '{}': min {a} is above max {b}", self.stage))
            }
            _ => Ok(()),
        }
    }

    /// Whether the stage holds in the cell's ground truth.
    pub fn holds(&self, cell: &robot_bridge::SimCell) -> bool {
        self.value(cell)
            .is_some_and(|v| self.min.is_none_or(|m| v >= m) && self.max.is_none_or(|m| v <= m))
    }

    /// The ground-truth value the stage is judged on (for reports; never for policies).
    pub fn value(&self, cell: &robot_bridge::SimCell) -> Option<f64> {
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
}

//! The scripted demonstration of a task file: a small program of moves, turns, pushes until
//! contact, leans and gripper actions, that the demonstrator (`drive::Demonstrator`) plays
//! through the teaching hand like a person. Distances in m (base frame), angles in degrees,
//! forces in N, times in s.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// An axis to turn about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnAxis {
    /// The hand's own approach axis (the TCP z axis), about the TCP.
    ToolZ,
    BaseX,
    BaseY,
    BaseZ,
}

/// One step of a demonstration program. Distances in m (base frame), angles in degrees,
/// forces in N, times in s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "do", rename_all = "snake_case", deny_unknown_fields)]
pub enum Step {
    /// Move the hand by `by_m` over `secs`, smoothly.
    Move { by_m: [f64; 3], secs: f64 },
    /// Turn the hand by `deg` about `axis` over `secs`.
    Turn { axis: TurnAxis, deg: f64, secs: f64 },
    /// Open or close the gripper to g and wait `secs` for it.
    Gripper { g: f64, secs: f64 },
    /// Keep still for `secs`.
    Wait { secs: f64 },
    /// Move along `dir` at `speed_m_s` (not pressing meanwhile) until the environment pushes
    /// back with `force_n` (or `max_m` is covered); then keep pressing with `force_n` along `dir`.
    PushUntilContact {
        dir: [f64; 3],
        speed_m_s: f64,
        force_n: f64,
        max_m: f64,
    },
    /// While pressing, turn about `axis` at `speed_deg_s` until the hand gives way along the
    /// press direction by `free_m` (or `max_deg` is reached).
    TurnUntilFree {
        axis: TurnAxis,
        speed_deg_s: f64,
        max_deg: f64,
        free_m: f64,
    },
    /// Stop pressing (the spring relaxes) over `secs`.
    Release { secs: f64 },
    /// While pressing, move by up to `by_m` at `speed_m_s` until the hand gives way along the
    /// press direction by `free_m` (a part sliding on a surface drops into a hole).
    MoveUntilFree {
        by_m: [f64; 3],
        speed_m_s: f64,
        free_m: f64,
    },
    /// Lean on the part with `force_n` along `dir` (ramped over `secs`), on top of any
    /// pressing: a person keeping a part against the side of a hole while pushing it down.
    /// `dir` is in the base frame, or with `in_tool_frame` in the hand's frame (it then turns
    /// with the hand). Force 0 stops leaning.
    Lean {
        dir: [f64; 3],
        force_n: f64,
        secs: f64,
        #[serde(default)]
        in_tool_frame: bool,
    },
}

impl Step {
    /// Checks the numbers, saying which is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive number, not {v}"))
            }
        };
        let dir_ok = |d: &[f64; 3]| {
            let n = Vector3::from(*d).norm();
            if n.is_finite() && n > 1e-9 {
                Ok(())
            } else {
                Err("dir must be a non-zero vector".to_string())
            }
        };
        match self {
            Step::Move { by_m, secs } => {
                if !by_m.iter().all(|x| x.is_finite()) {
                    return Err("by_m must be finite".into());
                }
                pos("secs", *secs)
            }
            Step::Turn { deg, secs, .. } => {
                if !deg.is_finite() {
                    return Err("deg must be finite".into());
                }
                pos("secs", *secs)
            }
            Step::Gripper { g, secs } => {
                if !(0.0..=1.0).contains(g) {
                    return Err(format!("g = {g} is outside [0, 1]"));
                }
                pos("secs", *secs)
            }
            Step::Wait { secs } | Step::Release { secs } => pos("secs", *secs),
            Step::PushUntilContact {
                dir,
                speed_m_s,
                force_n,
                max_m,
            } => {
                dir_ok(dir)?;
                pos("speed_m_s", *speed_m_s)?;
                pos("force_n", *force_n)?;
                pos("max_m", *max_m)
            }
            Step::TurnUntilFree {
                speed_deg_s,
                max_deg,
                free_m,
                ..
            } => {
                pos("speed_deg_s", *speed_deg_s)?;
                pos("max_deg", *max_deg)?;
                pos("free_m", *free_m)
            }
            Step::MoveUntilFree {
                by_m,
                speed_m_s,
                free_m,
            } => {
                dir_ok(by_m)?;
                pos("speed_m_s", *speed_m_s)?;
                pos("free_m", *free_m)
            }
            Step::Lean {
                dir, force_n, secs, ..
            } => {
                dir_ok(dir)?;
                pos("secs", *secs)?;
                if force_n.is_finite() && *force_n >= 0.0 {
                    Ok(())
                } else {
                    Err(format!("force_n must be ≥ 0, not {force_n}"))
                }
            }
        }
    }
}

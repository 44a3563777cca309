//! The safety supervisor: every tick it checks the robot's state and, on any of the stop
//! reasons below, the cell holds its pose until an explicit recovery.
//!
//! Model (`SupervisorConfig`) apart from state (`SupervisorState`). No allocation, no clock:
//! time is the robot's time, passed in.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::robot::ARM_DOF;
use crate::stop::{NonFiniteSource, StopReason};

/// Limits the supervisor enforces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SupervisorConfig {
    /// Hard wrench limit, EE frame, N and N·m; above the controller's `F_m`.
    pub hard_wrench_limit: [f64; 6],
    /// Time constant of the low-pass the hard wrench limit reads the F/T sensor through, s
    /// (0: every raw sample). A collision reflex acts on an estimate, not on one sample: when
    /// a held part meets a ledge, rigid contact stops the arm within one 1 ms step and the
    /// sensor reads that impulse as a single-tick spike far above the contact force. Through
    /// 5 ms one tick counts a fifth, while a sustained force over the limit still stops the
    /// robot within a few time constants (the supervisor's unit tests show both).
    pub wrench_filter_secs: f64,
    /// Workspace box of the TCP, base frame, m: `[min, max]` per axis.
    pub workspace_min_m: [f64; 3],
    /// Upper corner of the workspace box, m.
    pub workspace_max_m: [f64; 3],
    /// Joint position limits from the model, rad.
    pub joint_lower_rad: [f64; ARM_DOF],
    /// Upper joint limits, rad.
    pub joint_upper_rad: [f64; ARM_DOF],
    /// Joint velocity limits from the model, rad/s.
    pub joint_velocity_limit_rad_s: [f64; ARM_DOF],
    /// Stop when a joint is closer than this to a limit, rad.
    pub joint_margin_rad: f64,
    /// Joint speed treated as a sign of numerical blow-up, rad/s (far above Panda's 2.6).
    pub unstable_joint_speed_rad_s: f64,
    /// Longest silence of the setpoint producer while driven (Track or Guided), s.
    pub watchdog_timeout_secs: f64,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            hard_wrench_limit: [40.0, 40.0, 40.0, 10.0, 10.0, 10.0],
            wrench_filter_secs: 0.005,
            workspace_min_m: [-0.9, -0.9, -0.02],
            workspace_max_m: [0.9, 0.9, 1.2],
            joint_lower_rad: [
                -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
            ],
            joint_upper_rad: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
            joint_velocity_limit_rad_s: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
            joint_margin_rad: 0.02,
            unstable_joint_speed_rad_s: 20.0,
            watchdog_timeout_secs: 0.1,
        }
    }
}

impl SupervisorConfig {
    /// Checks the limits, naming the first bad parameter.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: String, value: f64, reason| {
            Err(Error::InvalidParameter {
                name,
                value: value.to_string(),
                reason,
            })
        };
        for (i, x) in self.hard_wrench_limit.iter().enumerate() {
            if !(x.is_finite() && *x > 0.0) {
                return bad(
                    format!("hard_wrench_limit[{i}]"),
                    *x,
                    "must be finite and > 0",
                );
            }
        }
        if !(self.wrench_filter_secs.is_finite() && (0.0..=0.1).contains(&self.wrench_filter_secs))
        {
            return bad(
                "wrench_filter_secs".into(),
                self.wrench_filter_secs,
                "must be within [0, 0.1] s",
            );
        }
        for i in 0..3 {
            let (lo, hi) = (self.workspace_min_m[i], self.workspace_max_m[i]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad(
                    format!("workspace_min_m[{i}]"),
                    lo,
                    "must be finite and below the max",
                );
            }
        }
        for (i, v) in self.joint_velocity_limit_rad_s.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return bad(
                    format!("joint_velocity_limit_rad_s[{i}]"),
                    *v,
                    "must be finite and > 0",
                );
            }
        }
        if !(self.joint_margin_rad.is_finite() && self.joint_margin_rad >= 0.0) {
            return bad(
                "joint_margin_rad".into(),
                self.joint_margin_rad,
                "must be finite and >= 0",
            );
        }
        if !(self.watchdog_timeout_secs.is_finite() && self.watchdog_timeout_secs > 0.0) {
            return bad(
                "watchdog_timeout_secs".into(),
                self.watchdog_timeout_secs,
                "must be finite and > 0",
            );
        }
        Ok(())
    }
}

/// What the supervisor looks at each tick.
#[derive(Debug, Clone, Copy)]
pub struct SupervisorInput<'a> {
    pub time_secs: f64,
    pub q: &'a [f64; ARM_DOF],
    pub dq: &'a [f64; ARM_DOF],
    pub tcp_position_m: &'a [f64; 3],
    pub wrench_ee: &'a [f64; 6],
    /// Whether a setpoint producer is expected to be streaming (Track or Guided).
    pub driven: bool,
    /// Robot time of the last setpoint received.
    pub last_setpoint_secs: f64,
}

/// What the supervisor remembers between ticks: after an explicit recovery outside the
/// workspace or inside a joint's margin, the robot may move back, but not further out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SupervisorState {
    /// Distance outside the workspace box tolerated since recovery, m.
    pub tolerated_workspace_excess_m: Option<f64>,
    /// Per joint, intrusion into the limit margin tolerated since recovery, rad.
    pub tolerated_joint_excess_rad: [Option<f64>; ARM_DOF],
    /// The wrench through `wrench_filter_secs`, and the time of its last sample.
    pub filtered_wrench: Option<([f64; 6], f64)>,
}

/// Slack on the tolerated excess after recovery (noise while moving back), m or rad.
const RECOVERY_SLACK: f64 = 1e-3;

fn workspace_excess_m(cfg: &SupervisorConfig, p: &[f64; 3]) -> f64 {
    let mut sq = 0.0;
    for i in 0..3 {
        let d = (cfg.workspace_min_m[i] - p[i])
            .max(p[i] - cfg.workspace_max_m[i])
            .max(0.0);
        sq += d * d;
    }
    f64::sqrt(sq)
}

fn joint_excess_rad(cfg: &SupervisorConfig, joint: usize, q: f64) -> f64 {
    let lo = cfg.joint_lower_rad[joint] + cfg.joint_margin_rad;
    let hi = cfg.joint_upper_rad[joint] - cfg.joint_margin_rad;
    (lo - q).max(q - hi).max(0.0)
}

impl SupervisorState {
    /// Called on explicit recovery: tolerates the current workspace and joint-limit
    /// violations (so the robot can be moved back), but no worse ones.
    pub fn on_recover(
        &mut self,
        cfg: &SupervisorConfig,
        q: &[f64; ARM_DOF],
        tcp_position_m: &[f64; 3],
    ) {
        let ws = workspace_excess_m(cfg, tcp_position_m);
        self.tolerated_workspace_excess_m = (ws > 0.0).then_some(ws);
        for j in 0..ARM_DOF {
            let e = joint_excess_rad(cfg, j, q[j]);
            self.tolerated_joint_excess_rad[j] = (e > 0.0).then_some(e);
        }
    }
}

/// Checks the state; returns the first stop reason found, in order of severity.
pub fn check(
    cfg: &SupervisorConfig,
    state: &mut SupervisorState,
    input: &SupervisorInput<'_>,
) -> Option<StopReason> {
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(input.q) || !finite(input.dq) {
        return Some(StopReason::NonFinite {
            what: NonFiniteSource::JointState,
        });
    }
    if !finite(input.tcp_position_m) {
        return Some(StopReason::NonFinite {
            what: NonFiniteSource::Pose,
        });
    }
    if !finite(input.wrench_ee) {
        return Some(StopReason::NonFinite {
            what: NonFiniteSource::Wrench,
        });
    }
    let max_speed = input.dq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if max_speed > cfg.unstable_joint_speed_rad_s {
        return Some(StopReason::SimulationUnstable {
            joint_speed_rad_s: max_speed,
        });
    }
    let filtered = match state.filtered_wrench {
        Some((mut f, at)) if cfg.wrench_filter_secs > 0.0 => {
            let dt = (input.time_secs - at).max(0.0);
            let a = (dt / cfg.wrench_filter_secs).min(1.0);
            for (fi, wi) in f.iter_mut().zip(input.wrench_ee) {
                *fi += a * (wi - *fi);
            }
            f
        }
        _ => *input.wrench_ee,
    };
    state.filtered_wrench = Some((filtered, input.time_secs));
    for (axis, value) in filtered.into_iter().enumerate() {
        if value.abs() > cfg.hard_wrench_limit[axis] {
            return Some(StopReason::WrenchOverLimit {
                axis,
                value,
                limit: cfg.hard_wrench_limit[axis],
            });
        }
    }
    let p = input.tcp_position_m;
    let ws = workspace_excess_m(cfg, p);
    match state.tolerated_workspace_excess_m {
        _ if ws == 0.0 => state.tolerated_workspace_excess_m = None,
        Some(t) if ws <= t + RECOVERY_SLACK => state.tolerated_workspace_excess_m = Some(ws.min(t)),
        _ => return Some(StopReason::Workspace { position_m: *p }),
    }
    for joint in 0..ARM_DOF {
        let (lo, hi, q) = (
            cfg.joint_lower_rad[joint],
            cfg.joint_upper_rad[joint],
            input.q[joint],
        );
        let e = joint_excess_rad(cfg, joint, q);
        match state.tolerated_joint_excess_rad[joint] {
            _ if e == 0.0 => state.tolerated_joint_excess_rad[joint] = None,
            Some(t) if e <= t + RECOVERY_SLACK => {
                state.tolerated_joint_excess_rad[joint] = Some(e.min(t))
            }
            _ => {
                return Some(StopReason::JointLimit {
                    joint,
                    q_rad: q,
                    lower_rad: lo,
                    upper_rad: hi,
                });
            }
        }
    }
    for joint in 0..ARM_DOF {
        let (dq, limit) = (input.dq[joint], cfg.joint_velocity_limit_rad_s[joint]);
        if dq.abs() > limit {
            return Some(StopReason::JointVelocity {
                joint,
                dq_rad_s: dq,
                limit_rad_s: limit,
            });
        }
    }
    if input.driven {
        let silence = input.time_secs - input.last_setpoint_secs;
        if silence > cfg.watchdog_timeout_secs {
            return Some(StopReason::Watchdog {
                silence_secs: silence,
                timeout_secs: cfg.watchdog_timeout_secs,
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `wrench_z(k)` for `ticks` 1 ms ticks of a robot at rest mid-workspace; returns
    /// the tick of the first stop, if any.
    fn stops_at(ticks: usize, wrench_z: impl Fn(usize) -> f64) -> Option<(usize, StopReason)> {
        let cfg = SupervisorConfig::default();
        let mut state = SupervisorState::default();
        let q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
        let dq = [0.0; ARM_DOF];
        let p = [0.5, 0.0, 0.3];
        for k in 0..ticks {
            let w = [0.0, 0.0, wrench_z(k), 0.0, 0.0, 0.0];
            let input = SupervisorInput {
                time_secs: k as f64 * 0.001,
                q: &q,
                dq: &dq,
                tcp_position_m: &p,
                wrench_ee: &w,
                driven: false,
                last_setpoint_secs: 0.0,
            };
            if let Some(r) = check(&cfg, &mut state, &input) {
                return Some((k, r));
            }
        }
        None
    }

    #[test]
    fn a_one_tick_contact_impulse_does_not_stop_the_robot() {
        // A single-tick reading of 46 N, as a part meeting a ledge gives, on 3 N of contact.
        assert_eq!(stops_at(100, |k| if k == 50 { 46.0 } else { 3.0 }), None);
    }

    #[test]
    fn a_sustained_force_over_the_hard_limit_stops_it_within_fifteen_milliseconds() {
        let (k, r) = stops_at(100, |k| if k >= 50 { 75.0 } else { 3.0 }).expect("stopped");
        assert!(
            k > 50 && k <= 65,
            "stopped {} ms after the force began",
            k - 50
        );
        assert!(
            matches!(r, StopReason::WrenchOverLimit { axis: 2, value, limit } if value > limit),
            "{r:?}"
        );
    }
}

//! The Cartesian compliant controller of the paper (Sec. V-G), run at 1 kHz.
//!
//! Each tick:
//! 1. **Twist-limited interpolation** (Eq. 1): `Δψ = clamp(log(T*⁻¹ T_BG)^∨, ±V_m Δt)`, the
//!    goal expressed in the frame of the last desired pose `T*`, clamped element-wise.
//! 2. **Wrench-limited scaling** (Eqs. 2–3), element-wise with `ΔF = F_m − |F_obs|`:
//!    - within the limit (`ΔF > 0`): `Δψ* = tanh(|ΔF|) Δψ`, so the step shrinks smoothly
//!      as the observed wrench approaches the limit;
//!    - at or beyond it: `Δψ* = sign(F_obs) tanh(|ΔF|) V_m Δt`, so the desired pose retreats
//!      along the observed wrench, faster the further it is over.
//!
//!    This is the reading we implement: the paper's prose states the inequality backwards
//!    ("when ΔF > 0, i.e. exceed force limits") while its equation has it as above, and only
//!    the equation's reading regulates the force to `F_m`. `F_obs` is the external wrench that
//!    the environment exerts on the end-effector, in the frame of `T*`, so that
//!    `sign(F_obs)` points away from the contact.
//! 3. **Desired pose update**: `T*_t = T*_{t−1} exp(Δψ*^)`.
//! 4. **Operational-space torques**: `τ = Jᵀ(K_p e_pose − K_d V_obs) + τ_dyn + τ_null`, with
//!    `K_p`, `K_d` diagonal in the desired end-effector frame, `e_pose` the position error and
//!    rotation vector from the observed to the desired pose (base frame), `τ_dyn` MuJoCo's bias
//!    forces (gravity, Coriolis, centrifugal) and `τ_null` a posture term in the Jacobian's
//!    null space that keeps the redundant elbow near a reference posture.
//!
//! Model (gains, posture) and state (`T*`) are apart, so the state can be snapshotted.
//! Nothing here allocates, locks or reads a clock.

use nalgebra::{Isometry3, Matrix6, SMatrix, SVector, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use ec_params::Gains;

use crate::math::{Vec6, rotation_error, se3_exp, se3_log};
use crate::robot::ARM_DOF;

/// Control period of the 1 kHz loop, seconds (the paper's Δt).
pub const CONTROL_PERIOD_SECS: f64 = 0.001;

/// Geometric Jacobian of the TCP, base frame, rows `[v; ω]`, one column per arm joint.
pub type Jacobian = SMatrix<f64, 6, ARM_DOF>;
/// A vector over the arm joints.
pub type JointVec = SVector<f64, ARM_DOF>;

/// Null-space posture regulation (not in the paper; needed for a 7-DoF arm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NullSpace {
    /// Posture the elbow is drawn to, rad.
    pub posture_q: [f64; ARM_DOF],
    /// Posture stiffness, N·m/rad.
    pub stiffness: f64,
    /// Joint damping in the null space, N·m·s/rad.
    pub damping: f64,
}

impl Default for NullSpace {
    fn default() -> Self {
        NullSpace {
            posture_q: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
            stiffness: 4.0,
            damping: 0.8,
        }
    }
}

/// What the controller reads each tick.
#[derive(Debug, Clone, Copy)]
pub struct ControllerInput<'a> {
    /// Observed end-effector pose, base frame.
    pub base_from_ee: &'a Isometry3<f64>,
    /// Observed end-effector twist `[v ω]`, base frame.
    pub ee_twist_base: &'a Vec6,
    /// Observed external wrench on the end-effector, EE frame (`F_obs`).
    pub wrench_ee: &'a Vec6,
    /// TCP Jacobian, base frame.
    pub jacobian: &'a Jacobian,
    /// Bias torques `τ_dyn` (gravity + Coriolis), N·m.
    pub bias: &'a JointVec,
    /// Joint positions, rad.
    pub q: &'a JointVec,
    /// Joint velocities, rad/s.
    pub dq: &'a JointVec,
}

/// Mutable state of the controller: the desired pose `T*`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// Desired pose `T*` after the last update, base frame.
    pub base_from_desired: Isometry3<f64>,
    /// The wrench-limited step of the last update `Δψ*`, EE frame (for telemetry).
    pub last_step: [f64; 6],
}

impl ControllerState {
    /// Starts with the desired pose at the observed pose (no jump at start).
    pub fn at(pose: Isometry3<f64>) -> Self {
        ControllerState {
            base_from_desired: pose,
            last_step: [0.0; 6],
        }
    }
}

/// Bumpless gain switching: when a new setpoint brings other gains (a primitive hands over to
/// the next), the desired pose is moved so that the spring force on every axis stays what it
/// was, clamped to the new wrench limit — instead of the old offset suddenly pulling with the
/// new stiffness (a translation primitive's 1 cm offset at 500 N/m is 5 N; at 1000 N/m it would
/// be 10 N until Eq. 2 walks the desired pose back). Axes without stiffness keep their offset.
pub fn rescale_for_gains(
    state: &mut ControllerState,
    base_from_ee: &Isometry3<f64>,
    old: &Gains,
    new: &Gains,
) {
    if old.stiffness == new.stiffness && old.wrench_limit == new.wrench_limit {
        return;
    }
    let e = se3_log(&(base_from_ee.inverse() * state.base_from_desired));
    let mut scaled = Vec6::zeros();
    for i in 0..6 {
        scaled[i] = if new.stiffness[i] > 0.0 {
            let f = (old.stiffness[i] * e[i]).clamp(-new.wrench_limit[i], new.wrench_limit[i]);
            f / new.stiffness[i]
        } else {
            e[i]
        };
    }
    state.base_from_desired = base_from_ee * se3_exp(&scaled);
    state.base_from_desired.rotation.renormalize();
}

/// Eqs. 1–3: one update of the desired pose towards `base_from_goal`.
///
/// Returns the new desired pose. `wrench_ee` is `F_obs` in the frame of the desired pose.
pub fn interpolate_desired(
    state: &mut ControllerState,
    base_from_goal: &Isometry3<f64>,
    wrench_ee: &Vec6,
    gains: &Gains,
) {
    let desired_from_goal = state.base_from_desired.inverse() * base_from_goal;
    let dpsi = se3_log(&desired_from_goal);
    let mut step = Vec6::zeros();
    for i in 0..6 {
        let vmax = gains.twist_limit[i] * CONTROL_PERIOD_SECS;
        let d = dpsi[i].clamp(-vmax, vmax);
        let df = gains.wrench_limit[i] - wrench_ee[i].abs();
        step[i] = if df > 0.0 {
            df.tanh() * d
        } else {
            wrench_ee[i].signum() * df.abs().tanh() * vmax
        };
    }
    state.base_from_desired *= se3_exp(&step);
    state.base_from_desired.rotation.renormalize();
    state.last_step = step.into();
}

/// Eq. 4 plus the null-space posture term: joint torques that pull the end-effector to
/// `base_from_desired` with stiffness `gains.stiffness` and damping `gains.damping`.
pub fn torques(
    base_from_desired: &Isometry3<f64>,
    input: &ControllerInput<'_>,
    gains: &Gains,
    null: &NullSpace,
) -> JointVec {
    let e_pos = base_from_desired.translation.vector - input.base_from_ee.translation.vector;
    let e_rot = rotation_error(&base_from_desired.rotation, &input.base_from_ee.rotation);
    // Diagonal gains act in the desired EE frame: F = R K Rᵀ e, per 3-block.
    let r = base_from_desired.rotation.to_rotation_matrix();
    let rt = r.transpose();
    let v = Vector3::new(
        input.ee_twist_base[0],
        input.ee_twist_base[1],
        input.ee_twist_base[2],
    );
    let w = Vector3::new(
        input.ee_twist_base[3],
        input.ee_twist_base[4],
        input.ee_twist_base[5],
    );
    let (ep_l, er_l, v_l, w_l) = (rt * e_pos, rt * e_rot, rt * v, rt * w);
    let mut f_local = Vector3::zeros();
    let mut t_local = Vector3::zeros();
    for i in 0..3 {
        f_local[i] = gains.stiffness[i] * ep_l[i] - gains.damping[i] * v_l[i];
        t_local[i] = gains.stiffness[i + 3] * er_l[i] - gains.damping[i + 3] * w_l[i];
    }
    let f = r * f_local;
    let t = r * t_local;
    let wrench = Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z);
    let jt = input.jacobian.transpose();
    let task = jt * wrench;

    // Null-space projector N = I − Jᵀ (J Jᵀ + λ²I)⁻¹ J (damped pseudo-inverse).
    let jjt: Matrix6<f64> = input.jacobian * jt + Matrix6::identity() * 1e-4;
    let posture = JointVec::from_fn(|i, _| {
        null.stiffness * (null.posture_q[i] - input.q[i]) - null.damping * input.dq[i]
    });
    let tau_null = match jjt.cholesky() {
        Some(ch) => {
            let x = ch.solve(&(input.jacobian * posture));
            posture - jt * x
        }
        None => JointVec::zeros(),
    };
    task + input.bias + tau_null
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn gains() -> Gains {
        Gains::TABLE_I
    }

    #[test]
    fn free_interpolation_moves_at_the_twist_limit() {
        let mut s = ControllerState::at(Isometry3::identity());
        let goal =
            Isometry3::from_parts(Translation3::new(0.1, 0.0, 0.0), UnitQuaternion::identity());
        let far_from_limit = Vec6::zeros();
        interpolate_desired(&mut s, &goal, &far_from_limit, &gains());
        let moved = s.base_from_desired.translation.x;
        // tanh(5 N) = 0.99991: one tick moves V_m·Δt·tanh(F_m) along x.
        assert!((moved - 0.03e-3 * 5f64.tanh()).abs() < 1e-12, "{moved}");
    }

    #[test]
    fn over_the_limit_the_desired_pose_retreats_along_the_wrench() {
        let mut s = ControllerState::at(Isometry3::identity());
        let goal =
            Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.1), UnitQuaternion::identity());
        // The environment pushes back along −z with 7 N > F_m,z = 5 N.
        let w = Vec6::new(0.0, 0.0, -7.0, 0.0, 0.0, 0.0);
        interpolate_desired(&mut s, &goal, &w, &gains());
        let z = s.base_from_desired.translation.z;
        assert!((z + 2f64.tanh() * 0.03e-3).abs() < 1e-12, "{z}");
    }

    #[test]
    fn near_the_limit_the_step_shrinks() {
        let mut a = ControllerState::at(Isometry3::identity());
        let mut b = a;
        let goal =
            Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.1), UnitQuaternion::identity());
        interpolate_desired(
            &mut a,
            &goal,
            &Vec6::new(0.0, 0.0, -1.0, 0.0, 0.0, 0.0),
            &gains(),
        );
        interpolate_desired(
            &mut b,
            &goal,
            &Vec6::new(0.0, 0.0, -4.9, 0.0, 0.0, 0.0),
            &gains(),
        );
        let (za, zb) = (
            a.base_from_desired.translation.z,
            b.base_from_desired.translation.z,
        );
        assert!(za > 0.0 && zb > 0.0 && zb < 0.15 * za, "{za} {zb}");
    }

    #[test]
    fn rotation_is_limited_per_axis() {
        let mut s = ControllerState::at(Isometry3::identity());
        let goal = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 1.0),
        );
        interpolate_desired(&mut s, &goal, &Vec6::zeros(), &gains());
        let angle = s.base_from_desired.rotation.angle();
        assert!((angle - 0.3e-3 * 2f64.tanh()).abs() < 1e-9, "{angle}");
    }
}

//! Setting up an episode in the simulated cell (between episodes, never mid-task): the arm
//! placed at joint positions or with its TCP at a pose (inverse kinematics), a part put in the
//! hand, fixtures moved.

use nalgebra::{Isometry3, Translation3};

use crate::control::JointVec;
use crate::error::{Error, Result};
use crate::robot::{ARM_DOF, ControlMode, GRIPPER_MAX_OPENING_M};

use super::cell::SimCell;

impl SimCell {
    /// Moves the arm to `q` at rest (between episodes), holding there. Not for use mid-task.
    pub fn teleport(&mut self, q: &[f64; ARM_DOF]) -> Result<()> {
        if q.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidCommand {
                field: "q",
                reason: "must be finite".into(),
            });
        }
        {
            let qpos = self.data.qpos_mut();
            for i in 0..ARM_DOF {
                qpos[self.layout.arm_qpos[i]] = q[i];
            }
        }
        self.data.qvel_mut().fill(0.0);
        self.data.forward();
        self.sense();
        self.hold_here();
        self.mode = ControlMode::Hold;
        Ok(())
    }

    /// Places the arm at rest with its TCP at `target` (damped least-squares inverse
    /// kinematics from the current posture, drawn to the null-space posture), holding there.
    /// For setting up an episode, not mid-task. Errors when the pose is out of reach.
    pub fn place_ee(&mut self, target: &Isometry3<f64>) -> Result<()> {
        if !crate::math::pose_is_finite(target) {
            return Err(Error::InvalidCommand {
                field: "target",
                reason: "pose must be finite".into(),
            });
        }
        // Homotopy: walk the target from the current pose to the goal in small steps, so the
        // joints follow a continuous path instead of jumping into a poor local solution.
        let start = self.state.base_from_ee;
        let mut q = self.state.q;
        let mut err = f64::INFINITY;
        const STAGES: usize = 60;
        for stage in 1..=STAGES {
            let a = stage as f64 / STAGES as f64;
            let goal = Isometry3::from_parts(
                Translation3::from(start.translation.vector.lerp(&target.translation.vector, a)),
                start.rotation.slerp(&target.rotation, a),
            );
            let iterations = if stage == STAGES { 1500 } else { 15 };
            for _ in 0..iterations {
                self.teleport(&q)?;
                let pose = self.state.base_from_ee;
                let ep = goal.translation.vector - pose.translation.vector;
                let er = crate::math::rotation_error(&goal.rotation, &pose.rotation);
                let e = nalgebra::Vector6::new(ep.x, ep.y, ep.z, er.x, er.y, er.z);
                err = ep.norm() + 0.1 * er.norm();
                if err < 1e-7 {
                    break;
                }
                let j = self.jacobian;
                let jjt = j * j.transpose() + nalgebra::Matrix6::identity() * 1e-4;
                let Some(ch) = jjt.cholesky() else { break };
                let task = j.transpose() * ch.solve(&e);
                let posture =
                    JointVec::from_fn(|i, _| 0.2 * (self.config.null_space.posture_q[i] - q[i]));
                let null = posture - j.transpose() * ch.solve(&(j * posture));
                for i in 0..ARM_DOF {
                    let (lo, hi) = (
                        self.layout.arm_range_rad[i][0] + 0.05,
                        self.layout.arm_range_rad[i][1] - 0.05,
                    );
                    q[i] = (q[i] + (task[i] + null[i]).clamp(-0.2, 0.2)).clamp(lo, hi);
                }
            }
        }
        self.teleport(&q)?;
        // Within half a millimetre (rotation counted at 0.1 m per rad).
        if err > 5e-4 {
            return Err(Error::InvalidCommand {
                field: "target",
                reason: format!("pose out of reach (closest {err:.4} m away)"),
            });
        }
        Ok(())
    }

    /// Starts an episode with `body` (a free body of the scene) held in the hand: placed at
    /// `tcp_from_body` relative to the TCP, the fingers at `width_m` around it and commanded
    /// closed, so that they grip it. Its weight stays in the F/T reading until the sensor is
    /// tared (`Command::Tare`), as on a real arm. The paper's assumption of a part firmly grasped at start.
    pub fn grasp_at_start(
        &mut self,
        body: &str,
        tcp_from_body: &Isometry3<f64>,
        width_m: f64,
    ) -> Result<()> {
        let bad = |reason: String| Error::InvalidCommand {
            field: "grasped",
            reason,
        };
        if !(0.0..=GRIPPER_MAX_OPENING_M).contains(&width_m) {
            return Err(bad(format!(
                "width {width_m} m is outside the gripper's 0–0.08 m"
            )));
        }
        let (_, qadr, dadr) = self.free_body(body).map_err(bad)?;
        let pose = self.state.base_from_ee * tcp_from_body;
        let t = pose.translation.vector;
        let q = pose.rotation.quaternion();
        let (f0, f1) = (self.layout.finger_qpos[0], self.layout.finger_qpos[1]);
        {
            let qpos = self.data.qpos_mut();
            qpos[qadr..qadr + 7].copy_from_slice(&[t.x, t.y, t.z, q.w, q.i, q.j, q.k]);
            qpos[f0] = 0.5 * width_m;
            qpos[f1] = 0.5 * width_m;
        }
        self.data.qvel_mut()[dadr..dadr + 6].fill(0.0);
        self.gripper_g = 0.0;
        self.data.forward();
        self.sense();
        self.hold_here();
        Ok(())
    }

    /// Puts `body` (a free body of the scene) at `base_from_body` at rest, for setting up a
    /// scene (a part lying on the table, half in a hole). Errors when it is not a free body.
    pub fn place_free_body(&mut self, body: &str, base_from_body: &Isometry3<f64>) -> Result<()> {
        let bad = |reason: String| Error::InvalidCommand {
            field: "body",
            reason,
        };
        if !crate::math::pose_is_finite(base_from_body) {
            return Err(bad("pose must be finite".into()));
        }
        let (_, qadr, dadr) = self.free_body(body).map_err(bad)?;
        let t = base_from_body.translation.vector;
        let q = base_from_body.rotation.quaternion();
        self.data.qpos_mut()[qadr..qadr + 7].copy_from_slice(&[t.x, t.y, t.z, q.w, q.i, q.j, q.k]);
        self.data.qvel_mut()[dadr..dadr + 6].fill(0.0);
        self.data.forward();
        self.sense();
        Ok(())
    }

    /// The body id and the `qpos` and `qvel` addresses of the free joint of `body`.
    fn free_body(&self, body: &str) -> std::result::Result<(usize, usize, usize), String> {
        let m = self.data.model();
        let id = m
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, body)
            .ok_or_else(|| format!("no body '{body}' in the scene"))?;
        let jnt = m.body_jntadr()[id];
        let free =
            jnt >= 0 && m.jnt_type()[jnt as usize] == mujoco_rs::prelude::MjtJoint::mjJNT_FREE;
        if !free {
            return Err(format!("body '{body}' has no free joint"));
        }
        Ok((
            id,
            m.jnt_qposadr()[jnt as usize] as usize,
            m.jnt_dofadr()[jnt as usize] as usize,
        ))
    }

    /// Puts a scene joint (a hinge or a slide of a fixture: a lock's plug, a drawer) at `q` (rad
    /// or m), at rest, for setting up an episode. Errors when the joint is not in the scene, is
    /// not a hinge or a slide, or `q` is outside its range.
    pub fn set_joint_position(&mut self, joint: &str, q: f64) -> Result<()> {
        let bad = |reason: String| Error::InvalidCommand {
            field: "joint",
            reason,
        };
        if !q.is_finite() {
            return Err(bad(format!("joint '{joint}': the position must be finite")));
        }
        let m = self.data.model();
        let id = m
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_JOINT, joint)
            .ok_or_else(|| bad(format!("no joint '{joint}' in the scene")))?;
        use mujoco_rs::prelude::MjtJoint;
        let kind = m.jnt_type()[id];
        if kind != MjtJoint::mjJNT_HINGE && kind != MjtJoint::mjJNT_SLIDE {
            return Err(bad(format!("joint '{joint}' is not a hinge or a slide")));
        }
        if m.jnt_limited()[id] {
            let [lo, hi] = m.jnt_range()[id];
            if q < lo || q > hi {
                return Err(bad(format!(
                    "joint '{joint}': {q} is outside its range [{lo}, {hi}]"
                )));
            }
        }
        let (qa, da) = (m.jnt_qposadr()[id] as usize, m.jnt_dofadr()[id] as usize);
        self.data.qpos_mut()[qa] = q;
        self.data.qvel_mut()[da] = 0.0;
        self.data.forward();
        self.sense();
        Ok(())
    }

    /// Moves a mocap body (a fixture such as a board or a cabinet) to `base_from_body`, for
    /// setting up an episode. Errors when the body is not a mocap body.
    pub fn set_fixture_pose(&mut self, body: &str, base_from_body: &Isometry3<f64>) -> Result<()> {
        let bad = |reason: String| Error::InvalidCommand {
            field: "fixture",
            reason,
        };
        if !crate::math::pose_is_finite(base_from_body) {
            return Err(bad("pose must be finite".into()));
        }
        let m = self.data.model();
        let id = m
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, body)
            .ok_or_else(|| bad(format!("no body '{body}' in the scene")))?;
        let mocap = m.body_mocapid()[id];
        if mocap < 0 {
            return Err(bad(format!(
                "body '{body}' is not a mocap body (mocap=\"true\")"
            )));
        }
        let t = base_from_body.translation.vector;
        let q = base_from_body.rotation.quaternion();
        self.data.mocap_pos_mut()[mocap as usize] = [t.x, t.y, t.z];
        self.data.mocap_quat_mut()[mocap as usize] = [q.w, q.i, q.j, q.k];
        self.data.forward();
        self.sense();
        Ok(())
    }
}

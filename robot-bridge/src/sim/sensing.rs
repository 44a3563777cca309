//! What the simulated robot senses each tick: joint state, the TCP pose, twist and Jacobian,
//! the wrist F/T reading compensated for the hand's weight, turned into the environment's
//! wrench on the end-effector and read through the sensor model (`ft_sensor`), the gripper
//! reading.

use mujoco_rs::mujoco_c::mj_jacSite;
use nalgebra::{Isometry3, Translation3, Vector3};

use crate::control::JointVec;
use crate::math::quat_from_mj_mat;
use crate::robot::{ARM_DOF, GRIPPER_MAX_OPENING_M, GripperReading, GripperState};

use super::cell::SimCell;

impl SimCell {
    /// Reads sensors into `self.state` and the TCP Jacobian. Requires mj_step1 (or forward).
    pub(super) fn sense(&mut self) {
        let l = &self.layout;
        let nv = l.nv;
        {
            let m: *const _ = self.data.model().ffi();
            let d: *const _ = self.data.ffi();
            // SAFETY: jacp/jacr hold 3·nv doubles, as mj_jacSite writes; tcp_site is a valid
            // site id of this model (resolved at load); positions are current after mj_step1.
            unsafe {
                mj_jacSite(
                    m,
                    d,
                    self.jacp.as_mut_ptr(),
                    self.jacr.as_mut_ptr(),
                    l.tcp_site as i32,
                )
            };
        }
        for c in 0..ARM_DOF {
            let dof = l.arm_dof[c];
            for r in 0..3 {
                self.jacobian[(r, c)] = self.jacp[r * nv + dof];
                self.jacobian[(r + 3, c)] = self.jacr[r * nv + dof];
            }
        }
        let qpos = self.data.qpos();
        let qvel = self.data.qvel();
        let s = &mut self.state;
        s.time_secs = self.data.time();
        for i in 0..ARM_DOF {
            s.q[i] = qpos[l.arm_qpos[i]];
            s.dq[i] = qvel[l.arm_dof[i]];
        }
        let dq = JointVec::from_column_slice(&s.dq);
        let twist = self.jacobian * dq;
        s.ee_twist_base = twist.into();

        let tcp_p = self.data.site_xpos()[l.tcp_site];
        let tcp_r = quat_from_mj_mat(&self.data.site_xmat()[l.tcp_site]);
        s.base_from_ee =
            Isometry3::from_parts(Translation3::new(tcp_p[0], tcp_p[1], tcp_p[2]), tcp_r);

        // F/T: MuJoCo's force/torque sensors report the wrench the parent (link 7) exerts on
        // the hand subtree, in the sensor site frame (checked: a hanging hand reads +m·g up).
        // The hand's own weight is compensated from its model (as Franka's configured
        // end-effector load is); what else hangs in the hand stays in the reading until a tare.
        // The true environment wrench about the TCP, turned into the EE frame, goes through the
        // sensor model (noise, offset, drift, tare, 20 ms estimate: `ft_sensor`).
        let sd = self.data.sensordata();
        let ft_p = self.data.site_xpos()[l.ft_site];
        let ft_r = quat_from_mj_mat(&self.data.site_xmat()[l.ft_site]);
        let f_site = Vector3::new(sd[l.force_adr], sd[l.force_adr + 1], sd[l.force_adr + 2]);
        let t_site = Vector3::new(sd[l.torque_adr], sd[l.torque_adr + 1], sd[l.torque_adr + 2]);
        let model = self.data.model();
        let g = model.opt().gravity;
        let weight = Vector3::new(g[0], g[1], g[2]) * model.body_subtreemass()[l.hand_body];
        let com = self.data.subtree_com()[l.hand_body];
        let com = Vector3::new(com[0], com[1], com[2]);
        let p_site = Vector3::new(ft_p[0], ft_p[1], ft_p[2]);
        let lever = com - p_site;
        // Statics of the hand: F_parent + m·g + F_ext = 0 (torques about the site alike).
        let f_parent = ft_r * f_site;
        let t_parent = ft_r * t_site;
        let f_ext = -f_parent - weight;
        let t_ext_site = -t_parent - lever.cross(&weight);
        let p_tcp = s.base_from_ee.translation.vector;
        let t_ext_tcp = t_ext_site + (p_site - p_tcp).cross(&f_ext);
        let r_inv = tcp_r.inverse();
        let f_ee = r_inv * f_ext;
        let t_ee = r_inv * t_ext_tcp;
        let truth = [f_ee.x, f_ee.y, f_ee.z, t_ee.x, t_ee.y, t_ee.z];
        let tared = self.ft.read(&truth, s.time_secs, &mut s.raw_wrench_ee);
        let e = *self.ft.estimate();
        s.wrench_ee = e;
        let f_b = tcp_r * Vector3::new(e[0], e[1], e[2]);
        let t_b = tcp_r * Vector3::new(e[3], e[4], e[5]);
        s.wrench_base = [f_b.x, f_b.y, f_b.z, t_b.x, t_b.y, t_b.z];
        if tared {
            let t = self.ft.tare();
            self.emit(crate::runtime::CellEventKind::Tared {
                force_n: [t[0], t[1], t[2]],
            });
        }
        let s = &mut self.state;

        let opening = qpos[l.finger_qpos[0]] + qpos[l.finger_qpos[1]];
        let speed = qvel[l.finger_dof[0]].abs() + qvel[l.finger_dof[1]].abs();
        let target = GRIPPER_MAX_OPENING_M * self.gripper_g;
        let state = if speed > 0.01 {
            GripperState::Moving
        } else if opening > target + 0.003 {
            GripperState::Holding
        } else if self.gripper_g < 0.02 {
            GripperState::Closed
        } else {
            GripperState::Open
        };
        s.gripper = GripperReading {
            opening_m: opening,
            g: (opening / GRIPPER_MAX_OPENING_M).clamp(0.0, 1.0),
            command_g: self.gripper_g,
            state,
        };
        s.mode = self.mode;
        s.stop = self.stop;
        s.base_from_desired = self.controller.base_from_desired;
        s.base_from_goal = self.goal;
    }
}

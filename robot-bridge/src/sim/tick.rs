//! The simulated cell as a [`Robot`]: commands, the 1 ms tick (sense, supervise, control,
//! step), stops and holds, and recovery of the physics from a bad state.

use mujoco_rs::mujoco_c::mj_forward;
use mujoco_rs::prelude::MjtWarning;
use nalgebra::Vector3;

use crate::control::{self, ControllerInput, ControllerState, JointVec, SupervisorInput};
use crate::error::Result;
use crate::math::Vec6;
use crate::robot::{
    ARM_DOF, CameraFrame, Command, ControlMode, GRIPPER_MAX_OPENING_M, Robot, RobotState,
};
use crate::runtime::{CellEvent, CellEventKind};
use crate::stop::{NonFiniteSource, StopReason};

use super::camera::WRIST_CAMERA;
use super::cell::{SimCell, SimFault};

impl SimCell {
    /// Steps MuJoCo once with the given arm torques and no sensing, supervisor or controller
    /// (raw stepping, for benchmarks: replaying a run's torques measures MuJoCo alone).
    pub fn step_raw(&mut self, tau: &[f64; ARM_DOF]) {
        let ctrl = self.data.ctrl_mut();
        for i in 0..ARM_DOF {
            ctrl[self.layout.arm_actuator[i]] = tau[i];
        }
        self.data.step();
    }

    pub(super) fn emit(&self, kind: CellEventKind) {
        self.events.force_push(CellEvent {
            time_secs: self.state.time_secs,
            kind,
        });
    }

    pub(super) fn set_mode(&mut self, to: ControlMode) {
        if self.mode != to {
            let from = self.mode;
            self.mode = to;
            self.emit(CellEventKind::ModeChanged { from, to });
        }
    }

    pub(super) fn hold_here(&mut self) {
        let pose = self.state.base_from_ee;
        self.controller = ControllerState::at(pose);
        self.goal = pose;
        self.hand_target = pose;
    }

    pub(super) fn halt(&mut self, reason: StopReason) {
        self.stop = Some(reason);
        self.ignored_reported = false;
        self.hold_here();
        self.gains = self.profile.gains;
        self.gains.damping = self.config.stop_damping;
        let from = self.mode;
        self.mode = ControlMode::Stopped;
        self.emit(CellEventKind::Stopped { stop: reason });
        if from != ControlMode::Stopped {
            self.emit(CellEventKind::ModeChanged {
                from,
                to: ControlMode::Stopped,
            });
        }
    }

    /// Puts the physics back to the last state that passed the supervisor.
    pub(super) fn restore_snapshot(&mut self) {
        let t = self.snapshot_time;
        self.data.qpos_mut().copy_from_slice(&self.snapshot_qpos);
        self.data.qvel_mut().copy_from_slice(&self.snapshot_qvel);
        self.data.qacc_warmstart_mut().fill(0.0);
        self.data.ctrl_mut().fill(0.0);
        self.data.set_time(t);
        let (m, d) = self.raw();
        // SAFETY: `m` and `d` come from the same live MjData; mj_forward reads the model and
        // writes only inside the data's own buffers.
        unsafe { mj_forward(m, d) };
    }

    pub(super) fn raw(
        &mut self,
    ) -> (
        *const mujoco_rs::mujoco_c::mjModel,
        *mut mujoco_rs::mujoco_c::mjData,
    ) {
        let m: *const _ = self.data.model().ffi();
        // SAFETY: we only hand the pointer to MuJoCo functions that keep the data consistent.
        let d: *mut _ = unsafe { self.data.ffi_mut() };
        (m, d)
    }

    pub(super) fn apply_fault(&mut self) {
        if let Some(fault) = self.pending_fault.take() {
            let dof = self.layout.arm_dof[1];
            match fault {
                SimFault::NanJointVelocity => self.data.qvel_mut()[dof] = f64::NAN,
                SimFault::JointKick => self.data.qvel_mut()[dof] = 50.0,
                SimFault::HugeJointVelocity => self.data.qvel_mut()[dof] = 1e12,
            }
        }
    }

    pub(super) fn take_snapshot(&mut self) {
        self.snapshot_qpos.copy_from_slice(self.data.qpos());
        self.snapshot_qvel.copy_from_slice(self.data.qvel());
        self.snapshot_time = self.data.time();
    }

    /// Whether MuJoCo warned of bad positions, velocities or accelerations since the last
    /// call (it then resets the simulation itself, so the snapshot must be restored).
    pub(super) fn physics_warned(&mut self) -> bool {
        let w = self.data.warning();
        let n = [
            MjtWarning::mjWARN_BADQPOS,
            MjtWarning::mjWARN_BADQVEL,
            MjtWarning::mjWARN_BADQACC,
        ]
        .iter()
        .map(|k| w[*k as usize].number)
        .sum::<i32>();
        let warned = n != self.physics_warnings;
        self.physics_warnings = n;
        warned
    }

    /// Whether the physics state holds a NaN or infinity (checked before MuJoCo sees it).
    pub(super) fn state_is_finite(&self) -> bool {
        self.data
            .qpos()
            .iter()
            .chain(self.data.qvel())
            .all(|x| x.is_finite())
    }
}

impl Robot for SimCell {
    fn state(&self) -> &RobotState {
        &self.state
    }

    fn command(&mut self, command: &Command) -> Result<()> {
        command.validate()?;
        if let Command::Tare { window_secs } = command {
            // Allowed while stopped: taring moves nothing.
            return self.ft.start_tare(*window_secs);
        }
        let now = self.state.time_secs;
        if self.mode == ControlMode::Stopped {
            match command {
                Command::Recover => {
                    self.stop = None;
                    let p = self.state.base_from_ee.translation.vector;
                    self.supervisor.on_recover(
                        &self.config.supervisor,
                        &self.state.q,
                        &[p.x, p.y, p.z],
                    );
                    self.hold_here();
                    self.gains = self.profile.gains;
                    self.mode = ControlMode::Hold;
                    self.emit(CellEventKind::Recovered);
                    self.emit(CellEventKind::ModeChanged {
                        from: ControlMode::Stopped,
                        to: ControlMode::Hold,
                    });
                }
                Command::EStop => {}
                _ if !self.ignored_reported => {
                    self.ignored_reported = true;
                    self.emit(CellEventKind::CommandIgnoredWhileStopped);
                }
                _ => {}
            }
            return Ok(());
        }
        match command {
            Command::Setpoint(sp) => {
                if self.mode != ControlMode::Track {
                    // Start interpolating from where the arm is, not from a stale desired pose.
                    self.controller = ControllerState::at(self.state.base_from_ee);
                } else {
                    control::rescale_for_gains(
                        &mut self.controller,
                        &self.state.base_from_ee,
                        &self.gains,
                        &sp.gains,
                    );
                }
                self.goal = sp.base_from_goal;
                self.gains = sp.gains;
                self.last_setpoint_secs = now;
                self.set_mode(ControlMode::Track);
            }
            Command::Guide { base_from_hand } => {
                self.hand_target = *base_from_hand;
                self.last_setpoint_secs = now;
                self.set_mode(ControlMode::Guided);
            }
            Command::Hold => {
                self.hold_here();
                self.gains = self.profile.gains;
                self.set_mode(ControlMode::Hold);
            }
            Command::Gripper { g } => {
                self.gripper_g = *g;
                self.emit(CellEventKind::GripperCommanded { g: *g });
            }
            Command::EStop => self.halt(StopReason::EStop),
            Command::Recover | Command::Tare { .. } => {}
        }
        Ok(())
    }

    fn tick(&mut self) {
        self.apply_fault();
        // A NaN must be caught before mj_step1: MuJoCo would reset the whole simulation.
        let corrupt_before = !self.state_is_finite();
        if corrupt_before {
            self.restore_snapshot();
        }
        self.data.step1();
        let warned = self.physics_warned();
        if warned && !corrupt_before {
            self.restore_snapshot();
            self.data.step1();
        }
        let started = std::time::Instant::now();
        self.sense();
        if let Some(tap) = &self.pose_tap {
            tap.publish(self.data.qpos(), self.data.time());
        }

        if corrupt_before && self.mode != ControlMode::Stopped {
            self.halt(StopReason::NonFinite {
                what: NonFiniteSource::JointState,
            });
        } else if warned && self.mode != ControlMode::Stopped {
            let speed = self.state.dq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            self.halt(StopReason::SimulationUnstable {
                joint_speed_rad_s: speed,
            });
        } else if self.mode != ControlMode::Stopped {
            let driven = matches!(self.mode, ControlMode::Track | ControlMode::Guided);
            let s = &self.state;
            let input = SupervisorInput {
                time_secs: s.time_secs,
                q: &s.q,
                dq: &s.dq,
                tcp_position_m: &[
                    s.base_from_ee.translation.x,
                    s.base_from_ee.translation.y,
                    s.base_from_ee.translation.z,
                ],
                wrench_ee: &s.raw_wrench_ee,
                driven,
                last_setpoint_secs: self.last_setpoint_secs,
            };
            if let Some(reason) =
                control::check(&self.config.supervisor, &mut self.supervisor, &input)
            {
                if matches!(
                    reason,
                    StopReason::NonFinite { .. } | StopReason::SimulationUnstable { .. }
                ) {
                    self.restore_snapshot();
                    self.data.step1();
                    self.sense();
                }
                self.halt(reason);
            }
        }

        let l = &self.layout;
        let s = &self.state;
        let q = JointVec::from_column_slice(&s.q);
        let dq = JointVec::from_column_slice(&s.dq);
        let mut bias = JointVec::zeros();
        let qfrc_bias = self.data.qfrc_bias();
        for i in 0..ARM_DOF {
            bias[i] = qfrc_bias[l.arm_dof[i]];
        }
        let twist = Vec6::from_column_slice(&s.ee_twist_base);
        let wrench = Vec6::from_column_slice(&s.raw_wrench_ee);
        let tau = if self.mode == ControlMode::Guided {
            // Gravity compensation; the person's spring pulls link 7 (above the F/T sensor).
            let (f, t) =
                self.config
                    .hand
                    .wrench(&self.hand_target, &s.base_from_ee, &s.ee_twist_base);
            let com = self.data.xipos()[l.link7_body];
            let lever = s.base_from_ee.translation.vector - Vector3::new(com[0], com[1], com[2]);
            let t_com = t + lever.cross(&f);
            self.data.xfrc_applied_mut()[l.link7_body] = [f.x, f.y, f.z, t_com.x, t_com.y, t_com.z];
            self.controller = ControllerState::at(self.state.base_from_ee);
            self.goal = self.state.base_from_ee;
            bias - dq * self.config.guided_joint_damping
        } else {
            self.data.xfrc_applied_mut()[l.link7_body] = [0.0; 6];
            if self.mode != ControlMode::Stopped {
                // Stopped holds the stop pose exactly; every other mode interpolates (Eqs. 1-3).
                control::interpolate_desired(
                    &mut self.controller,
                    &self.goal,
                    &wrench,
                    &self.gains,
                );
            }
            let input = ControllerInput {
                base_from_ee: &s.base_from_ee,
                ee_twist_base: &twist,
                wrench_ee: &wrench,
                jacobian: &self.jacobian,
                bias: &bias,
                q: &q,
                dq: &dq,
            };
            control::torques(
                &self.controller.base_from_desired,
                &input,
                &self.gains,
                &self.config.null_space,
            )
        };

        let finite = tau.iter().all(|x| x.is_finite());
        let ctrl = self.data.ctrl_mut();
        for i in 0..ARM_DOF {
            ctrl[self.layout.arm_actuator[i]] = if finite { tau[i] } else { 0.0 };
        }
        let finger = 0.5 * GRIPPER_MAX_OPENING_M * self.gripper_g;
        ctrl[self.layout.finger_actuator[0]] = finger;
        ctrl[self.layout.finger_actuator[1]] = finger;
        if !finite && self.mode != ControlMode::Stopped {
            self.halt(StopReason::NonFinite {
                what: NonFiniteSource::Torque,
            });
        }
        self.state.tau_cmd = tau.into();
        self.state.base_from_desired = self.controller.base_from_desired;
        self.state.base_from_goal = self.goal;
        self.state.mode = self.mode;
        self.state.stop = self.stop;
        if self.mode != ControlMode::Stopped {
            self.take_snapshot();
        }
        self.control_ns = started.elapsed().as_nanos() as u64;
        self.data.step2();
    }

    fn camera_frame(&mut self) -> Result<CameraFrame> {
        let mut view = self.named_camera(WRIST_CAMERA, crate::render::WRIST_SIZE_PX)?;
        view.extra_light = self.extra_light;
        Ok(self.render(&view)?)
    }
}

//! The MuJoCo backend of [`Robot`]: the simulated Panda cell.
//!
//! One [`Robot::tick`] is one 1 ms physics step, split as MuJoCo's `mj_step1` (kinematics,
//! velocities, bias forces, for the current state), then sensing, the safety supervisor and the
//! compliant controller, then `mj_step2` (forces, integration). The F/T reading is the one
//! computed at the end of the previous step: a 1 ms sensor latency, as on hardware.
//!
//! Every buffer the tick touches is allocated in [`SimCell::new`].

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crossbeam_queue::ArrayQueue;
use mujoco_rs::mujoco_c::{mj_forward, mj_jacSite};
use mujoco_rs::prelude::{MjData, MjModel, MjtWarning};
use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::controller::{self, ControllerInput, ControllerState, Jacobian, JointVec, NullSpace};
use crate::error::{Error, Result};
use crate::events::{CellEvent, CellEventKind};
use crate::math::{Vec6, quat_from_mj_mat};
use crate::params::{self, Gains, Profile};
use crate::robot::{
    ARM_DOF, CameraFrame, Command, ControlMode, GRIPPER_MAX_OPENING_M, GripperReading,
    GripperState, Robot, RobotState,
};
use crate::scene::{self, CellLayout};
use crate::supervisor::{
    self, NonFiniteSource, StopReason, SupervisorConfig, SupervisorInput, SupervisorState,
};
use crate::teaching_hand::HandSpring;

/// Capacity of the cell's event queue; the oldest event is dropped when nobody reads.
pub const EVENT_QUEUE_CAPACITY: usize = 1024;

/// The Franka "ready" posture, rad.
pub const HOME_Q: [f64; ARM_DOF] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// How the simulated cell is built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellConfig {
    /// MJCF scene that includes the robot.
    pub scene: PathBuf,
    /// Name of the parameter profile (see [`params::PROFILES`]).
    pub profile: String,
    /// Joint positions at start, rad.
    pub initial_q: [f64; ARM_DOF],
    /// Gripper opening at start, g ∈ [0, 1].
    pub initial_gripper_g: f64,
    /// Safety limits; `hard_wrench_limit` is taken from the profile.
    pub supervisor: SupervisorConfig,
    /// Null-space posture term.
    pub null_space: NullSpace,
    /// The kinesthetic teaching hand's spring.
    pub hand: HandSpring,
    /// Joint damping applied in guided (gravity-compensation) mode, N·m·s/rad.
    pub guided_joint_damping: f64,
    /// Cartesian damping while stopped, EE frame, N·s/m and N·m·s/rad: near critical, so the
    /// arm comes to rest quickly after a collision instead of ringing on Table I's light `K_d`.
    pub stop_damping: [f64; 6],
}

impl CellConfig {
    /// A cell on `scene` with the `default` profile (Table I), at the ready posture.
    pub fn new(scene: impl Into<PathBuf>) -> Self {
        CellConfig {
            scene: scene.into(),
            profile: "default".into(),
            initial_q: HOME_Q,
            initial_gripper_g: 1.0,
            supervisor: SupervisorConfig::default(),
            null_space: NullSpace::default(),
            hand: HandSpring::default(),
            guided_joint_damping: 0.3,
            stop_damping: [60.0, 60.0, 60.0, 5.0, 5.0, 5.0],
        }
    }
}

/// Faults that tests inject into the simulation to exercise the supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimFault {
    /// Writes NaN into a joint velocity, as a diverged integrator would.
    NanJointVelocity,
    /// Kicks a joint to a speed no Panda reaches, as an unstable contact would.
    JointKick,
}

/// The simulated Panda cell.
pub struct SimCell {
    data: MjData<Box<MjModel>>,
    layout: CellLayout,
    config: CellConfig,
    profile: Profile,
    /// Gains in force: the profile's, or the last setpoint's.
    gains: Gains,
    controller: ControllerState,
    goal: Isometry3<f64>,
    mode: ControlMode,
    stop: Option<StopReason>,
    hand_target: Isometry3<f64>,
    gripper_g: f64,
    last_setpoint_secs: f64,
    state: RobotState,
    events: Arc<ArrayQueue<CellEvent>>,
    jacp: Vec<f64>,
    jacr: Vec<f64>,
    jacobian: Jacobian,
    snapshot_qpos: Vec<f64>,
    snapshot_qvel: Vec<f64>,
    snapshot_time: f64,
    physics_warnings: i32,
    supervisor: SupervisorState,
    pending_fault: Option<SimFault>,
    /// A load held in the hand whose weight the F/T tare removes (mass kg, centre of mass in
    /// the TCP frame m), as Franka's configured load: set by `grasp_at_start`.
    payload: Option<(f64, Vector3<f64>)>,
    /// Whether the first command ignored since the last stop was reported.
    ignored_reported: bool,
    /// Wall time of the last tick's control section (sense, supervise, control), ns. Deadline
    /// accounting only: no control decision reads the clock.
    control_ns: u64,
}

impl std::fmt::Debug for SimCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimCell")
            .field("scene", &self.layout.scene_path)
            .field("mode", &self.mode)
            .field("time_secs", &self.state.time_secs)
            .finish_non_exhaustive()
    }
}

impl SimCell {
    /// Loads the scene, places the arm at `initial_q` and holds there.
    pub fn new(config: CellConfig) -> Result<Self> {
        let profile = *params::profile(&config.profile)?;
        profile.validate()?;
        let mut supervisor_cfg = config.supervisor;
        supervisor_cfg.hard_wrench_limit = profile.hard_wrench_limit;
        supervisor_cfg.validate()?;
        if !(0.0..=1.0).contains(&config.initial_gripper_g) {
            return Err(Error::InvalidParameter {
                name: "initial_gripper_g".into(),
                value: config.initial_gripper_g.to_string(),
                reason: "must lie in [0, 1]",
            });
        }
        let (model, layout) = scene::load(&config.scene)?;
        for i in 0..ARM_DOF {
            supervisor_cfg.joint_lower_rad[i] = layout.arm_range_rad[i][0];
            supervisor_cfg.joint_upper_rad[i] = layout.arm_range_rad[i][1];
            supervisor_cfg.joint_velocity_limit_rad_s[i] = layout.arm_velocity_limit_rad_s[i];
        }
        let nv = layout.nv;
        let mut data = MjData::new(Box::new(model));
        {
            let qpos = data.qpos_mut();
            for i in 0..ARM_DOF {
                qpos[layout.arm_qpos[i]] = config.initial_q[i];
            }
            for i in 0..2 {
                qpos[layout.finger_qpos[i]] =
                    0.5 * GRIPPER_MAX_OPENING_M * config.initial_gripper_g;
            }
        }
        data.forward();
        // Start as if the controller had been holding already: gravity-compensating torques,
        // so that the first F/T reading is not that of an arm in free fall.
        for i in 0..ARM_DOF {
            let bias = data.qfrc_bias()[layout.arm_dof[i]];
            data.ctrl_mut()[layout.arm_actuator[i]] = bias;
        }
        for i in 0..2 {
            data.ctrl_mut()[layout.finger_actuator[i]] =
                0.5 * GRIPPER_MAX_OPENING_M * config.initial_gripper_g;
        }
        data.forward();
        let nq = data.qpos().len();
        let mut cell = SimCell {
            snapshot_qpos: data.qpos().to_vec(),
            snapshot_qvel: vec![0.0; nv],
            snapshot_time: 0.0,
            data,
            config: CellConfig {
                supervisor: supervisor_cfg,
                ..config
            },
            profile,
            gains: profile.gains,
            controller: ControllerState::at(Isometry3::identity()),
            goal: Isometry3::identity(),
            mode: ControlMode::Hold,
            stop: None,
            hand_target: Isometry3::identity(),
            gripper_g: 0.0,
            last_setpoint_secs: 0.0,
            state: empty_state(),
            events: Arc::new(ArrayQueue::new(EVENT_QUEUE_CAPACITY)),
            jacp: vec![0.0; 3 * nv],
            jacr: vec![0.0; 3 * nv],
            jacobian: Jacobian::zeros(),
            physics_warnings: 0,
            supervisor: SupervisorState::default(),
            pending_fault: None,
            ignored_reported: false,
            payload: None,
            control_ns: 0,
            layout,
        };
        debug_assert_eq!(cell.snapshot_qpos.len(), nq);
        cell.gripper_g = cell.config.initial_gripper_g;
        cell.sense();
        let pose = cell.state.base_from_ee;
        cell.controller = ControllerState::at(pose);
        cell.goal = pose;
        cell.hand_target = pose;
        cell.sense();
        Ok(cell)
    }

    /// The layout of the loaded scene.
    pub fn layout(&self) -> &CellLayout {
        &self.layout
    }

    /// The configuration the cell runs with (supervisor limits as in force).
    pub fn config(&self) -> &CellConfig {
        &self.config
    }

    /// The parameter profile in force.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// Gains in force (profile defaults, or those of the last setpoint).
    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    /// The queue the cell writes its events to.
    pub fn events(&self) -> Arc<ArrayQueue<CellEvent>> {
        Arc::clone(&self.events)
    }

    /// Switches to a named profile. An unknown name changes nothing.
    pub fn set_profile(&mut self, name: &str) -> Result<()> {
        let profile = *params::profile(name)?;
        profile.validate()?;
        self.profile = profile;
        self.gains = profile.gains;
        self.config.profile = name.to_string();
        self.config.supervisor.hard_wrench_limit = profile.hard_wrench_limit;
        Ok(())
    }

    /// Replaces the gains in force. Invalid gains (NaN, negative) change nothing.
    pub fn set_gains(&mut self, gains: Gains) -> Result<()> {
        gains.validate()?;
        self.gains = gains;
        Ok(())
    }

    /// Replaces the supervisor's limits. Invalid limits change nothing.
    pub fn set_supervisor(&mut self, cfg: SupervisorConfig) -> Result<()> {
        cfg.validate()?;
        self.config.supervisor = cfg;
        Ok(())
    }

    /// Loads another scene into a new cell with the same settings; on error this cell is
    /// untouched and the caller keeps using it.
    pub fn with_scene(&self, scene: &Path) -> Result<SimCell> {
        let mut cfg = self.config.clone();
        cfg.scene = scene.to_path_buf();
        SimCell::new(cfg)
    }

    /// Injects a simulated fault (tests of the supervisor).
    pub fn inject_fault(&mut self, fault: SimFault) {
        self.pending_fault = Some(fault);
    }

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
    /// closed, so that they grip it; its weight is tared from the F/T reading from then on (a
    /// configured load). The paper's assumption of a part firmly grasped at start.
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
        let m = self.data.model();
        let id = m
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, body)
            .ok_or_else(|| bad(format!("no body '{body}' in the scene")))?;
        let jnt = m.body_jntadr()[id];
        let free =
            jnt >= 0 && m.jnt_type()[jnt as usize] == mujoco_rs::prelude::MjtJoint::mjJNT_FREE;
        if !free {
            return Err(bad(format!("body '{body}' has no free joint")));
        }
        let (qadr, dadr) = (
            m.jnt_qposadr()[jnt as usize] as usize,
            m.jnt_dofadr()[jnt as usize] as usize,
        );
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
        let mass = self.data.model().body_mass()[id];
        let ipos = self.data.model().body_ipos()[id];
        let com_tcp = tcp_from_body * nalgebra::Point3::new(ipos[0], ipos[1], ipos[2]);
        self.payload = Some((mass, com_tcp.coords));
        self.data.forward();
        self.sense();
        self.hold_here();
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

    /// Ground truth for diagnosing scenes, never for policies: the active contacts as
    /// (geom, geom, normal force N), named where the geoms have names (else `body/#id`).
    pub fn ground_truth_contacts(&self) -> Vec<(String, String, f64)> {
        let m = self.data.model();
        let name = |g: i32| {
            let g = g.max(0) as usize;
            m.id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, g)
                .map(str::to_string)
                .unwrap_or_else(|| {
                    let b = m.geom_bodyid()[g].max(0) as usize;
                    let body = m
                        .id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, b)
                        .unwrap_or("?");
                    format!("{body}/#{g}")
                })
        };
        self.data
            .contact()
            .iter()
            .enumerate()
            .map(|(i, c)| {
                (
                    name(c.geom[0]),
                    name(c.geom[1]),
                    self.data.contact_force(i)[0],
                )
            })
            .collect()
    }

    /// Ground truth for success checks, never for policies: a joint's position (rad or m, the
    /// first coordinate of its `qpos`).
    pub fn ground_truth_joint_position(&self, joint: &str) -> Option<f64> {
        let id = self
            .data
            .model()
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_JOINT, joint)?;
        let adr = self.data.model().jnt_qposadr()[id] as usize;
        self.data.qpos().get(adr).copied()
    }

    /// Ground truth for success checks and experiments, never for policies: a body's pose.
    pub fn ground_truth_body_pose(&self, body: &str) -> Option<Isometry3<f64>> {
        let id = self
            .data
            .model()
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, body)?;
        let p = self.data.xpos()[id];
        let q = self.data.xquat()[id];
        Some(Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[0], q[1], q[2], q[3],
            )),
        ))
    }

    /// Wall time the last tick spent sensing, supervising and computing torques, ns
    /// (everything but MuJoCo's own step).
    pub fn last_control_ns(&self) -> u64 {
        self.control_ns
    }

    /// Steps MuJoCo once with the given arm torques and no sensing, supervisor or controller
    /// (raw stepping, for benchmarks: replaying a run's torques measures MuJoCo alone).
    pub fn step_raw(&mut self, tau: &[f64; ARM_DOF]) {
        let ctrl = self.data.ctrl_mut();
        for i in 0..ARM_DOF {
            ctrl[self.layout.arm_actuator[i]] = tau[i];
        }
        self.data.step();
    }

    fn emit(&self, kind: CellEventKind) {
        self.events.force_push(CellEvent {
            time_secs: self.state.time_secs,
            kind,
        });
    }

    fn set_mode(&mut self, to: ControlMode) {
        if self.mode != to {
            let from = self.mode;
            self.mode = to;
            self.emit(CellEventKind::ModeChanged { from, to });
        }
    }

    fn hold_here(&mut self) {
        let pose = self.state.base_from_ee;
        self.controller = ControllerState::at(pose);
        self.goal = pose;
        self.hand_target = pose;
    }

    fn halt(&mut self, reason: StopReason) {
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
    fn restore_snapshot(&mut self) {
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

    fn raw(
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

    /// Reads sensors into `self.state` and the TCP Jacobian. Requires mj_step1 (or forward).
    fn sense(&mut self) {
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
        // the hand subtree, in the sensor site frame (checked: a hanging hand reads +m·g up). Tare the hand's weight from the model (as Franka's
        // load compensation does) and turn it into the environment's wrench on the EE, about
        // the TCP.
        let sd = self.data.sensordata();
        let ft_p = self.data.site_xpos()[l.ft_site];
        let ft_r = quat_from_mj_mat(&self.data.site_xmat()[l.ft_site]);
        let f_site = Vector3::new(sd[l.force_adr], sd[l.force_adr + 1], sd[l.force_adr + 2]);
        let t_site = Vector3::new(sd[l.torque_adr], sd[l.torque_adr + 1], sd[l.torque_adr + 2]);
        let model = self.data.model();
        let mass = model.body_subtreemass()[l.hand_body];
        let g = model.opt().gravity;
        let weight = Vector3::new(g[0], g[1], g[2]) * mass;
        let com = self.data.subtree_com()[l.hand_body];
        let p_site = Vector3::new(ft_p[0], ft_p[1], ft_p[2]);
        let lever = Vector3::new(com[0], com[1], com[2]) - p_site;
        // Statics of the hand subtree: F_parent + m·g + F_ext = 0 (torques about the site alike).
        let f_parent = ft_r * f_site;
        let t_parent = ft_r * t_site;
        let mut f_ext = -f_parent - weight;
        let mut t_ext_site = -t_parent - lever.cross(&weight);
        if let Some((m, com_tcp)) = self.payload {
            // The configured load: its weight at its centre of mass is not the environment's.
            let w = Vector3::new(g[0], g[1], g[2]) * m;
            let com = Isometry3::from_parts(Translation3::new(tcp_p[0], tcp_p[1], tcp_p[2]), tcp_r)
                * nalgebra::Point3::from(com_tcp);
            f_ext += w;
            t_ext_site += (com.coords - p_site).cross(&w);
        }
        let p_tcp = s.base_from_ee.translation.vector;
        let t_ext_tcp = t_ext_site + (p_site - p_tcp).cross(&f_ext);
        s.wrench_base = [
            f_ext.x,
            f_ext.y,
            f_ext.z,
            t_ext_tcp.x,
            t_ext_tcp.y,
            t_ext_tcp.z,
        ];
        let r_inv = tcp_r.inverse();
        let f_ee = r_inv * f_ext;
        let t_ee = r_inv * t_ext_tcp;
        s.wrench_ee = [f_ee.x, f_ee.y, f_ee.z, t_ee.x, t_ee.y, t_ee.z];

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

    fn apply_fault(&mut self) {
        if let Some(fault) = self.pending_fault.take() {
            let dof = self.layout.arm_dof[1];
            match fault {
                SimFault::NanJointVelocity => self.data.qvel_mut()[dof] = f64::NAN,
                SimFault::JointKick => self.data.qvel_mut()[dof] = 50.0,
            }
        }
    }

    fn take_snapshot(&mut self) {
        self.snapshot_qpos.copy_from_slice(self.data.qpos());
        self.snapshot_qvel.copy_from_slice(self.data.qvel());
        self.snapshot_time = self.data.time();
    }

    /// Whether MuJoCo warned of bad positions, velocities or accelerations since the last
    /// call (it then resets the simulation itself, so the snapshot must be restored).
    fn physics_warned(&mut self) -> bool {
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
    fn state_is_finite(&self) -> bool {
        self.data
            .qpos()
            .iter()
            .chain(self.data.qvel())
            .all(|x| x.is_finite())
    }
}

fn empty_state() -> RobotState {
    RobotState {
        time_secs: 0.0,
        q: [0.0; ARM_DOF],
        dq: [0.0; ARM_DOF],
        tau_cmd: [0.0; ARM_DOF],
        base_from_ee: Isometry3::identity(),
        ee_twist_base: [0.0; 6],
        wrench_ee: [0.0; 6],
        wrench_base: [0.0; 6],
        gripper: GripperReading {
            opening_m: 0.0,
            g: 0.0,
            command_g: 0.0,
            state: GripperState::Open,
        },
        mode: ControlMode::Hold,
        stop: None,
        base_from_desired: Isometry3::identity(),
        base_from_goal: Isometry3::identity(),
    }
}

impl Robot for SimCell {
    fn state(&self) -> &RobotState {
        &self.state
    }

    fn command(&mut self, command: &Command) -> Result<()> {
        command.validate()?;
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
                    crate::controller::rescale_for_gains(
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
            Command::Recover => {}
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
                wrench_ee: &s.wrench_ee,
                driven,
                last_setpoint_secs: self.last_setpoint_secs,
            };
            if let Some(reason) =
                supervisor::check(&self.config.supervisor, &mut self.supervisor, &input)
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
        let wrench = Vec6::from_column_slice(&s.wrench_ee);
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
                controller::interpolate_desired(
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
            controller::torques(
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
        Err(Error::NoCamera(
            "wrist camera rendering is not part of this build yet",
        ))
    }
}

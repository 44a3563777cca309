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
use mujoco_rs::prelude::{MjData, MjModel};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use ec_params::{Gains, Profile};

use super::ft_sensor::{FtSensor, SensorModel};
use super::scene::{self, CellLayout};
use super::teaching_hand::HandSpring;
use crate::control::{ControllerState, Jacobian, NullSpace, SupervisorConfig, SupervisorState};
use crate::error::{Error, Result};
use crate::robot::{
    ARM_DOF, ControlMode, GRIPPER_MAX_OPENING_M, GripperReading, GripperState, RobotState,
};
use crate::runtime::CellEvent;
use crate::stop::StopReason;

/// Capacity of the cell's event queue; the oldest event is dropped when nobody reads.
pub const EVENT_QUEUE_CAPACITY: usize = 1024;

/// The Franka "ready" posture, rad.
pub const HOME_Q: [f64; ARM_DOF] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// How the simulated cell is built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellConfig {
    /// MJCF scene that includes the robot.
    pub scene: PathBuf,
    /// Name of the parameter profile (see [`ec_params::PROFILES`]).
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
    /// How the wrist F/T sensor errs (ideal by default; episodes of tasks use
    /// [`SensorModel::wrist`]).
    pub sensor: SensorModel,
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
            sensor: SensorModel::IDEAL,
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
    /// Writes a joint velocity beyond any physical value (1e12 rad/s, finite): MuJoCo's own
    /// checks catch it inside its step, warn and reset the simulation.
    HugeJointVelocity,
}

/// The simulated Panda cell.
pub struct SimCell {
    pub(super) data: MjData<Box<MjModel>>,
    pub(super) layout: CellLayout,
    pub(super) config: CellConfig,
    pub(super) profile: Profile,
    /// Gains in force: the profile's, or the last setpoint's.
    pub(super) gains: Gains,
    pub(super) controller: ControllerState,
    pub(super) goal: Isometry3<f64>,
    pub(super) mode: ControlMode,
    pub(super) stop: Option<StopReason>,
    pub(super) hand_target: Isometry3<f64>,
    pub(super) gripper_g: f64,
    pub(super) last_setpoint_secs: f64,
    pub(super) state: RobotState,
    pub(super) events: Arc<ArrayQueue<CellEvent>>,
    pub(super) jacp: Vec<f64>,
    pub(super) jacr: Vec<f64>,
    pub(super) jacobian: Jacobian,
    pub(super) snapshot_qpos: Vec<f64>,
    pub(super) snapshot_qvel: Vec<f64>,
    pub(super) snapshot_time: f64,
    pub(super) physics_warnings: i32,
    pub(super) supervisor: SupervisorState,
    pub(super) pending_fault: Option<SimFault>,
    /// The wrist F/T sensor: its errors, tare and 20 ms estimate.
    pub(super) ft: FtSensor,
    /// Whether the first command ignored since the last stop was reported.
    pub(super) ignored_reported: bool,
    /// Wall time of the last tick's control section (sense, supervise, control), ns. Deadline
    /// accounting only: no control decision reads the clock.
    pub(super) control_ns: u64,
    /// The renderer of this cell's model, opened at the first frame asked for.
    pub(super) renderer: Option<Box<crate::render::Renderer>>,
    /// Whether the wrist camera's frames are lit by the extra light too.
    pub(super) extra_light: bool,
    /// Where the tick publishes the joint positions for viewers, once one was made.
    pub(super) pose_tap: Option<std::sync::Arc<super::camera::PoseTap>>,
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
        let profile = *ec_params::profile(&config.profile)?;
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
        let ft = FtSensor::new(config.sensor)?;
        let (model, layout) = scene::load_scene(&config.scene)?;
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
            ft,
            control_ns: 0,
            renderer: None,
            extra_light: false,
            pose_tap: None,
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
        let profile = *ec_params::profile(name)?;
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

    /// The F/T sensor model the cell reads with.
    pub fn sensor(&self) -> &SensorModel {
        self.ft.model()
    }

    /// Whether a tare of the F/T sensor is being measured (`Command::Tare`).
    pub fn taring(&self) -> bool {
        self.ft.taring()
    }

    /// Wall time the last tick spent sensing, supervising and computing torques, ns
    /// (everything but MuJoCo's own step).
    pub fn last_control_ns(&self) -> u64 {
        self.control_ns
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
        raw_wrench_ee: [0.0; 6],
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

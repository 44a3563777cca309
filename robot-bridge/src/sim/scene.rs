//! Loading an MJCF scene and finding the robot's parts in it by name.
//!
//! Arm joints are looked up through `jnt_qposadr`/`jnt_dofadr` (free bodies in task scenes
//! shift the state arrays). Errors name the file and what is wrong with it.

use std::path::{Path, PathBuf};

use mujoco_rs::prelude::{MjModel, MjtObjBase};

use crate::error::{Error, Result};
use crate::robot::ARM_DOF;

/// Where the cell's parts live in MuJoCo's arrays. Computed once per model.
#[derive(Debug, Clone, PartialEq)]
pub struct CellLayout {
    /// The scene file the model came from.
    pub scene_path: PathBuf,
    /// `qpos` address of each arm joint.
    pub arm_qpos: [usize; ARM_DOF],
    /// `qvel` (dof) address of each arm joint.
    pub arm_dof: [usize; ARM_DOF],
    /// Actuator index of each arm torque motor.
    pub arm_actuator: [usize; ARM_DOF],
    /// Joint position range of each arm joint, rad.
    pub arm_range_rad: [[f64; 2]; ARM_DOF],
    /// Joint velocity limit of each arm joint, rad/s (custom numeric `joint_velocity_limits`).
    pub arm_velocity_limit_rad_s: [f64; ARM_DOF],
    /// `qpos` addresses of the left and right finger.
    pub finger_qpos: [usize; 2],
    /// `qvel` addresses of the fingers.
    pub finger_dof: [usize; 2],
    /// Actuator indices of the fingers.
    pub finger_actuator: [usize; 2],
    /// Site id of the TCP.
    pub tcp_site: usize,
    /// Site id of the F/T sensor frame.
    pub ft_site: usize,
    /// Body id of link 7 (where the teaching hand pulls, above the F/T sensor).
    pub link7_body: usize,
    /// Body id of the hand (below the F/T sensor).
    pub hand_body: usize,
    /// `sensordata` address of the 3-axis force reading.
    pub force_adr: usize,
    /// `sensordata` address of the 3-axis torque reading.
    pub torque_adr: usize,
    /// Degrees of freedom of the whole model.
    pub nv: usize,
}

/// Loads and compiles an MJCF scene, resolving the robot's parts.
pub fn load_scene(path: &Path) -> Result<(MjModel, CellLayout)> {
    let unreadable = |reason: String| Error::SceneUnreadable {
        path: path.to_path_buf(),
        reason,
    };
    let meta = std::fs::metadata(path).map_err(|e| unreadable(e.to_string()))?;
    if !meta.is_file() {
        return Err(unreadable("not a file".into()));
    }
    // MuJoCo's XML loader keeps process-wide state (the last parsed model), so loads are one
    // at a time; simulating separate models on separate threads is safe.
    static LOADING: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let model = {
        let _one_at_a_time = LOADING.lock().unwrap_or_else(|p| p.into_inner());
        route_mujoco_messages();
        MjModel::from_xml(path)
    }
    .map_err(|e| Error::SceneInvalid {
        path: path.to_path_buf(),
        reason: describe_load_error(e),
    })?;
    let layout = resolve(&model, path)?;
    Ok((model, layout))
}

/// Sends MuJoCo's warnings and errors to the `log` crate (and from there to the program's
/// `tracing` subscriber) instead of MuJoCo's default, which prints them and appends them to
/// `MUJOCO_LOG.TXT` in whatever folder the process runs in. Called under the load lock, before
/// the process's first model exists.
fn route_mujoco_messages() {
    static ROUTED: std::sync::Once = std::sync::Once::new();
    ROUTED.call_once(|| {
        // SAFETY: this runs under the load lock before the first model of the process is
        // loaded, so no other thread is using MuJoCo (every simulation needs a model, and
        // every model comes through `load_scene`).
        unsafe { mujoco_rs::logging::install_logging_hook() };
    });
}

/// The names in a compiled scene that task files may refer to.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SceneNames {
    pub joints: Vec<String>,
    /// Each joint's range (rad or m) where it is limited, in the order of `joints`.
    pub joint_limits: Vec<Option<[f64; 2]>>,
    pub bodies: Vec<String>,
}

impl SceneNames {
    pub fn has_joint(&self, name: &str) -> bool {
        self.joints.iter().any(|j| j == name)
    }
    /// The range of joint `name`: `None` when the scene has no such joint, `Some(None)` when
    /// it is not limited.
    pub fn joint_range(&self, name: &str) -> Option<Option<[f64; 2]>> {
        let k = self.joints.iter().position(|j| j == name)?;
        Some(self.joint_limits.get(k).copied().flatten())
    }
    pub fn has_body(&self, name: &str) -> bool {
        self.bodies.iter().any(|b| b == name)
    }
}

/// Loads a scene like [`load_scene`] (same checks and errors) and lists its joint and body names.
pub fn inspect_scene(path: &Path) -> Result<SceneNames> {
    let (model, _) = load_scene(path)?;
    let names = |kind: MjtObjBase, count: usize| -> Vec<String> {
        (0..count)
            .filter_map(|i| model.id_to_name(kind, i).map(str::to_string))
            .collect()
    };
    let njnt = model.ffi().njnt as usize;
    Ok(SceneNames {
        joints: names(MjtObjBase::mjOBJ_JOINT, njnt),
        joint_limits: (0..njnt)
            .map(|j| model.jnt_limited()[j].then(|| model.jnt_range()[j]))
            .collect(),
        bodies: names(MjtObjBase::mjOBJ_BODY, model.ffi().nbody as usize),
    })
}

fn describe_load_error(e: mujoco_rs::error::MjModelError) -> String {
    match e {
        mujoco_rs::error::MjModelError::LoadFailed(msg) => msg.trim().to_string(),
        other => format!("{other:?}"),
    }
}

fn resolve(model: &MjModel, path: &Path) -> Result<CellLayout> {
    let find = |kind: MjtObjBase, label: &'static str, name: &str| {
        model
            .name_to_id(kind, name)
            .ok_or_else(|| Error::SceneMissing {
                path: path.to_path_buf(),
                kind: label,
                name: name.to_string(),
            })
    };
    let qposadr = model.jnt_qposadr();
    let dofadr = model.jnt_dofadr();
    let range = model.jnt_range();
    let mut arm_qpos = [0; ARM_DOF];
    let mut arm_dof = [0; ARM_DOF];
    let mut arm_actuator = [0; ARM_DOF];
    let mut arm_range_rad = [[0.0; 2]; ARM_DOF];
    for i in 0..ARM_DOF {
        let j = find(MjtObjBase::mjOBJ_JOINT, "joint", &format!("joint{}", i + 1))?;
        arm_qpos[i] = qposadr[j] as usize;
        arm_dof[i] = dofadr[j] as usize;
        arm_range_rad[i] = range[j];
        arm_actuator[i] = find(
            MjtObjBase::mjOBJ_ACTUATOR,
            "actuator",
            &format!("torque{}", i + 1),
        )?;
    }
    let mut finger_qpos = [0; 2];
    let mut finger_dof = [0; 2];
    let mut finger_actuator = [0; 2];
    for (i, name) in ["finger_left", "finger_right"].iter().enumerate() {
        let j = find(MjtObjBase::mjOBJ_JOINT, "joint", name)?;
        finger_qpos[i] = qposadr[j] as usize;
        finger_dof[i] = dofadr[j] as usize;
        finger_actuator[i] = find(MjtObjBase::mjOBJ_ACTUATOR, "actuator", name)?;
    }
    let numeric = find(
        MjtObjBase::mjOBJ_NUMERIC,
        "custom numeric",
        "joint_velocity_limits",
    )?;
    let adr = model.numeric_adr()[numeric] as usize;
    let size = model.numeric_size()[numeric] as usize;
    if size != ARM_DOF {
        return Err(Error::SceneInvalid {
            path: path.to_path_buf(),
            reason: format!(
                "custom numeric joint_velocity_limits has {size} values, needs {ARM_DOF}"
            ),
        });
    }
    let mut arm_velocity_limit_rad_s = [0.0; ARM_DOF];
    arm_velocity_limit_rad_s.copy_from_slice(&model.numeric_data()[adr..adr + ARM_DOF]);
    let sensor_adr = model.sensor_adr();
    let force = find(MjtObjBase::mjOBJ_SENSOR, "sensor", "ft_force")?;
    let torque = find(MjtObjBase::mjOBJ_SENSOR, "sensor", "ft_torque")?;
    let timestep = model.opt().timestep;
    if (timestep - crate::control::CONTROL_PERIOD_SECS).abs() > 1e-12 {
        return Err(Error::SceneInvalid {
            path: path.to_path_buf(),
            reason: format!("option timestep is {timestep} s; the 1 kHz cell needs 0.001"),
        });
    }
    Ok(CellLayout {
        scene_path: path.to_path_buf(),
        arm_qpos,
        arm_dof,
        arm_actuator,
        arm_range_rad,
        arm_velocity_limit_rad_s,
        finger_qpos,
        finger_dof,
        finger_actuator,
        tcp_site: find(MjtObjBase::mjOBJ_SITE, "site", "tcp")?,
        ft_site: find(MjtObjBase::mjOBJ_SITE, "site", "ft")?,
        link7_body: find(MjtObjBase::mjOBJ_BODY, "body", "link7")?,
        hand_body: find(MjtObjBase::mjOBJ_BODY, "body", "hand")?,
        force_adr: sensor_adr[force] as usize,
        torque_adr: sensor_adr[torque] as usize,
        nv: model.ffi().nv as usize,
    })
}

//! The task file format and its loader.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::script::Step;
use super::style::StyleRanges;
use super::success::SuccessStage;

/// Errors loading a task: each names the file and what is wrong in it.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("{path}: {reason}")]
    Unreadable { path: String, reason: String },
    /// TOML syntax or an unknown/missing/mistyped field (the message has line and column).
    #[error("{path}: {reason}")]
    Invalid { path: String, reason: String },
    /// No task of that name loaded from the folder: `known` lists the tasks that did, and
    /// `failed` the loader's error for each folder that did not (one per line).
    #[error("no task '{name}' in {root} (tasks: {known}){failed}")]
    NoSuchTask {
        root: String,
        name: String,
        known: String,
        failed: String,
    },
    /// The folder named like the task asked for holds a task file that does not load.
    #[error("task '{name}' does not load: {error}")]
    DoesNotLoad { name: String, error: Box<TaskError> },
    /// A field that parses but makes no sense; `field` is its path in the file.
    #[error("{path}: {field}: {reason}")]
    Field {
        path: String,
        field: String,
        reason: String,
    },
}

/// Initial conditions and their perturbation distributions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Arm joint positions, rad (defaults to the ready posture).
    #[serde(default)]
    pub q: Option<[f64; 7]>,
    /// Where the TCP starts (reached by inverse kinematics from `q`), base frame.
    #[serde(default)]
    pub start_pose: Option<StartPose>,
    /// A part held in the hand at the start (the paper assumes a firm grasp).
    #[serde(default)]
    pub grasped: Option<Grasped>,
    /// Where the fixtures may stand: a rigid shift of the listed mocap bodies (and free parts
    /// standing in them) together.
    #[serde(default)]
    pub fixture_offset: Option<FixtureOffset>,
    /// Gripper opening g ∈ [0, 1].
    #[serde(default = "one")]
    pub gripper_g: f64,
    /// The start pose is rotated by U(−r, r) about each of the three axes, degrees (the paper's
    /// 15°); 0 for no perturbation.
    #[serde(default)]
    pub start_rotation_deg: f64,
}

/// A part in the hand at the start: a free body of the scene, where it sits relative to the
/// TCP (position m, roll-pitch-yaw degrees), and the finger opening around it, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grasped {
    pub body: String,
    pub tcp_from_body: StartPose,
    pub width_m: f64,
}

/// The perturbation of the fixtures' pose: the listed mocap bodies move together by
/// U(−xy_m, xy_m) along x and y, turn by U(−yaw_deg, yaw_deg) about the vertical through
/// the first one and tilt by U(−tilt_deg, tilt_deg) about the base's x and y through it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixtureOffset {
    pub bodies: Vec<String>,
    #[serde(default)]
    pub xy_m: f64,
    #[serde(default)]
    pub yaw_deg: f64,
    #[serde(default)]
    pub tilt_deg: f64,
}

/// A pose in a task file: position in m, orientation as roll-pitch-yaw in degrees
/// (R = Rz(yaw)·Ry(pitch)·Rx(roll)), base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    pub position_m: [f64; 3],
    pub rpy_deg: [f64; 3],
}

impl StartPose {
    /// As an isometry.
    pub fn isometry(&self) -> nalgebra::Isometry3<f64> {
        let [r, p, y] = self.rpy_deg.map(f64::to_radians);
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::from(nalgebra::Vector3::from(self.position_m)),
            nalgebra::UnitQuaternion::from_euler_angles(r, p, y),
        )
    }
}

fn one() -> f64 {
    1.0
}

/// One variant of a task: its own scene and success predicate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    pub name: String,
    /// Scene file, relative to the task folder.
    pub scene: PathBuf,
    #[serde(default)]
    pub description: String,
    /// Success stages in order (e.g. insertion, completion), evaluated on ground truth.
    pub success: Vec<SuccessStage>,
    /// Scene joints that do not start where the scene puts them: each rests anywhere in its
    /// range, drawn per trial (a lock's plug its spring does not turn all the way home).
    #[serde(default)]
    pub joint_rest: Vec<JointRest>,
}

/// Where a scene joint (a hinge) rests at the start: at U(`deg[0]`, `deg[1]`) degrees, drawn
/// from the trial's seed; within the joint's range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointRest {
    pub joint: String,
    pub deg: [f64; 2],
}

/// The scripted demonstration of a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Demo {
    /// The variant the demonstration is given on.
    pub variant: String,
    /// Standard deviation of the person's hand jitter, m.
    #[serde(default = "default_jitter")]
    pub jitter_m: f64,
    pub steps: Vec<Step>,
    /// The ranges the demonstration's style is drawn from when `--style` names none
    /// (default: the program as written).
    #[serde(default)]
    pub style: StyleRanges,
}

fn default_jitter() -> f64 {
    0.0003
}

/// A task file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Parameter profile (see `ec_params::PROFILES`).
    #[serde(default = "default_profile")]
    pub profile: String,
    pub initial: Initial,
    pub variants: Vec<Variant>,
    pub demo: Demo,
    /// Scripted corrections: what a technician shows when a run stops with a correction
    /// request, for tests and evaluations (`studio correct`).
    #[serde(default)]
    pub corrections: Vec<ScriptedCorrection>,
}

/// A technician's correction as a program, played from the state a run failed in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptedCorrection {
    /// Its name (what `studio correct --correction` and the API's `script` take).
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The steps, from where the robot holds; `move_to_fixture` steps allowed.
    pub steps: Vec<Step>,
}

fn default_profile() -> String {
    "default".into()
}

/// A loaded task: the file's content and where it lives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Task {
    #[serde(flatten)]
    pub file: TaskFile,
    /// The task folder.
    pub dir: PathBuf,
}

impl Task {
    /// The scripted correction named `name`; the error lists the known ones.
    pub fn correction(&self, name: &str) -> Result<&ScriptedCorrection, TaskError> {
        self.file
            .corrections
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| TaskError::Field {
                path: self.dir.join("task.toml").display().to_string(),
                field: "corrections".into(),
                reason: format!(
                    "no scripted correction '{name}'; known: {}",
                    if self.file.corrections.is_empty() {
                        "none".to_string()
                    } else {
                        self.file
                            .corrections
                            .iter()
                            .map(|c| c.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    }
                ),
            })
    }

    /// The variant named `name`; the error lists the known ones.
    pub fn variant(&self, name: &str) -> Result<&Variant, TaskError> {
        self.file
            .variants
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| TaskError::Field {
                path: self.dir.join("task.toml").display().to_string(),
                field: "variants".into(),
                reason: format!(
                    "no variant '{name}'; known: {}",
                    self.file
                        .variants
                        .iter()
                        .map(|v| v.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// The scene file of a variant.
    pub fn scene(&self, variant: &Variant) -> PathBuf {
        self.dir.join(&variant.scene)
    }
}

/// Loads `dir/task.toml` and checks it: the profile exists, every variant's scene compiles
/// with the robot in it, every success stage names a joint or body of that scene, the demo's
/// variant exists.
pub fn load_task(dir: &Path) -> Result<Task, TaskError> {
    let path = dir.join("task.toml");
    let name = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| TaskError::Unreadable {
        path: name.clone(),
        reason: e.to_string(),
    })?;
    let file: TaskFile = toml::from_str(&text).map_err(|e| TaskError::Invalid {
        path: name.clone(),
        reason: e.to_string(),
    })?;
    let field = |field: String, reason: String| TaskError::Field {
        path: name.clone(),
        field,
        reason,
    };
    robot_bridge::profile(&file.profile).map_err(|e| field("profile".into(), e.to_string()))?;
    if !(0.0..=1.0).contains(&file.initial.gripper_g) {
        return Err(field(
            "initial.gripper_g".into(),
            "must lie in [0, 1]".into(),
        ));
    }
    if !(0.0..=45.0).contains(&file.initial.start_rotation_deg) {
        return Err(field(
            "initial.start_rotation_deg".into(),
            "must lie in [0, 45] degrees".into(),
        ));
    }
    if file.variants.is_empty() {
        return Err(field(
            "variants".into(),
            "a task needs at least one variant".into(),
        ));
    }
    let mut names = BTreeSet::new();
    for (i, v) in file.variants.iter().enumerate() {
        if !names.insert(v.name.as_str()) {
            return Err(field(
                format!("variants[{i}].name"),
                format!("'{}' is used twice", v.name),
            ));
        }
        if v.success.is_empty() {
            return Err(field(
                format!("variants[{i}].success"),
                format!("variant '{}' has no success predicate", v.name),
            ));
        }
        let scene = dir.join(&v.scene);
        let model = robot_bridge::sim::inspect_scene(&scene)
            .map_err(|e| field(format!("variants[{i}].scene"), e.to_string()))?;
        if let Some(f) = &file.initial.fixture_offset {
            for b in &f.bodies {
                if !model.has_body(b) {
                    return Err(field(
                        format!("variants[{i}].scene"),
                        format!("has no fixture body '{b}'"),
                    ));
                }
            }
        }
        for (k, r) in v.joint_rest.iter().enumerate() {
            let at = format!("variants[{i}].joint_rest[{k}]");
            let Some(limits) = model.joint_range(&r.joint) else {
                return Err(field(at, format!("the scene has no joint '{}'", r.joint)));
            };
            let [lo, hi] = r.deg;
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(field(
                    format!("{at}.deg"),
                    format!(
                        "[{lo}, {hi}] is not a range: two finite numbers, the first the smaller"
                    ),
                ));
            }
            if let Some([a, b]) = limits
                && (lo.to_radians() < a - 1e-9 || hi.to_radians() > b + 1e-9)
            {
                return Err(field(
                    format!("{at}.deg"),
                    format!(
                        "[{lo}, {hi}]° is outside the range of joint '{}', [{:.1}, {:.1}]°",
                        r.joint,
                        a.to_degrees(),
                        b.to_degrees()
                    ),
                ));
            }
        }
        for (k, stage) in v.success.iter().enumerate() {
            stage
                .check_against(&model)
                .map_err(|reason| field(format!("variants[{i}].success[{k}]"), reason))?;
        }
    }
    if !names.contains(file.demo.variant.as_str()) {
        return Err(field(
            "demo.variant".into(),
            format!("no variant '{}'", file.demo.variant),
        ));
    }
    file.demo
        .style
        .validate()
        .map_err(|reason| field("demo.style".into(), reason))?;
    for (i, s) in file.demo.steps.iter().enumerate() {
        s.validate()
            .map_err(|reason| field(format!("demo.steps[{i}]"), reason))?;
        if matches!(s, Step::MoveToFixture { .. } | Step::SlideToFixture { .. }) {
            return Err(field(
                format!("demo.steps[{i}]"),
                "move_to_fixture and slide_to_fixture are for scripted corrections only: the \
                 demonstration starts where the task does"
                    .into(),
            ));
        }
    }
    let mut seen = BTreeSet::new();
    for (i, c) in file.corrections.iter().enumerate() {
        if c.name.is_empty() || !seen.insert(c.name.as_str()) {
            return Err(field(
                format!("corrections[{i}].name"),
                format!("'{}' is empty or used twice", c.name),
            ));
        }
        if c.steps.is_empty() {
            return Err(field(format!("corrections[{i}].steps"), "no steps".into()));
        }
        for (k, s) in c.steps.iter().enumerate() {
            s.validate()
                .map_err(|reason| field(format!("corrections[{i}].steps[{k}]"), reason))?;
        }
    }
    Ok(Task {
        file,
        dir: dir.to_path_buf(),
    })
}

/// The folders under `root` that hold a `task.toml`, sorted by name.
fn task_dirs(root: &Path) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("task.toml").is_file())
        .collect();
    dirs.sort();
    dirs
}

/// Loads every task folder under `root` (sorted by name). One bad task is an error naming it;
/// the caller decides whether to go on without it.
pub fn load_tasks(root: &Path) -> Vec<Result<Task, TaskError>> {
    let dirs = task_dirs(root);
    if dirs.is_empty() {
        return vec![Err(TaskError::Unreadable {
            path: root.display().to_string(),
            reason: "no task folders (each needs a task.toml)".into(),
        })];
    }
    dirs.iter().map(|d| load_task(d)).collect()
}

/// The task named `name` among the task folders under `root`. When the folder does not
/// exist, it says so; when the folder named `name` holds a task file that does not load, the
/// error is that loader's error; otherwise it lists the tasks that loaded and, a line each,
/// the folders that did not.
pub fn find_task(root: &Path, name: &str) -> Result<Task, TaskError> {
    if !root.is_dir() {
        return Err(TaskError::Unreadable {
            path: root.display().to_string(),
            reason: "no such folder".into(),
        });
    }
    let mut names = Vec::new();
    let mut failed = Vec::new();
    for dir in task_dirs(root) {
        match load_task(&dir) {
            Ok(t) if t.file.name == name => return Ok(t),
            Ok(t) => names.push(t.file.name),
            Err(e) if dir.file_name().is_some_and(|d| d == name) => {
                return Err(TaskError::DoesNotLoad {
                    name: name.to_string(),
                    error: Box::new(e),
                });
            }
            Err(e) => failed.push(e.to_string()),
        }
    }
    Err(TaskError::NoSuchTask {
        root: root.display().to_string(),
        name: name.to_string(),
        known: if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        },
        failed: failed
            .iter()
            .map(|e| format!("\n  did not load: {e}"))
            .collect(),
    })
}

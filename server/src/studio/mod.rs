//! The studio's live side: the live session with a task variant loaded, and the robot jobs
//! run on it — what the HTTP API (and so the browser UI) drives.
//!
//! A task variant is *loaded* by staging its episode (the hand at the start pose, the part in
//! it, the F/T sensor tared at rest — `tasks::task_cell_at`) and putting that cell under the
//! live loop. A demonstration re-stages it first: the scripted person starts where the task
//! starts. Every recording a job makes is listed in the catalogue with the job's outcome.

mod augment;
mod correct;
mod demonstrate;
mod evaluate;
mod execute;
mod guide;
mod segmentation;

pub use augment::AugmentRequest;
pub use correct::{
    AT_FAILED_STATE_DEG, AT_FAILED_STATE_M, AcceptRequest, Accepted, CorrectionRecordingRequest,
    MAX_CORRECTION_SECS,
};
pub use demonstrate::{DemonstrationRequest, GuidedRequest, MAX_GUIDED_SECS};
pub use evaluate::{EvaluationInfo, EvaluationRequest, Evaluations};
pub use execute::ExecutionRequest;
pub use guide::{GuideFrame, GuidePose, GuideRequest, Guiding};
pub use segmentation::{PLOT_POINTS, PlotData, SegmentFit, SegmentationView};

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use crate::session::{JobError, Live, Session};
use crate::store::{DataDir, StoreError};
use crate::tasks::{Sensor, Task, TaskError, find_task, load_tasks, task_cell_at};

/// Why a studio request was refused.
#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    /// The request names something invalid (a task, a variant, a style).
    #[error("{0}")]
    Invalid(String),
    /// The request conflicts with what is stored (nothing to undo, not approved).
    #[error("{0}")]
    Conflict(String),
    /// A segment edit that would overlap, invert or leave the demonstration.
    #[error("{0}")]
    Edit(#[from] lfd::segmentation::EditError),
    /// Nothing to work on: no task is loaded.
    #[error("no task is loaded: load one first (POST /api/v1/cell/load)")]
    NoTask,
    #[error(transparent)]
    Job(#[from] JobError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Task(#[from] TaskError),
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    /// A correction the teaching core refused (409 when it does not fit the policy, 422 when
    /// the recording does not do what the request needs).
    #[error(transparent)]
    Correction(#[from] lfd::correction::CorrectionError),
    /// The cell or a file failed.
    #[error("{0}")]
    Internal(String),
}

/// What the live cell has loaded.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub task: Task,
    pub variant: String,
    /// The episode's seed (the sensor's offset and drift).
    pub seed: u64,
    pub sensor: Sensor,
    /// The teaching hand's spring, N/m (the scripted person pulls the arm through it).
    pub hand_stiffness_n_per_m: f64,
    /// The cell's parameter profile (what the executor and augmentation are configured by).
    pub profile: lfd::Profile,
}

/// The loaded task as the API shows it.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct LoadedInfo {
    pub task: String,
    pub variant: String,
    pub seed: u64,
    /// `wrist` or `ideal`.
    #[schema(value_type = String)]
    pub sensor: &'static str,
    pub scene: String,
    /// The parameter profile's name (Table V).
    #[schema(value_type = String)]
    pub profile: &'static str,
    /// Its force limit `F_m`, N (the controller keeps contact forces at it).
    pub wrench_limit_n: f64,
    /// The bound a run is judged by: `F_m` and the controller's tolerance (+30 %), N.
    pub force_bound_n: f64,
    /// The safety supervisor's hard force limit, N (the robot stops above it).
    pub hard_limit_n: f64,
}

impl Loaded {
    /// As the API shows it.
    pub fn info(&self) -> LoadedInfo {
        let scene = self
            .task
            .variant(&self.variant)
            .map(|v| self.task.scene(v).display().to_string())
            .unwrap_or_default();
        LoadedInfo {
            task: self.task.file.name.clone(),
            variant: self.variant.clone(),
            seed: self.seed,
            sensor: self.sensor.name(),
            scene,
            profile: self.profile.name,
            wrench_limit_n: self.profile.gains.wrench_limit[0],
            force_bound_n: self.profile.gains.wrench_limit[0]
                * (1.0 + robot_bridge::CONTROLLER_TOLERANCE),
            hard_limit_n: self.profile.hard_wrench_limit[0],
        }
    }
}

/// How to move the loaded task's fixtures: by a given shift, or drawn from the task file's
/// fixture distribution by a seed (exactly one of the two).
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PerturbRequest {
    /// `[dx m, dy m, dyaw °]`, base frame, about the first fixture body.
    pub fixture_shift: Option<[f64; 3]>,
    /// Draw the shift from `initial.fixture_offset`, and the variant's resting joints
    /// (`joint_rest`), with this seed.
    pub seed: Option<u64>,
}

/// The rigid transform applied to every fixture body (base frame: a rotation about z, then
/// this translation).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Perturbed {
    pub translation_m: [f64; 3],
    pub yaw_deg: f64,
}

/// What to load.
#[derive(Debug, Clone, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct LoadRequest {
    pub task: String,
    /// Default: the variant the task's demonstration is given on.
    pub variant: Option<String>,
    /// The episode's seed (default 0).
    #[serde(default)]
    pub seed: u64,
    /// `wrist` (default) or `ideal`.
    #[serde(default)]
    #[schema(value_type = Option<String>)]
    pub sensor: Sensor,
}

/// The live session, the data folder and the tasks: everything a job needs.
#[derive(Debug)]
pub struct Studio {
    pub session: Arc<Session<Live>>,
    pub data: Arc<DataDir>,
    tasks_dir: PathBuf,
    loaded: Mutex<Option<Loaded>>,
    /// The guiding job running now (a guided demonstration or plain guiding).
    guiding: Mutex<Option<guide::GuideHandle>>,
    /// The live cell's workspace box (min, max corners, m): where guiding keeps the hand.
    workspace: Mutex<([f64; 3], [f64; 3])>,
    /// The evaluation running on headless cells beside the live one.
    evaluations: Arc<Evaluations>,
    /// Draws the live cell for snapshots without pausing its loop (retaken whenever the cell
    /// is staged or its fixtures move).
    viewer: Mutex<Option<robot_bridge::sim::Viewer>>,
}

impl Studio {
    /// A studio on `session`, its tasks in `tasks_dir`, nothing loaded.
    pub fn new(session: Arc<Session<Live>>, data: Arc<DataDir>, tasks_dir: &Path) -> Self {
        Studio {
            session,
            data,
            tasks_dir: tasks_dir.to_path_buf(),
            loaded: Mutex::new(None),
            guiding: Mutex::new(None),
            workspace: Mutex::new(default_workspace()),
            evaluations: Arc::default(),
            viewer: Mutex::new(None),
        }
    }

    /// The tasks folder.
    pub fn tasks_dir(&self) -> &Path {
        &self.tasks_dir
    }

    /// Every task that loads (and the errors of those that do not).
    pub fn tasks(&self) -> Vec<Result<Task, TaskError>> {
        load_tasks(&self.tasks_dir)
    }

    /// Does `f` to the live cell between two ticks, then retakes the snapshot viewer (a
    /// fixture may have moved).
    pub(crate) fn with_cell_and_viewer<T>(
        &self,
        f: impl FnOnce(&mut robot_bridge::SimCell) -> T,
    ) -> Result<T, StudioError> {
        let (out, viewer) = self.session.with_cell(|cell| {
            let out = f(cell);
            (out, cell.viewer())
        })?;
        *self.viewer.lock().unwrap_or_else(|p| p.into_inner()) = Some(viewer);
        Ok(out)
    }

    /// A picture of the live cell from `camera` (`scene`, `wrist` or a camera the model
    /// names), drawn beside the loop (it never pauses); the frame and its robot time.
    pub fn snapshot(
        &self,
        camera: &str,
        size_px: (u32, u32),
        extra_light: bool,
    ) -> Result<(robot_bridge::CameraFrame, f64), StudioError> {
        let mut slot = self.viewer.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            // The cell the server started with, before anything was loaded.
            *slot = Some(self.session.with_cell(|cell| cell.viewer())?);
        }
        let viewer = slot.as_mut().expect("set above");
        let render = |e: robot_bridge::render::RenderError| match e {
            robot_bridge::render::RenderError::NoSuchCamera(..)
            | robot_bridge::render::RenderError::BadCamera(_) => {
                StudioError::Invalid(format!("snapshot: {e}"))
            }
            other => StudioError::Internal(format!("snapshot: {other}")),
        };
        let mut view = match camera {
            "scene" => crate::snapshot::scene_camera(size_px).map_err(render)?,
            "wrist" => viewer
                .named_camera(robot_bridge::sim::WRIST_CAMERA, size_px)
                .map_err(render)?,
            name => viewer.named_camera(name, size_px).map_err(render)?,
        };
        view.extra_light = extra_light;
        viewer.render(&view).map_err(render)
    }

    /// Policy version `id`: its catalogue row and its graph, read from its file.
    pub fn policy_graph(
        &self,
        id: i64,
    ) -> Result<(crate::store::PolicyVersion, lfd::policy::PolicyGraph), StudioError> {
        let version = self.data.catalogue().policy_version(id)?;
        let text = std::fs::read_to_string(self.data.root().join(&version.file))
            .map_err(|e| StudioError::Internal(format!("reading {}: {e}", version.file)))?;
        let policy = lfd::policy::PolicyGraph::from_json(&text)
            .map_err(|e| StudioError::Internal(format!("{}: {e}", version.file)))?;
        Ok((version, policy))
    }

    /// What is loaded.
    pub fn loaded(&self) -> Option<Loaded> {
        self.lock_loaded().clone()
    }

    fn lock_guiding(&self) -> std::sync::MutexGuard<'_, Option<guide::GuideHandle>> {
        self.guiding.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The live cell's workspace box, as its supervisor has it.
    fn workspace(&self) -> ([f64; 3], [f64; 3]) {
        *self.workspace.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Moves the teaching hand by a velocity or pose target (see [`guide`]): to the guiding
    /// job running, or one started for it. Returns the job and whether this request started
    /// it.
    pub fn guide(
        &self,
        req: &GuideRequest,
    ) -> Result<(crate::session::JobInfo, bool), StudioError> {
        guide::guide(self, req)
    }

    fn lock_loaded(&self) -> std::sync::MutexGuard<'_, Option<Loaded>> {
        self.loaded.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Loads a task variant: its episode staged and put under the live loop. Refused while a
    /// job runs; a bad name changes nothing.
    pub fn load(&self, req: &LoadRequest) -> Result<LoadedInfo, StudioError> {
        let task = find_task(&self.tasks_dir, &req.task)?;
        let variant = req
            .variant
            .clone()
            .unwrap_or_else(|| task.file.demo.variant.clone());
        task.variant(&variant)?;
        let (hand_stiffness_n_per_m, profile) =
            self.stage(&task, &variant, req.seed, req.sensor)?;
        let loaded = Loaded {
            task,
            variant,
            seed: req.seed,
            sensor: req.sensor,
            hand_stiffness_n_per_m,
            profile,
        };
        let info = loaded.info();
        *self.lock_loaded() = Some(loaded);
        tracing::info!(task = %info.task, variant = %info.variant, "loaded");
        Ok(info)
    }

    /// Stages the loaded task's episode again (the part back in the hand at the start).
    pub fn reset(&self) -> Result<LoadedInfo, StudioError> {
        let l = self.loaded().ok_or(StudioError::NoTask)?;
        self.stage(&l.task, &l.variant, l.seed, l.sensor)?;
        Ok(l.info())
    }

    /// Moves the loaded task's fixtures (between two ticks; refused while a job runs).
    pub fn perturb(&self, req: &PerturbRequest) -> Result<Perturbed, StudioError> {
        let l = self.loaded().ok_or(StudioError::NoTask)?;
        let task = l.task.clone();
        let shift = match (req.fixture_shift, req.seed) {
            (Some(s), None) => {
                if !s.iter().all(|x| x.is_finite()) {
                    return Err(StudioError::Invalid(
                        "perturb: fixture_shift: every value must be a finite number".into(),
                    ));
                }
                let [dx, dy, dyaw] = s;
                self.with_cell_and_viewer(|cell| {
                    crate::tasks::shift_fixtures(&task, cell, dx, dy, dyaw.to_radians())
                })?
                .map_err(|e| StudioError::Invalid(format!("perturb: {e:#}")))?
            }
            (None, Some(seed)) => {
                // As a trial with this seed stages it: the fixtures moved and the variant's
                // resting joints (Lock 2's plug) drawn.
                let variant = task.variant(&l.variant)?.clone();
                self.with_cell_and_viewer(|cell| {
                    crate::tasks::rest_joints(&variant, cell, seed)?;
                    crate::tasks::perturb_fixtures(&task, cell, seed)
                })?
                .map_err(|e| StudioError::Invalid(format!("perturb: {e:#}")))?
            }
            _ => {
                return Err(StudioError::Invalid(
                    "perturb: give exactly one of fixture_shift and seed".into(),
                ));
            }
        };
        let t = shift.translation.vector;
        let (_, _, yaw) = shift.rotation.euler_angles();
        Ok(Perturbed {
            translation_m: [t.x, t.y, t.z],
            yaw_deg: yaw.to_degrees(),
        })
    }

    /// Records the live cell as `name` (listed as `kind`) and starts `job` on it, together:
    /// the recording's row, its file and the job start in one catalogue transaction — when
    /// the job cannot start, the file is removed and nothing is listed.
    fn start_recorded_job(
        &self,
        name: &str,
        kind: crate::store::RecordingKind,
        scene: &str,
        options: crate::recording::RecorderOptions,
        job: crate::session::JobSpec,
    ) -> Result<crate::session::JobInfo, StudioError> {
        let root = self.data.root().to_path_buf();
        self.data
            .catalogue()
            .begin_recording(name, kind, Some(scene), |file| {
                self.session.start_recording(&root.join(file), options)?;
                self.session.start_job(job).map_err(|e| {
                    if let Ok(Some(f)) = self.session.stop_recording() {
                        let _ = std::fs::remove_file(&f.path);
                    }
                    StudioError::from(e)
                })
            })
    }

    /// Augments from demonstration `demo_id`'s approved segmentation, as a job (see
    /// [`augment`]); its result is the new policy version.
    pub fn augment(
        &self,
        demo_id: i64,
        req: &AugmentRequest,
    ) -> Result<crate::session::JobInfo, StudioError> {
        augment::start(self, demo_id, req)
    }

    /// Runs a policy version on the live cell as a job (see [`execute`]).
    pub fn execute(&self, req: &ExecutionRequest) -> Result<crate::session::JobInfo, StudioError> {
        execute::start(self, req)
    }

    /// Starts recording a demonstration given by guiding the arm, as a job that runs until
    /// [`Studio::finish_guided`].
    pub fn start_guided(
        &self,
        req: &GuidedRequest,
    ) -> Result<crate::session::JobInfo, StudioError> {
        demonstrate::start_guided(self, req)
    }

    /// Starts recording the technician's correction for request `id`, guided from the failed
    /// state where the robot holds, or played by the task's scripted correction (see
    /// [`correct`]).
    pub fn record_correction(
        &self,
        id: i64,
        req: &correct::CorrectionRecordingRequest,
    ) -> Result<crate::session::JobInfo, StudioError> {
        correct::start(self, id, req)
    }

    /// Accepts request `id`'s recorded correction into a new policy version (see
    /// [`correct::accept`]).
    pub fn accept_correction(
        &self,
        id: i64,
        req: &correct::AcceptRequest,
    ) -> Result<correct::Accepted, StudioError> {
        correct::accept(self, id, req)
    }

    /// Finishes the correction recording for request `id`: listed, the request `recorded`.
    pub fn finish_correction(&self, id: i64) -> Result<crate::session::JobInfo, StudioError> {
        correct::finish(self, id)
    }

    /// Finishes the guided demonstration: the recording is closed and listed.
    pub fn finish_guided(&self) -> Result<crate::session::JobInfo, StudioError> {
        demonstrate::finish_guided(self)
    }

    /// Runs the loaded task's scripted demonstration as a job, recorded (see
    /// [`demonstrate`]).
    pub fn demonstrate(
        &self,
        req: &DemonstrationRequest,
    ) -> Result<crate::session::JobInfo, StudioError> {
        demonstrate::start(self, req)
    }
}

/// Closes a job's recording and lists it complete: its catalogue row, or why not (for the
/// job's failure).
fn close_recording(
    ctx: &crate::session::JobContext,
    data: &DataDir,
) -> Result<crate::store::Recording, String> {
    let finished = ctx
        .stop_recording()
        .map_err(|e| format!("closing the recording: {e}"))?
        .ok_or("the recording was not running")?;
    data.finish_recording(&finished.path, finished.samples, finished.events)
        .map_err(|e| format!("listing the recording: {e}"))
}

/// The supervisor's workspace box of a cell made with the default configuration (the one the
/// server starts with).
fn default_workspace() -> ([f64; 3], [f64; 3]) {
    let s = robot_bridge::SupervisorConfig::default();
    (s.workspace_min_m, s.workspace_max_m)
}

impl Studio {
    /// Stages `task`'s `variant` episode under the live loop; returns the teaching hand's
    /// stiffness and the cell's profile.
    fn stage(
        &self,
        task: &Task,
        variant: &str,
        seed: u64,
        sensor: Sensor,
    ) -> Result<(f64, lfd::Profile), StudioError> {
        let v = task.variant(variant)?;
        let cell = task_cell_at(task, v, None, sensor.model(seed))
            .map_err(|e| StudioError::Internal(format!("staging {variant}: {e:#}")))?;
        let hand = cell.config().hand.stiffness_n_per_m;
        let profile = *cell.profile();
        let supervisor = &cell.config().supervisor;
        let workspace = (supervisor.workspace_min_m, supervisor.workspace_max_m);
        let mut cell = cell;
        let viewer = cell.viewer();
        self.session.replace_cell(cell)?;
        *self.viewer.lock().unwrap_or_else(|p| p.into_inner()) = Some(viewer);
        *self.workspace.lock().unwrap_or_else(|p| p.into_inner()) = workspace;
        Ok((hand, profile))
    }
}

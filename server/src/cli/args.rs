//! Arguments that several subcommands share: where the tasks are, what trials run and how.

use std::path::{Path, PathBuf};

use lfd::policy::PolicyGraph;

use crate::eval::{Method, TrialOptions, check_policy_for_task, policy_for};
use crate::paths;
use crate::tasks::{Sensor, StyleRanges, Task, find_task};
use crate::teach::DemoOptions;

/// Where the task folders are (`--tasks-dir`, default `assets/tasks`).
#[derive(clap::Args, Debug)]
pub struct TasksDir {
    /// The folder of task folders (default: assets/tasks).
    #[arg(long = "tasks-dir")]
    dir: Option<PathBuf>,
}

impl TasksDir {
    /// The folder.
    pub fn path(&self) -> PathBuf {
        self.dir.clone().unwrap_or_else(paths::tasks_dir)
    }

    /// The task named `name` in the folder.
    pub fn task(&self, name: &str) -> anyhow::Result<Task> {
        find_task(&self.path(), name).map_err(|e| anyhow::anyhow!("--task: {e}"))
    }
}

/// How trials run (`studio run`, `studio eval`).
#[derive(clap::Args, Debug)]
pub struct TrialArgs {
    /// Keep the fixtures where the scene puts them.
    #[arg(long)]
    fixed_fixtures: bool,
    /// Approach expected contacts at this speed, m/s (default: the task profile's, 0.02 or the
    /// door locks' 0.01; Table I's twist limit is 0.03).
    #[arg(long)]
    approach_speed: Option<f64>,
    /// The F/T sensor the trials read with: `wrist` (noise, offset and drift drawn from each
    /// trial's seed, tared at rest) or `ideal`.
    #[arg(long, value_enum, default_value_t = Sensor::Wrist)]
    sensor: Sensor,
    /// Draw the fixtures' pose from these ranges instead of the task file's: `XY_M,YAW_DEG`
    /// (each trial moves the task's fixture bodies by up to ±XY_M in x and y and ±YAW_DEG
    /// about the vertical; e.g. `0.03,15` for the puzzle board).
    #[arg(long, value_delimiter = ',', value_name = "XY_M,YAW_DEG")]
    fixture_range: Vec<f64>,
    /// The wrist camera's light: `default`, or `extra` for the appendix's extra light from the
    /// side (the policy's reference features were taken in the default light).
    #[arg(long, default_value = "default")]
    light: String,
    /// Align on every reference feature, not only those vision-based augmentation kept (the
    /// ablation of Table VI).
    #[arg(long)]
    no_vision_augmentation: bool,
    /// Replay free-space nodes unaligned (the ablation that leaves finding the hole to the
    /// plane's servo and spiral).
    #[arg(long)]
    no_free_space_alignment: bool,
    /// Plane nodes go straight from their replay to the spiral search, without servoing.
    #[arg(long)]
    no_plane_servo: bool,
    /// Plane nodes end with their replay (and servo), without the spiral search.
    #[arg(long)]
    no_spiral: bool,
    /// Plane nodes slide on where the surface gives way, stopped only by breaking-contact
    /// (no hold while a part drops into a hole). With `--no-plane-servo --no-spiral`: the
    /// free-space and plane trajectories replayed alone (paper Table III's remark).
    #[arg(long)]
    no_plane_hold: bool,
}

impl TrialArgs {
    /// `task` with the fixture ranges `--fixture-range` asks for (unchanged without it).
    pub fn apply_to(&self, task: &mut Task) -> anyhow::Result<()> {
        let [xy, yaw] = match self.fixture_range.as_slice() {
            [] => return Ok(()),
            [xy, yaw] => [*xy, *yaw],
            other => anyhow::bail!("--fixture-range: give XY_M,YAW_DEG, not {other:?}"),
        };
        if self.fixed_fixtures {
            anyhow::bail!("--fixture-range: not with --fixed-fixtures");
        }
        if !(xy.is_finite() && (0.0..=0.1).contains(&xy)) {
            anyhow::bail!("--fixture-range: XY_M {xy} is outside [0, 0.1] m");
        }
        if !(yaw.is_finite() && (0.0..=45.0).contains(&yaw)) {
            anyhow::bail!("--fixture-range: YAW_DEG {yaw} is outside [0, 45]°");
        }
        let Some(f) = task.file.initial.fixture_offset.as_mut() else {
            anyhow::bail!(
                "--fixture-range: task '{}' declares no fixture bodies (initial.fixture_offset)",
                task.file.name
            );
        };
        f.xy_m = xy;
        f.yaw_deg = yaw;
        Ok(())
    }

    /// The trial options these ask for, checked.
    pub fn options(&self) -> anyhow::Result<TrialOptions> {
        if let Some(v) = self.approach_speed
            && !(v > 0.0 && v <= 0.1)
        {
            anyhow::bail!("--approach-speed: {v} m/s is outside (0, 0.1]");
        }
        let extra_light = match self.light.as_str() {
            "default" => false,
            "extra" => true,
            other => anyhow::bail!("--light: '{other}' is neither 'default' nor 'extra'"),
        };
        Ok(TrialOptions {
            extra_light,
            vision_augmentation: !self.no_vision_augmentation,
            free_space_alignment: !self.no_free_space_alignment,
            plane_servo: !self.no_plane_servo,
            plane_spiral: !self.no_spiral,
            plane_hold: !self.no_plane_hold,
            perturb_fixtures: !self.fixed_fixtures,
            approach_speed_m_s: self.approach_speed,
            sensor: self.sensor,
            ..Default::default()
        })
    }
}

/// What trials run (`studio run`, `studio eval`): the method, and the policy or
/// demonstration it runs.
#[derive(clap::Args, Debug)]
pub struct PolicyArgs {
    #[arg(long, value_enum, default_value_t = Method::Ec)]
    method: Method,
    /// The EC policy (default: teach one from the task's demonstration first).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// The demonstration the baselines replay (default: the task's scripted one, seed 0).
    #[arg(long)]
    demo: Option<PathBuf>,
}

impl PolicyArgs {
    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// What the policy is, in words: its file, or how it is made.
    pub fn describe(&self) -> String {
        match (&self.policy, self.method) {
            (Some(p), Method::Ec) => p.display().to_string(),
            (None, Method::Ec) => "the policy taught from the task's demonstration".into(),
            (_, m) => m.name().to_string(),
        }
    }

    /// Refuses flags that do not go together, before anything runs or is written.
    pub fn check(&self) -> anyhow::Result<()> {
        if self.method != Method::Ec && self.policy.is_some() {
            anyhow::bail!(
                "--policy: the {} baseline replays a demonstration (give it with --demo), not a \
                 policy",
                self.method.name()
            );
        }
        Ok(())
    }

    /// The policy graph to run on `task` (taught or recorded into `work_dir` when needed),
    /// checked against the task.
    pub fn policy(&self, task: &Task, work_dir: &Path) -> anyhow::Result<PolicyGraph> {
        self.check()?;
        if self.method == Method::Ec && self.policy.is_none() {
            eprintln!("teaching {} from its demonstration…", task.file.name);
        }
        let g = policy_for(
            self.method,
            task,
            self.policy.as_deref(),
            self.demo.as_deref(),
            work_dir,
        )?;
        check_policy_for_task(&g, task)?;
        Ok(g)
    }
}

/// How a scripted demonstration is given (`studio demo`, `studio teach`).
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Seed of the scripted person's draws (tremor, style) and of the sensor's episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The F/T sensor the demonstration is recorded with: `wrist` (noise, offset and drift,
    /// tared at rest) or `ideal`.
    #[arg(long, value_enum, default_value_t = Sensor::Wrist)]
    sensor: Sensor,
    /// How the person gives it: a preset (scripted, natural, hurried) and/or ranges,
    /// e.g. `natural,speed_scale=2..2.5,rest_secs=0` (default: the task file's
    /// `[demo.style]`, else scripted).
    #[arg(long)]
    style: Option<String>,
}

impl DemoArgs {
    /// The options these ask for on `task`, checked.
    pub fn options(&self, task: &Task) -> anyhow::Result<DemoOptions> {
        let style = match &self.style {
            Some(text) => Some(
                StyleRanges::parse(text, &task.file.demo.style).map_err(|e| anyhow::anyhow!(e))?,
            ),
            None => None,
        };
        Ok(DemoOptions {
            seed: self.seed,
            sensor: self.sensor,
            style,
        })
    }
}

//! Arguments that several subcommands share: where the tasks are, what trials run and how.

use std::path::{Path, PathBuf};

use lfd::policy::PolicyGraph;

use crate::eval::{Method, check_policy_for_task, policy_for};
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

/// How trials run: the same flags on the command line and in a suite file's cells.
pub use crate::eval::TrialFlags as TrialArgs;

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

    /// Whether any of them was given (not the defaults).
    pub fn given(&self) -> bool {
        self.method != Method::Ec || self.policy.is_some() || self.demo.is_some()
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

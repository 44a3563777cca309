//! A suite file (`assets/suites/*.toml`): the cells of the paper's tables as data — task,
//! variants, method, trial flags, the policy (taught from the task's scripted demonstration,
//! or that with scripted corrections folded in) and the paper's figure beside — made ready to
//! run as a [`Campaign`]. Everything is checked before the first policy is taught.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use lfd::policy::PolicyGraph;
use serde::Deserialize;

use super::campaign::{Campaign, CellRun, CellSpec, NotBuilt, PaperFigure, PlanKind, PlanSpec};
use super::correct::scripted_correction;
use super::flags::TrialFlags;
use super::method::{Method, policy_for};
use super::report::Provenance;
use super::trial::check_policy_for_task;
use crate::tasks::{Task, find_task};

/// The folder of suite files: `assets/suites`.
pub fn suites_dir() -> PathBuf {
    crate::paths::assets_dir().join("suites")
}

/// A suite file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteFile {
    pub name: String,
    pub description: String,
    /// Policies made by correcting others (a cell without `policy` runs the one taught from
    /// its task's scripted demonstration, or the demonstration itself for a baseline).
    #[serde(default)]
    pub policies: Vec<PolicyRecipe>,
    pub cells: Vec<CellEntry>,
    #[serde(default)]
    pub not_built: Vec<NotBuilt>,
}

/// A policy made by playing a task's scripted correction on another's failed run.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyRecipe {
    pub name: String,
    pub task: String,
    /// The policy corrected: another recipe's name, or `taught` (from the task's scripted
    /// demonstration, seed 0).
    pub from: String,
    pub correct: CorrectStep,
    /// How the corrected run goes (the flags its cells run with).
    #[serde(default)]
    pub options: TrialFlags,
}

/// Which run is corrected, and with which of the task's scripted corrections.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectStep {
    pub variant: String,
    pub seed: u64,
    pub correction: String,
}

/// A cell: a method on some of a task's variants.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellEntry {
    pub name: Option<String>,
    pub table: Option<String>,
    pub task: String,
    pub variants: Vec<String>,
    #[serde(default = "ec")]
    pub method: Method,
    pub policy: Option<String>,
    #[serde(default)]
    pub options: TrialFlags,
    #[serde(default)]
    pub paper: BTreeMap<String, PaperFigure>,
}

fn ec() -> Method {
    Method::Ec
}

impl SuiteFile {
    /// Reads `name_or_path`: a suite file's path, or the name of one in [`suites_dir`].
    pub fn read(name_or_path: &str) -> anyhow::Result<(PathBuf, Self)> {
        let as_path = PathBuf::from(name_or_path);
        let path = if as_path.is_file() {
            as_path
        } else {
            let p = suites_dir().join(format!("{name_or_path}.toml"));
            if !p.is_file() {
                let known: Vec<String> = std::fs::read_dir(suites_dir())
                    .into_iter()
                    .flatten()
                    .flatten()
                    .filter_map(|e| {
                        let n = e.file_name().to_string_lossy().into_owned();
                        n.strip_suffix(".toml").map(str::to_string)
                    })
                    .collect();
                anyhow::bail!(
                    "--suite: '{name_or_path}' is neither a file nor a suite in {} (known: {})",
                    suites_dir().display(),
                    if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    }
                );
            }
            p
        };
        let text = std::fs::read_to_string(&path)
            .map_err(|e| anyhow::anyhow!("--suite: {}: {e}", path.display()))?;
        let file: SuiteFile = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("--suite: {}: {e}", path.display()))?;
        Ok((path, file))
    }
}

/// A cell's name when the file gives none: `table-<T>-<task>-<method>[-<policy>]`, letters,
/// digits, `_` and `-` only (it names a folder under `--record`).
fn cell_name(c: &CellEntry) -> String {
    if let Some(n) = &c.name {
        return n.clone();
    }
    let mut n = format!(
        "{}{}-{}",
        c.table
            .as_deref()
            .map(|t| format!("table-{t}-"))
            .unwrap_or_default(),
        c.task,
        c.method.name()
    );
    if let Some(p) = &c.policy {
        n.push('-');
        n.push_str(p);
    }
    let slug: String = n
        .chars()
        .map(|ch| {
            if ch.is_ascii_alphanumeric() || ch == '_' || ch == '-' {
                ch
            } else {
                '-'
            }
        })
        .collect();
    slug.split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// The suite's cells checked against the tasks in `tasks_dir`, then its policies made (taught,
/// corrected; recordings into `work_dir`) and every cell made ready: `trials` per variant from
/// `first_seed`. `say` hears what is being made.
pub fn prepare_suite(
    suite: &SuiteFile,
    tasks_dir: &Path,
    trials: usize,
    first_seed: u64,
    work_dir: &Path,
    mut say: impl FnMut(&str),
) -> anyhow::Result<Campaign> {
    let at = |what: String| format!("suite '{}': {what}", suite.name);
    if suite.cells.is_empty() {
        anyhow::bail!(at("cells: give at least one".into()));
    }
    // Everything checked first.
    let mut tasks: HashMap<String, Task> = HashMap::new();
    let mut task = |name: &str| -> anyhow::Result<Task> {
        if let Some(t) = tasks.get(name) {
            return Ok(t.clone());
        }
        let t = find_task(tasks_dir, name).map_err(|e| anyhow::anyhow!("task '{name}': {e}"))?;
        tasks.insert(name.to_string(), t.clone());
        Ok(t)
    };
    for (i, r) in suite.policies.iter().enumerate() {
        let here = |what: String| at(format!("policies[{i}] '{}': {what}", r.name));
        if suite.policies[..i].iter().any(|p| p.name == r.name) || r.name == "taught" {
            anyhow::bail!(here("the name is taken".into()));
        }
        if r.name.contains('/') || r.name.is_empty() {
            anyhow::bail!(here("name: give one without '/'".into()));
        }
        let t = task(&r.task).map_err(|e| anyhow::anyhow!(here(e.to_string())))?;
        if r.from != "taught" {
            let Some(p) = suite.policies[..i].iter().find(|p| p.name == r.from) else {
                anyhow::bail!(here(format!(
                    "from: '{}' is not a policy named above it, nor 'taught'",
                    r.from
                )));
            };
            if p.task != r.task {
                anyhow::bail!(here(format!(
                    "from: '{}' is a policy for {}, not {}",
                    r.from, p.task, r.task
                )));
            }
        }
        t.variant(&r.correct.variant)
            .map_err(|e| anyhow::anyhow!(here(e.to_string())))?;
        t.correction(&r.correct.correction)
            .map_err(|e| anyhow::anyhow!(here(e.to_string())))?;
        r.options
            .apply_to(&mut t.clone())
            .and_then(|_| r.options.options().map(|_| ()))
            .map_err(|e| anyhow::anyhow!(here(e.to_string())))?;
    }
    let mut names: Vec<String> = Vec::new();
    for (i, c) in suite.cells.iter().enumerate() {
        let name = cell_name(c);
        let here = |what: String| at(format!("cells[{i}] '{name}': {what}"));
        if name.is_empty()
            || !name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
        {
            anyhow::bail!(here(
                "name: letters, digits, '_' and '-' only (it names a folder)".into()
            ));
        }
        if names.contains(&name) {
            anyhow::bail!(here(
                "a cell of this name is above it; give this one a name".into()
            ));
        }
        names.push(name.clone());
        let mut t = task(&c.task).map_err(|e| anyhow::anyhow!(here(e.to_string())))?;
        c.options
            .apply_to(&mut t)
            .and_then(|_| c.options.options().map(|_| ()))
            .map_err(|e| anyhow::anyhow!(here(e.to_string())))?;
        if c.variants.is_empty() {
            anyhow::bail!(here("variants: name at least one".into()));
        }
        for (k, v) in c.variants.iter().enumerate() {
            if c.variants[..k].contains(v) {
                anyhow::bail!(here(format!("variants: '{v}' is named twice")));
            }
            t.variant(v)
                .map_err(|e| anyhow::anyhow!(here(e.to_string())))?;
        }
        for (v, figure) in &c.paper {
            let Some(variant) = c.variants.contains(v).then(|| t.variant(v).ok()).flatten() else {
                anyhow::bail!(here(format!(
                    "paper: '{v}' is not one of the cell's variants"
                )));
            };
            if let PaperFigure::Stages(stages) = figure {
                for s in stages.keys() {
                    if !variant.success.iter().any(|x| &x.stage == s) {
                        anyhow::bail!(here(format!(
                            "paper.{v}: '{s}' is not one of the variant's success stages"
                        )));
                    }
                }
            }
        }
        if let Some(p) = &c.policy {
            if c.method != Method::Ec {
                anyhow::bail!(here(format!(
                    "policy: the {} baseline replays the demonstration, not a policy",
                    c.method.name()
                )));
            }
            match suite.policies.iter().find(|r| &r.name == p) {
                None => anyhow::bail!(here(format!("policy: no policy '{p}' in the suite"))),
                Some(r) if r.task != c.task => anyhow::bail!(here(format!(
                    "policy: '{p}' is a policy for {}, not {}",
                    r.task, c.task
                ))),
                Some(_) => {}
            }
        }
    }

    // Then the policies, each made once.
    let mut made: HashMap<String, (PolicyGraph, Vec<String>)> = HashMap::new();
    let mut cells = Vec::new();
    let mut specs = Vec::new();
    for (c, name) in suite.cells.iter().zip(names) {
        let base = task(&c.task)?;
        let key = match (&c.policy, c.method) {
            (Some(p), _) => p.clone(),
            (None, m) => format!("{}/{}", c.task, m.name()),
        };
        if !made.contains_key(&key) {
            let made_now = match &c.policy {
                None => {
                    say(&format!("{}: the {} policy…", c.task, c.method.name()));
                    let g = policy_for(c.method, &base, None, None, work_dir)?;
                    (g, Vec::new())
                }
                Some(p) => make_recipe(suite, p, &mut made, &mut task, work_dir, &mut say)?,
            };
            made.insert(key.clone(), made_now);
        }
        let (policy, corrections) = made[&key].clone();
        let mut t = base;
        c.options.apply_to(&mut t)?;
        check_policy_for_task(&policy, &t)?;
        let options = c.options.options()?;
        specs.push(CellSpec {
            name,
            table: c.table.clone(),
            task: c.task.clone(),
            task_sha256: super::campaign::task_sha256(&t),
            variants: c.variants.clone(),
            method: c.method,
            policy: match c.method {
                Method::Ec => "taught from the task's scripted demonstration".into(),
                _ => "the task's scripted demonstration".into(),
            },
            corrections,
            flags: c.options.words(),
            trials,
            first_seed,
            provenance: Provenance::of(&policy, first_seed, options.sensor),
            paper: c.paper.clone(),
        });
        cells.push(CellRun {
            task: t,
            policy,
            options,
        });
    }
    Ok(Campaign {
        spec: PlanSpec {
            kind: PlanKind::Suite,
            name: suite.name.clone(),
            cells: specs,
            not_built: suite.not_built.clone(),
        },
        cells,
    })
}

/// Makes the recipe `name` (and those it is made from), keeping each in `made`.
fn make_recipe(
    suite: &SuiteFile,
    name: &str,
    made: &mut HashMap<String, (PolicyGraph, Vec<String>)>,
    task: &mut impl FnMut(&str) -> anyhow::Result<Task>,
    work_dir: &Path,
    say: &mut impl FnMut(&str),
) -> anyhow::Result<(PolicyGraph, Vec<String>)> {
    if let Some(m) = made.get(name) {
        return Ok(m.clone());
    }
    let r = suite
        .policies
        .iter()
        .find(|r| r.name == name)
        .ok_or_else(|| anyhow::anyhow!("no policy '{name}' in the suite"))?;
    let from = if r.from == "taught" {
        let key = format!("{}/{}", r.task, Method::Ec.name());
        if !made.contains_key(&key) {
            say(&format!("{}: the ec policy…", r.task));
            let g = policy_for(Method::Ec, &task(&r.task)?, None, None, work_dir)?;
            made.insert(key.clone(), (g, Vec::new()));
        }
        made[&key].clone()
    } else {
        make_recipe(suite, &r.from, made, task, work_dir, say)?
    };
    let mut t = task(&r.task)?;
    r.options.apply_to(&mut t)?;
    let opts = r.options.options()?;
    let s = &r.correct;
    say(&format!(
        "{}: policy '{name}': correcting {} seed {} with '{}'…",
        r.task, s.variant, s.seed, s.correction
    ));
    let recording = work_dir.join(format!("{name}.correction.mcap"));
    let done = scripted_correction(
        &t,
        &s.variant,
        &from.0,
        s.seed,
        &s.correction,
        &opts,
        &recording,
    )
    .map_err(|e| e.context(format!("suite '{}': policy '{name}'", suite.name)))?;
    let mut corrections = from.1;
    corrections.push(format!("{} ({} seed {})", s.correction, s.variant, s.seed));
    let out = (done.corrected.folded.graph, corrections);
    made.insert(name.to_string(), out.clone());
    Ok(out)
}

//! `studio eval`: a method over trials on task variants (the paper's Table II) — progress on
//! stderr (a bar on a terminal, a line per trial otherwise), every outcome as JSON Lines as it
//! ends (`--outcomes`), the report as a table or JSON.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::Context;

use super::args::{PolicyArgs, TasksDir, TrialArgs};
use crate::eval::{
    CODE_VERSION, Campaign, CellRun, CellSpec, EvalPlan, EvalReport, PlanKind, PlanSpec,
    Provenance, Shard, ShardEnd, ShardWriter, SuiteFile, SuiteReport, TrialOutcome, prepare_suite,
    task_sha256,
};

/// Evaluate a method over trials on task variants (paper Table II), or a suite of them (the
/// paper's tables: `--suite paper`), whole or one shard of it; `studio eval merge` puts shards
/// back together.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    merge: Option<Merge>,
    #[arg(long, required_unless_present = "suite", conflicts_with = "suite")]
    task: Option<String>,
    /// A suite of cells instead of one task: a suite file, or the name of one in
    /// assets/suites (`paper`: the paper's Tables II–VI). Its cells give their own variants,
    /// methods, policies and trial flags.
    #[arg(long)]
    suite: Option<String>,
    /// Comma-separated variants (default: all).
    #[arg(long, value_delimiter = ',')]
    variants: Vec<String>,
    /// Trials per variant (per cell's variant with `--suite`).
    #[arg(long, default_value_t = 20)]
    trials: usize,
    #[command(flatten)]
    policy: PolicyArgs,
    /// Seed of the first trial. Reported figures come from seeds no test or tuning used:
    /// tests stay below 100.
    #[arg(long, default_value_t = 1000)]
    first_seed: u64,
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    tasks: TasksDir,
    #[command(flatten)]
    trial: TrialArgs,
    /// Write every trial's outcome to this file as it ends (JSON Lines: stages, events,
    /// nodes, force, correction request; in the order the trials end).
    #[arg(long)]
    outcomes: Option<PathBuf>,
    /// Trials run at once, each on its own thread (default: one per CPU core). Outcomes do
    /// not depend on it; trials per minute do.
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only shard K of N (K from 0): the plan's trials whose index is K modulo N, written
    /// as JSON Lines (to `--out`, else stdout) for `studio eval merge`.
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
    /// Where a shard's JSON Lines go (default: stdout).
    #[arg(long, requires = "shard")]
    out: Option<PathBuf>,
    /// Record every trial to DIR/<cell>/<variant>-seed<seed>.mcap (opens in Foxglove or the
    /// studio).
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
}

#[derive(clap::Subcommand, Debug)]
enum Merge {
    /// Merge the shard files of one evaluation or suite into the report a single run prints
    /// (refused, naming what does not match, unless they are every shard of one plan under
    /// one code version).
    Merge {
        /// The shard files (`--shard K/N --out F`), every one of the plan's N.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(Merge::Merge { files, json }) = &args.merge {
        return merge(files, *json);
    }
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    if jobs == 0 {
        anyhow::bail!("--jobs: must be at least 1");
    }
    if args.shard.is_some() && args.json {
        anyhow::bail!("--json: a shard writes JSON Lines for `studio eval merge`, not a report");
    }
    // Where files go is checked before a policy is taught (they are created once it is).
    for (flag, path) in [("--outcomes", &args.outcomes), ("--out", &args.out)] {
        if let Some(p) = path {
            let folder = p.parent().filter(|d| !d.as_os_str().is_empty());
            if folder.is_some_and(|d| !d.is_dir()) {
                anyhow::bail!("{flag} {}: its folder does not exist", p.display());
            }
            if p.is_dir() {
                anyhow::bail!("{flag} {}: is a folder, not a file", p.display());
            }
        }
    }
    if let Some(dir) = &args.record
        && dir.exists()
        && !dir.is_dir()
    {
        anyhow::bail!("--record {}: is a file, not a folder", dir.display());
    }
    let work = tempfile::tempdir().context("creating a work folder")?;
    let campaign = match &args.suite {
        Some(name) => suite_campaign(&args, name, work.path())?,
        None => eval_campaign(&args, work.path())?,
    };
    // A shard whose file is already there and whole — this plan's, this shard, this code — has
    // run (a Job's retried pod, a requeued array task): done, nothing run again. Any other
    // file there is refused.
    if let (Some(out), Some(s)) = (&args.out, args.shard)
        && out.exists()
    {
        let done = crate::eval::read_shard(out).map_err(|e| {
            anyhow::anyhow!(
                "--out: {} exists and is not this shard's file ({e:#}); nothing was run",
                out.display()
            )
        })?;
        let h = &done.header;
        if h.plan_sha256 != campaign.spec.sha256() || h.shard != s || h.code_version != CODE_VERSION
        {
            anyhow::bail!(
                "--out: {} exists: shard {} of another plan or code ({}); nothing was run",
                out.display(),
                h.shard,
                h.code_version
            );
        }
        eprintln!(
            "shard {s}: {} is already whole ({} trials); nothing run again",
            out.display(),
            done.outcomes.len()
        );
        return Ok(());
    }
    let mut shard_file = match args.shard {
        Some(s) => Some(ShardWriter::create(args.out.as_deref(), s, &campaign.spec)?),
        None => None,
    };
    if let Some(dir) = &args.record {
        campaign.make_record_dirs(dir)?;
    }
    let mut outcomes = match &args.outcomes {
        Some(p) => Some(OutcomesFile {
            path: p.clone(),
            file: std::io::BufWriter::new(
                std::fs::File::create(p).with_context(|| format!("--outcomes {}", p.display()))?,
            ),
            error: None,
        }),
        None => None,
    };
    let planned = campaign.spec.trials();
    let total = planned
        .iter()
        .enumerate()
        .filter(|(i, _)| args.shard.is_none_or(|s| s.takes(*i)))
        .count() as u64;
    let prefix = match (&args.suite, args.shard) {
        (Some(_), None) => format!("suite {}", campaign.spec.name),
        (Some(_), Some(s)) => format!("suite {} shard {s}", campaign.spec.name),
        (None, None) => format!(
            "{} {}",
            campaign.spec.name,
            campaign.spec.cells[0].method.name()
        ),
        (None, Some(s)) => format!(
            "{} {} shard {s}",
            campaign.spec.name,
            campaign.spec.cells[0].method.name()
        ),
    };
    let mut progress = Progress::new(prefix, total);
    let several = campaign.spec.cells.len() > 1;
    let ran = campaign.run(
        args.shard,
        jobs,
        args.record.as_deref(),
        &AtomicBool::new(false),
        |i, o| {
            if let Some(f) = outcomes.as_mut() {
                f.write(o);
            }
            if let Some(f) = shard_file.as_mut() {
                f.trial(i, o);
            }
            let cell = &campaign.spec.cells[planned[i].cell].name;
            progress.trial(several.then_some(cell.as_str()), o);
        },
    )?;
    if let Some(f) = outcomes {
        f.finish()?;
    }
    progress.finish();
    if let (Some(f), Some(s)) = (shard_file, args.shard) {
        f.finish(ShardEnd {
            trials: ran.outcomes.len(),
            wall_secs: ran.wall_secs,
            jobs: ran.jobs,
        })?;
        eprintln!(
            "shard {s}: {} trials, {} succeeded, in {:.0} s{}",
            ran.outcomes.len(),
            ran.outcomes.iter().filter(|(_, o)| o.success).count(),
            ran.wall_secs,
            args.out
                .as_ref()
                .map(|p| format!("; wrote {}", p.display()))
                .unwrap_or_default()
        );
        return Ok(());
    }
    let outcomes: Vec<TrialOutcome> = ran.outcomes.into_iter().map(|(_, o)| o).collect();
    print_report(
        &campaign.spec,
        &outcomes,
        ran.wall_secs,
        ran.jobs,
        args.json,
    )
}

/// One `studio eval --task` as a campaign of one cell.
fn eval_campaign(args: &Args, work: &Path) -> anyhow::Result<Campaign> {
    let options = args.trial.options()?;
    args.policy.check()?;
    let name = args.task.as_deref().unwrap_or_default();
    let mut t = args.tasks.task(name)?;
    args.trial.apply_to(&mut t)?;
    let variants = if args.variants.is_empty() {
        t.file.variants.iter().map(|v| v.name.clone()).collect()
    } else {
        args.variants.clone()
    };
    let method = args.policy.method();
    let plan = EvalPlan {
        variants,
        trials: args.trials,
        method,
        first_seed: args.first_seed,
        options,
        jobs: 1,
    };
    plan.check(&t)?;
    let graph = args.policy.policy(&t, work)?;
    Ok(Campaign {
        spec: PlanSpec {
            kind: PlanKind::Eval,
            name: t.file.name.clone(),
            cells: vec![CellSpec {
                name: format!("{}-{}", t.file.name, method.name()),
                table: None,
                task: t.file.name.clone(),
                task_sha256: task_sha256(&t),
                variants: plan.variants.clone(),
                method,
                policy: args.policy.describe(),
                corrections: Vec::new(),
                flags: args.trial.words(),
                trials: plan.trials,
                first_seed: plan.first_seed,
                provenance: Provenance::of(&graph, plan.first_seed, plan.options.sensor),
                paper: Default::default(),
            }],
            not_built: Vec::new(),
        },
        cells: vec![CellRun {
            task: t,
            policy: graph,
            options: plan.options,
        }],
    })
}

/// `--suite`: its cells, their policies made.
fn suite_campaign(args: &Args, name: &str, work: &Path) -> anyhow::Result<Campaign> {
    if !args.variants.is_empty() || args.policy.given() || args.trial != TrialArgs::default() {
        anyhow::bail!(
            "--suite: its cells give their own variants, methods, policies and trial flags; \
             leave out --variants, --method, --policy, --demo and the trial flags"
        );
    }
    if args.trials == 0 || args.trials > crate::eval::MAX_TRIALS {
        anyhow::bail!(
            "--trials: {} is outside 1 to {}",
            args.trials,
            crate::eval::MAX_TRIALS
        );
    }
    let (path, suite) = SuiteFile::read(name)?;
    eprintln!(
        "suite {} ({}): {}",
        suite.name,
        path.display(),
        suite.description
    );
    let started = std::time::Instant::now();
    let c = prepare_suite(
        &suite,
        &args.tasks.path(),
        args.trials,
        args.first_seed,
        work,
        |what| eprintln!("making {what}"),
    )?;
    eprintln!(
        "suite {}: {} cells, {} trials, their policies made in {:.0} s",
        suite.name,
        c.spec.cells.len(),
        c.spec.trials().len(),
        started.elapsed().as_secs_f64()
    );
    Ok(c)
}

/// `studio eval merge`: the shards read, checked and merged, the report printed as an
/// unsharded run prints it.
fn merge(files: &[PathBuf], json: bool) -> anyhow::Result<()> {
    let m = crate::eval::merge(files)?;
    eprintln!(
        "merged {} shard files: {} trials",
        files.len(),
        m.outcomes.len()
    );
    print_report(&m.plan, &m.outcomes, m.wall_secs, m.jobs, json)
}

/// The report of a whole plan's outcomes: a task's table (or JSON), or a suite's Markdown (or
/// JSON).
fn print_report(
    plan: &PlanSpec,
    outcomes: &[TrialOutcome],
    wall_secs: f64,
    jobs: usize,
    json: bool,
) -> anyhow::Result<()> {
    match plan.kind {
        PlanKind::Eval => {
            let c = &plan.cells[0];
            let report = EvalReport::of(
                c.task.clone(),
                c.provenance.clone(),
                c.trials,
                outcomes,
                wall_secs,
                jobs,
            );
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print_table(&report);
            }
        }
        PlanKind::Suite => {
            let report = SuiteReport::of(plan, outcomes, wall_secs, jobs);
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", report.markdown());
            }
        }
    }
    Ok(())
}

/// The `--outcomes` file: a JSON line per trial, flushed as it ends; the first write error
/// kept for the end (the trials go on).
struct OutcomesFile {
    path: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
    error: Option<anyhow::Error>,
}

impl OutcomesFile {
    fn write(&mut self, o: &TrialOutcome) {
        let written = serde_json::to_string(o)
            .map_err(anyhow::Error::from)
            .and_then(|line| Ok(writeln!(self.file, "{line}").and_then(|_| self.file.flush())?));
        if let Err(e) = written {
            self.error.get_or_insert(e);
        }
    }

    fn finish(self) -> anyhow::Result<()> {
        match self.error {
            Some(e) => Err(e.context(format!("writing --outcomes {}", self.path.display()))),
            None => Ok(()),
        }
    }
}

/// Progress on stderr: a bar on a terminal; without one (a log, CI), where the bar draws
/// nothing, a line per trial.
struct Progress {
    bar: indicatif::ProgressBar,
    lines: bool,
    prefix: String,
    total: u64,
    done: u64,
    succeeded: u64,
}

impl Progress {
    fn new(prefix: String, total: u64) -> Self {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} trials, {elapsed} (eta {eta}) {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_prefix(prefix.clone());
        Progress {
            bar,
            lines: !std::io::IsTerminal::is_terminal(&std::io::stderr()),
            prefix,
            total,
            done: 0,
            succeeded: 0,
        }
    }

    /// A trial ended (`cell`: which, when there are several).
    fn trial(&mut self, cell: Option<&str>, o: &TrialOutcome) {
        self.succeeded += u64::from(o.success);
        self.done += 1;
        if self.lines {
            eprintln!(
                "{} {}/{}: {}{} seed {} {} (force {:.0} % of F_m)",
                self.prefix,
                self.done,
                self.total,
                cell.map(|c| format!("{c} ")).unwrap_or_default(),
                o.variant,
                o.seed,
                o.failure.as_deref().unwrap_or("succeeded"),
                100.0 * o.force.max_ratio
            );
        }
        self.bar.set_message(format!(
            "{} succeeded; last: {} seed {}",
            self.succeeded, o.variant, o.seed
        ));
        self.bar.inc(1);
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn print_table(report: &EvalReport) {
    for r in &report.results {
        println!(
            "{:<12} {:<20} {:>2}/{:<2} stages {:?}  max force {:.1} N ({:.0} % of F_m), raw peak {:.1} N",
            r.variant,
            r.method.name(),
            r.successes,
            r.trials,
            r.stages,
            r.max_force_n,
            100.0 * r.max_force_ratio,
            r.max_raw_force_n
        );
        for (f, n) in &r.failures {
            println!("    {n}× {f}");
        }
        if let Some(at) = &r.max_force_at {
            println!(
                "    largest force: seed {} in {} at {:.2} s",
                at.seed,
                at.node.as_deref().unwrap_or("no node"),
                at.at_secs
            );
        }
        let errors: Vec<[f64; 2]> = r
            .outcomes
            .iter()
            .filter_map(|o| o.alignment_error)
            .collect();
        if !errors.is_empty() {
            let n = errors.len() as f64;
            let worst = errors
                .iter()
                .fold([0.0f64; 2], |w, e| [w[0].max(e[0]), w[1].max(e[1])]);
            println!(
                "    visual alignment in {} trials: error mean {:.2} mm {:.2}°, largest {:.2} mm {:.2}°",
                errors.len(),
                errors.iter().map(|e| e[0]).sum::<f64>() / n,
                errors.iter().map(|e| e[1]).sum::<f64>() / n,
                worst[0],
                worst[1]
            );
        }
        let servos: Vec<(usize, f64, &str)> = r
            .outcomes
            .iter()
            .flat_map(|o| &o.events)
            .filter_map(|e| match e {
                lfd::executor::ExecEvent::Servoed {
                    looks,
                    moved_m,
                    report,
                    ..
                } => Some((*looks, *moved_m, report.as_str())),
                _ => None,
            })
            .collect();
        if !servos.is_empty() {
            let n = servos.len() as f64;
            let unaligned = servos
                .iter()
                .filter(|s| s.2.starts_with("no alignment"))
                .count();
            println!(
                "    plane servo {} times: slid the hand {:.1} mm on average (largest {:.1} mm), \
                 {:.1} looks; no alignment {} times",
                servos.len(),
                1e3 * servos.iter().map(|s| s.1).sum::<f64>() / n,
                1e3 * servos.iter().map(|s| s.1).fold(0.0, f64::max),
                servos.iter().map(|s| s.0 as f64).sum::<f64>() / n,
                unaligned
            );
        }
        for (seed, ratio) in &r.over_force_limit {
            println!(
                "    seed {seed}: force {:.0} % of F_m, past the controller's tolerance",
                100.0 * ratio
            );
        }
    }
    println!(
        "{:.1} trials/min, {:.1}× real time, {} at once",
        report.trials_per_minute, report.real_time_factor, report.jobs
    );
}

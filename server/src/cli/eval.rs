//! `studio eval`: a method over trials on task variants (the paper's Table II) — progress on
//! stderr (a bar on a terminal, a line per trial otherwise), every outcome as JSON Lines as it
//! ends (`--outcomes`), the report as a table or JSON.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;

use super::args::{PolicyArgs, TasksDir, TrialArgs};
use crate::eval::{EvalPlan, EvalReport, TrialOutcome, evaluate};

/// Evaluate a method over trials on task variants (paper Table II).
#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long)]
    task: String,
    /// Comma-separated variants (default: all).
    #[arg(long, value_delimiter = ',')]
    variants: Vec<String>,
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
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let options = args.trial.options()?;
    args.policy.check()?;
    let mut t = args.tasks.task(&args.task)?;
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
        jobs: args.jobs.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
        }),
    };
    plan.check(&t)?;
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
    let work = tempfile::tempdir().context("creating a work folder")?;
    let graph = args.policy.policy(&t, work.path())?;
    let total = (plan.trials * plan.variants.len()) as u64;
    let mut progress = Progress::new(format!("{} {}", t.file.name, method.name()), total);
    let report = evaluate(&t, &graph, &plan, |o| {
        if let Some(f) = outcomes.as_mut() {
            f.write(o);
        }
        progress.trial(o);
    })?;
    if let Some(f) = outcomes {
        f.finish()?;
    }
    progress.finish();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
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

    fn trial(&mut self, o: &TrialOutcome) {
        self.succeeded += u64::from(o.success);
        self.done += 1;
        if self.lines {
            eprintln!(
                "{} {}/{}: {} seed {} {} (force {:.0} % of F_m)",
                self.prefix,
                self.done,
                self.total,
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

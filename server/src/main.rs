//! `studio`: EC Studio's command line — the server, benchmarks, experiments, recordings.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};
use studio_server::{app, bench, experiments, paths, plot, record};

#[derive(Parser, Debug)]
#[command(
    name = "studio",
    version,
    about = "EC Studio: teach contact-rich skills from one demonstration"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

/// How trials run (`studio run`, `studio eval`).
#[derive(clap::Args, Debug)]
struct TrialArgs {
    /// Keep the fixtures where the scene puts them.
    #[arg(long)]
    fixed_fixtures: bool,
    /// Approach expected contacts at this speed, m/s (default 0.02; Table I's twist limit is
    /// 0.03).
    #[arg(long)]
    approach_speed: Option<f64>,
}

impl TrialArgs {
    /// The trial options these ask for, checked.
    fn options(&self) -> anyhow::Result<studio_server::eval::TrialOptions> {
        if let Some(v) = self.approach_speed
            && !(v > 0.0 && v <= 0.1)
        {
            anyhow::bail!("--approach-speed: {v} m/s is outside (0, 0.1]");
        }
        Ok(studio_server::eval::TrialOptions {
            perturb_fixtures: !self.fixed_fixtures,
            approach_speed_m_s: self.approach_speed,
            ..Default::default()
        })
    }
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run the studio server with the simulated cell.
    Serve {
        /// Address to listen on.
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: SocketAddr,
        /// Scene file (MJCF) of the cell.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Where recordings go.
        #[arg(long, default_value = "recordings")]
        recordings: PathBuf,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
    /// Experiments of the paper in the simulated cell.
    Experiment {
        #[command(subcommand)]
        what: ExperimentCmd,
    },
    /// List the tasks (task files under assets/tasks or --tasks-dir).
    Tasks {
        #[arg(long)]
        tasks_dir: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Record a task's scripted demonstration (through the kinesthetic teaching hand).
    Demo {
        #[arg(long)]
        task: String,
        /// Variant (default: the one the task's demo is written for).
        #[arg(long)]
        variant: Option<String>,
        /// Seed of the hand tremor.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        tasks_dir: Option<PathBuf>,
    },
    /// Segment a recorded demonstration (paper Sec. V-A) and fit its constraint models.
    Segment {
        /// The recording (MCAP).
        recording: PathBuf,
        /// Print segments, fits, the un-augmented policy and the plot data as JSON.
        #[arg(long)]
        json: bool,
        /// Draw the paper's Fig. 3 layout to this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// The policy graph format.
    Policy {
        #[command(subcommand)]
        what: PolicyCmd,
    },
    /// Teach a task from one demonstration: segment it, let the robot augment the policy in
    /// the cell, write the policy graph.
    Teach {
        #[arg(long)]
        task: String,
        /// Variant the demonstration is (or was) made on (default: the task's demo variant).
        #[arg(long)]
        variant: Option<String>,
        /// A recorded demonstration (MCAP); without it, the task's scripted person demonstrates.
        #[arg(long)]
        demo: Option<PathBuf>,
        /// Seed of the scripted person's tremor.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Where the policy graph goes (JSON).
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        tasks_dir: Option<PathBuf>,
        /// Print the teaching report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run a policy once on a task variant (start pose and fixtures perturbed by the seed).
    Run {
        #[arg(long)]
        policy: PathBuf,
        #[arg(long)]
        task: String,
        #[arg(long)]
        variant: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        tasks_dir: Option<PathBuf>,
        #[command(flatten)]
        trial: TrialArgs,
        /// Record the run to this MCAP file.
        #[arg(long)]
        record: Option<PathBuf>,
        /// Draw the run's contact force against time, with the nodes and the wrench limit, to
        /// this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Evaluate a method over trials on task variants (paper Table II).
    Eval {
        #[arg(long)]
        task: String,
        /// Comma-separated variants (default: all).
        #[arg(long, value_delimiter = ',')]
        variants: Vec<String>,
        #[arg(long, default_value_t = 20)]
        trials: usize,
        #[arg(long, value_enum, default_value_t = studio_server::eval::Method::Ec)]
        method: studio_server::eval::Method,
        /// The EC policy (default: teach one from the task's demonstration first).
        #[arg(long)]
        policy: Option<PathBuf>,
        /// The demonstration the baselines replay (default: the task's scripted one, seed 0).
        #[arg(long)]
        demo: Option<PathBuf>,
        /// Seed of the first trial.
        #[arg(long, default_value_t = 0)]
        first_seed: u64,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        tasks_dir: Option<PathBuf>,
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
    },
    /// Record a short free-space run of the cell to an MCAP file.
    Record {
        /// Output file.
        #[arg(long)]
        out: PathBuf,
        /// Length of the run, s.
        #[arg(long, default_value_t = 5.0)]
        secs: f64,
    },
}

#[derive(Subcommand, Debug)]
enum BenchCmd {
    /// Controller compute per tick, the full loop's real-time factor and raw MuJoCo stepping.
    Control {
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Simulated seconds per run.
        #[arg(long, default_value_t = 10.0)]
        secs: f64,
        /// Repetitions (medians are reported).
        #[arg(long, default_value_t = 5)]
        repetitions: usize,
    },
    /// Condat TVD ns/sample against the tv1d crate, and a 60 s segmentation.
    Tvd {
        #[arg(long)]
        json: bool,
        #[arg(long, default_value_t = 1_000_000)]
        samples: usize,
        #[arg(long, default_value_t = 7)]
        repetitions: usize,
    },
}

#[derive(Subcommand, Debug)]
enum PolicyCmd {
    /// Print the JSON Schema of policy graphs.
    Schema,
    /// Check a policy graph file; print it as Graphviz DOT with --dot.
    Check {
        file: PathBuf,
        #[arg(long)]
        dot: bool,
    },
}

#[derive(Subcommand, Debug)]
enum ExperimentCmd {
    /// Paper Fig. 8: contact force under wrench limits 5/10 N and stiffness 500–2500 N/m.
    ContactForce {
        /// Print JSON (without the curves).
        #[arg(long)]
        json: bool,
        /// Write the ten force curves to this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Approach speed, m/s (Fig. 8: 0.02; Table I's V_m: 0.03).
        #[arg(long, default_value_t = experiments::contact_force::APPROACH_SPEED_M_S)]
        speed: f64,
    },
}

fn load_task(tasks_dir: Option<PathBuf>, name: &str) -> anyhow::Result<studio_server::tasks::Task> {
    let dir = tasks_dir.unwrap_or_else(paths::tasks_dir);
    let all = studio_server::tasks::load_tasks(&dir);
    let mut names = Vec::new();
    for t in all.into_iter().flatten() {
        if t.file.name == name {
            return Ok(t);
        }
        names.push(t.file.name);
    }
    anyhow::bail!(
        "--task: no task '{name}' in {} (tasks: {})",
        dir.display(),
        names.join(", ")
    )
}

fn read_policy(path: &std::path::Path) -> anyhow::Result<lfd::policy_graph::PolicyGraph> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    lfd::policy_graph::PolicyGraph::from_json(&text).with_context(|| path.display().to_string())
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command {
        Cmd::Serve {
            addr,
            scene,
            recordings,
        } => {
            let scene = scene.unwrap_or_else(|| paths::scene("cell.xml"));
            let rt = tokio::runtime::Runtime::new().context("starting the async runtime")?;
            rt.block_on(app::serve(addr, scene, recordings))
        }
        Cmd::Bench {
            what:
                BenchCmd::Control {
                    json,
                    secs,
                    repetitions,
                },
        } => {
            let b = bench::control(secs, repetitions)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "controller compute per tick: p50 {:.2} µs, p99 {:.2} µs (max {:.1} µs)",
                    b.controller_p50_us, b.controller_p99_us, b.controller_max_us
                );
                println!(
                    "full loop headless: {:.1}× real time; raw MuJoCo: {:.1}× real time; ratio {:.0} %",
                    b.full_loop_rtf,
                    b.raw_mujoco_rtf,
                    100.0 * b.full_over_raw
                );
            }
            Ok(())
        }
        Cmd::Bench {
            what:
                BenchCmd::Tvd {
                    json,
                    samples,
                    repetitions,
                },
        } => {
            let b = bench::tvd(samples, repetitions);
            if json {
                println!("{}", serde_json::to_string_pretty(&b)?);
            } else {
                println!(
                    "TVD on {} samples: ours {:.2} ns/sample, tv1d {:.2} ns/sample (ours/tv1d {:.2}); 60 s segmentation {:.2} ms",
                    b.samples,
                    b.ours_ns_per_sample,
                    b.tv1d_ns_per_sample,
                    b.ours_over_tv1d,
                    b.segmentation_60s_ms
                );
            }
            Ok(())
        }
        Cmd::Segment {
            recording,
            json,
            plot: png,
        } => {
            let report =
                studio_server::segment::segment_recording(&recording, &Default::default())?;
            if let Some(p) = &png {
                let title = format!(
                    "{} — {} segments",
                    recording.display(),
                    report.segmentation.segments.len()
                );
                plot::segmentation_png(&report.segmentation, &title, p)?;
                eprintln!("wrote {}", p.display());
            }
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else if png.is_none() {
                for (i, s) in report.segmentation.segments.iter().enumerate() {
                    println!(
                        "{:>2}  {:>7.3}–{:>7.3} s  {:<10}  {:>5.1} N  moved {:>5.1} cm  turned {:>5.1}°",
                        i + 1,
                        s.start_secs,
                        s.end_secs,
                        format!("{:?}", s.label),
                        s.mean_force_n,
                        100.0 * s.displacement_m,
                        s.rotation_rad.to_degrees()
                    );
                }
                for d in &report.segmentation.diagnostics {
                    eprintln!("note: {d}");
                }
            }
            Ok(())
        }
        Cmd::Policy {
            what: PolicyCmd::Schema,
        } => {
            println!("{}", lfd::policy_graph::policy_graph_schema());
            Ok(())
        }
        Cmd::Policy {
            what: PolicyCmd::Check { file, dot },
        } => {
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("reading {}", file.display()))?;
            let g = lfd::policy_graph::PolicyGraph::from_json(&text)
                .with_context(|| file.display().to_string())?;
            if dot {
                print!("{}", g.to_dot());
            } else {
                println!(
                    "{}: valid, version {}, {} nodes, {} edges",
                    file.display(),
                    g.version,
                    g.nodes.len(),
                    g.edges.len()
                );
            }
            Ok(())
        }
        Cmd::Tasks { tasks_dir, json } => {
            let dir = tasks_dir.unwrap_or_else(paths::tasks_dir);
            let results = studio_server::tasks::load_tasks(&dir);
            let mut ok = Vec::new();
            let mut failed = false;
            for r in results {
                match r {
                    Ok(t) => ok.push(t),
                    Err(e) => {
                        failed = true;
                        eprintln!("error: {e}");
                    }
                }
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&ok)?);
            } else {
                for t in &ok {
                    let variants: Vec<&str> =
                        t.file.variants.iter().map(|v| v.name.as_str()).collect();
                    println!(
                        "{:<20} {:<16} variants: {}",
                        t.file.name,
                        t.file.profile,
                        variants.join(", ")
                    );
                }
            }
            if failed {
                anyhow::bail!("some tasks in {} did not load (see above)", dir.display());
            }
            Ok(())
        }
        Cmd::Demo {
            task,
            variant,
            seed,
            out,
            tasks_dir,
        } => {
            let dir = tasks_dir.unwrap_or_else(paths::tasks_dir).join(&task);
            let t = studio_server::tasks::load_task(&dir)?;
            let variant = variant.unwrap_or_else(|| t.file.demo.variant.clone());
            let summary = studio_server::demo::record_demo(&t, &variant, seed, &out)?;
            println!("{}", serde_json::to_string_pretty(&summary)?);
            if let Some(p) = &summary.problem {
                anyhow::bail!("the demonstration did not go as scripted: {p}");
            }
            Ok(())
        }
        Cmd::Experiment {
            what:
                ExperimentCmd::ContactForce {
                    json,
                    plot: png,
                    speed,
                },
        } => {
            if !(speed > 0.0 && speed <= 0.2) {
                anyhow::bail!("--speed: {speed} m/s is outside (0, 0.2]");
            }
            let settings = experiments::contact_force::ContactForceSettings {
                approach_speed_m_s: speed,
                ..Default::default()
            };
            let cases = experiments::contact_force::run_all(&settings)?;
            if let Some(p) = &png {
                plot::contact_force_png(&cases, p)?;
                eprintln!("wrote {}", p.display());
            }
            if json {
                let summary: Vec<_> = cases
                    .iter()
                    .map(|c| {
                        serde_json::json!({
                            "wrench_limit_n": c.wrench_limit_n,
                            "stiffness_n_per_m": c.stiffness_n_per_m,
                            "contact_time_secs": c.contact_time_secs,
                            "steady_force_n": c.steady_force_n,
                            "peak_force_n": c.peak_force_n,
                            "filtered_peak_force_n": c.filtered_peak_force_n,
                        })
                    })
                    .collect();
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                for c in &cases {
                    println!(
                        "F_m {:>4.1} N  K {:>6.0} N/m  steady {:>6.2} N  peak {:>6.2} N  \
                         filtered peak {:>6.2} N ({:>3.0} % of F_m)",
                        c.wrench_limit_n,
                        c.stiffness_n_per_m,
                        c.steady_force_n,
                        c.peak_force_n,
                        c.filtered_peak_force_n,
                        100.0 * c.filtered_peak_force_n / c.wrench_limit_n
                    );
                }
            }
            Ok(())
        }
        Cmd::Teach {
            task,
            variant,
            demo,
            seed,
            out,
            tasks_dir,
            json,
        } => {
            let t = load_task(tasks_dir, &task)?;
            let variant = variant.unwrap_or_else(|| t.file.demo.variant.clone());
            t.variant(&variant)?;
            let work = out
                .parent()
                .map(|p| p.to_path_buf())
                .unwrap_or_else(|| PathBuf::from("."));
            let report = studio_server::teach::teach(&t, &variant, demo.as_deref(), seed, &work)?;
            std::fs::write(&out, report.policy.to_json())
                .with_context(|| format!("writing {}", out.display()))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "{} segments → {} primitives: {}",
                    report.segments,
                    report.policy.nodes.len(),
                    report
                        .policy
                        .nodes
                        .iter()
                        .map(|n| format!("{} {:?} (expects {:?})", n.id, n.kind, n.expected_event))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                println!("augmentation: {:.1} s of probing", report.augmentation_secs);
            }
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Cmd::Run {
            policy,
            task,
            variant,
            seed,
            json,
            tasks_dir,
            trial,
            record,
            plot: png,
        } => {
            let opts = studio_server::eval::TrialOptions {
                record,
                trace: png.is_some(),
                ..trial.options()?
            };
            let t = load_task(tasks_dir, &task)?;
            t.variant(&variant)?;
            let g = read_policy(&policy)?;
            studio_server::eval::check_policy_for_task(&g, &t)?;
            let method = if g.nodes.len() == 1 && g.nodes[0].id == "trajectory" {
                studio_server::eval::Method::TrajectoryTransfer
            } else {
                studio_server::eval::Method::Ec
            };
            let o = studio_server::eval::run_trial(&t, &variant, &g, method, seed, opts)?;
            if let Some(p) = &png {
                plot::run_png(&o, &t.file.name, p)?;
                eprintln!("wrote {}", p.display());
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&o)?);
            } else {
                println!(
                    "{} on {} seed {}: {} ({:.1} s simulated, {:.1} s wall; max force {:.1} N, \
                     {:.0} % of F_m, in {})",
                    policy.display(),
                    variant,
                    seed,
                    if o.success { "success" } else { "failure" },
                    o.sim_secs,
                    o.wall_secs,
                    o.force.max_force_n,
                    100.0 * o.force.max_ratio,
                    o.force_node.as_deref().unwrap_or("no node")
                );
                if let Some(f) = &o.failure {
                    println!("  {f}");
                }
                if let Some(r) = &o.correction {
                    println!("  correction requested: {}", r.message);
                }
            }
            Ok(())
        }
        Cmd::Eval {
            task,
            variants,
            trials,
            method,
            policy,
            demo,
            first_seed,
            json,
            tasks_dir,
            trial,
            outcomes,
            jobs,
        } => {
            let options = trial.options()?;
            use studio_server::eval::{EvalPlan, Method, baseline_policy, evaluate};
            let t = load_task(tasks_dir, &task)?;
            let variants = if variants.is_empty() {
                t.file.variants.iter().map(|v| v.name.clone()).collect()
            } else {
                variants
            };
            let plan = EvalPlan {
                variants,
                trials,
                method,
                first_seed,
                options,
                jobs: jobs.unwrap_or_else(|| {
                    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
                }),
            };
            plan.check(&t)?;
            let mut outcomes_file = match &outcomes {
                Some(p) => Some(std::io::BufWriter::new(
                    std::fs::File::create(p)
                        .with_context(|| format!("--outcomes {}", p.display()))?,
                )),
                None => None,
            };
            let work = tempfile::tempdir().context("creating a work folder")?;
            let graph = match (method, &policy) {
                (Method::Ec, Some(p)) => read_policy(p)?,
                (Method::Ec, None) => {
                    eprintln!("teaching {} from its demonstration…", t.file.name);
                    let v = t.file.demo.variant.clone();
                    studio_server::teach::teach(&t, &v, demo.as_deref(), 0, work.path())?.policy
                }
                (_, _) => {
                    let path = match &demo {
                        Some(d) => d.clone(),
                        None => {
                            let out = work.path().join("demo.mcap");
                            studio_server::demo::record_demo(&t, &t.file.demo.variant, 0, &out)?;
                            out
                        }
                    };
                    let d = studio_server::teach::load_demonstration(&path)?;
                    baseline_policy(&d, &t.file.name)
                }
            };
            studio_server::eval::check_policy_for_task(&graph, &t)?;
            let total = (plan.trials * plan.variants.len()) as u64;
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{prefix} [{bar:30}] {pos}/{len} trials, {elapsed} (eta {eta}) {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_prefix(format!("{} {}", t.file.name, method.name()));
            // Without a terminal (a log, CI) the bar draws nothing: a line per trial instead.
            let lines = !std::io::IsTerminal::is_terminal(&std::io::stderr());
            let mut ok = 0usize;
            let mut done = 0usize;
            let mut write_error = None;
            let report = evaluate(&t, &graph, &plan, |o| {
                ok += usize::from(o.success);
                done += 1;
                if let Some(f) = outcomes_file.as_mut() {
                    use std::io::Write;
                    let written = serde_json::to_string(o)
                        .map_err(anyhow::Error::from)
                        .and_then(|line| Ok(writeln!(f, "{line}").and_then(|_| f.flush())?));
                    if let Err(e) = written {
                        write_error.get_or_insert(e);
                    }
                }
                if lines {
                    eprintln!(
                        "{} {} {done}/{total}: {} seed {} {} (force {:.0} % of F_m)",
                        t.file.name,
                        method.name(),
                        o.variant,
                        o.seed,
                        o.failure.as_deref().unwrap_or("succeeded"),
                        100.0 * o.force.max_ratio
                    );
                }
                bar.set_message(format!(
                    "{ok} succeeded; last: {} seed {}",
                    o.variant, o.seed
                ));
                bar.inc(1);
            })?;
            if let Some(e) = write_error {
                return Err(e.context(format!(
                    "writing --outcomes {}",
                    outcomes
                        .as_ref()
                        .map(|p| p.display().to_string())
                        .unwrap_or_default()
                )));
            }
            bar.finish_and_clear();
            if json {
                let mut v = serde_json::to_value(&report)?;
                // Per-trial detail only on request of a single run (`studio run`): keep the
                // report readable.
                if let Some(rs) = v.get_mut("results").and_then(|r| r.as_array_mut()) {
                    for r in rs {
                        if let Some(o) = r.as_object_mut() {
                            o.remove("outcomes");
                        }
                    }
                }
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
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
            Ok(())
        }
        Cmd::Record { out, secs } => {
            let n = record::free_space_run(&paths::scene("cell.xml"), &out, secs)?;
            eprintln!("wrote {} ({n} ticks)", out.display());
            Ok(())
        }
    }
}

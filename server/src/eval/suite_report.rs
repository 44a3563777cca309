//! A suite's report: every cell's rows (a variant under a method, as [`VariantReport`]) with
//! the paper's figure beside and the bar it sets at this many trials, the cells the build
//! cannot run yet, and where ours falls short — the same from one process or from shards
//! merged, but for the timing. As JSON, and as Markdown for a reader.

use serde::Serialize;

use super::campaign::{CellSpec, NotBuilt, PaperFigure, PlanSpec};
use super::method::Method;
use super::report::{VariantReport, summarise};
use super::trial::TrialOutcome;

/// One variant of a cell beside the paper.
#[derive(Debug, Clone, Serialize)]
pub struct PaperBeside {
    pub variant: String,
    pub paper: PaperFigure,
    /// Per success stage (or `success`): the least successes at the paper's rate at this
    /// many trials, and ours.
    pub bar: Vec<(String, usize, usize)>,
    /// Ours at least the paper's rate in every stage it gives.
    pub meets: bool,
}

/// A cell: what it is, its rows, and the paper beside them.
#[derive(Debug, Clone, Serialize)]
pub struct CellReport {
    pub cell: CellSpec,
    pub results: Vec<VariantReport>,
    pub paper: Vec<PaperBeside>,
}

/// A whole suite.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteReport {
    pub suite: String,
    pub cells: Vec<CellReport>,
    pub not_built: Vec<NotBuilt>,
    /// The EC cells under the paper's rate, in words (the baselines' figures are beside, not
    /// a bar).
    pub short_of_the_paper: Vec<String>,
    pub trials: usize,
    pub successes: usize,
    pub wall_secs: f64,
    pub sim_secs: f64,
    pub trials_per_minute: f64,
    pub jobs: usize,
}

impl SuiteReport {
    /// The report of `outcomes` (every trial of `plan`, in plan order).
    pub fn of(plan: &PlanSpec, outcomes: &[TrialOutcome], wall_secs: f64, jobs: usize) -> Self {
        let trials = plan.trials();
        let mut cells = Vec::new();
        let mut short = Vec::new();
        for (c, spec) in plan.cells.iter().enumerate() {
            let mine: Vec<TrialOutcome> = trials
                .iter()
                .zip(outcomes)
                .filter(|(t, _)| t.cell == c)
                .map(|(_, o)| o.clone())
                .collect();
            let results = summarise(&mine);
            // Stages in the order the variant's success predicate lists them.
            let order: Vec<String> = mine
                .first()
                .map(|o| o.stages.iter().map(|s| s.stage.clone()).collect())
                .unwrap_or_default();
            let rank = |s: &str| order.iter().position(|x| x == s).unwrap_or(usize::MAX);
            let paper: Vec<PaperBeside> = results
                .iter()
                .filter_map(|r| {
                    let figure = spec.paper.get(&r.variant)?;
                    let bar: Vec<(String, usize, usize)> = match figure {
                        PaperFigure::Success(f) => {
                            vec![("success".into(), f.scaled_to(r.trials), r.successes)]
                        }
                        PaperFigure::Stages(m) => {
                            let mut b: Vec<(String, usize, usize)> = m
                                .iter()
                                .map(|(s, f)| {
                                    (
                                        s.clone(),
                                        f.scaled_to(r.trials),
                                        r.stages.get(s).copied().unwrap_or(0),
                                    )
                                })
                                .collect();
                            b.sort_by_key(|(s, _, _)| rank(s));
                            b
                        }
                    };
                    let meets = bar.iter().all(|(_, need, ours)| ours >= need);
                    Some(PaperBeside {
                        variant: r.variant.clone(),
                        paper: figure.clone(),
                        bar,
                        meets,
                    })
                })
                .collect();
            if spec.method == Method::Ec {
                for p in paper.iter().filter(|p| !p.meets) {
                    short.push(format!(
                        "{} {}: {}",
                        spec.name,
                        p.variant,
                        p.bar
                            .iter()
                            .map(|(s, need, ours)| format!("{s} {ours}, the paper's rate {need}"))
                            .collect::<Vec<_>>()
                            .join("; ")
                    ));
                }
            }
            cells.push(CellReport {
                cell: spec.clone(),
                results,
                paper,
            });
        }
        let sim_secs: f64 = outcomes.iter().map(|o| o.sim_secs).sum();
        SuiteReport {
            suite: plan.name.clone(),
            cells,
            not_built: plan.not_built.clone(),
            short_of_the_paper: short,
            trials: outcomes.len(),
            successes: outcomes.iter().filter(|o| o.success).count(),
            wall_secs,
            sim_secs,
            trials_per_minute: outcomes.len() as f64 / (wall_secs / 60.0).max(1e-9),
            jobs,
        }
    }

    /// The report as Markdown: a row per cell and variant, the paper beside.
    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let first = self.cells.first().map(|c| &c.cell);
        md.push_str(&format!(
            "# Suite `{}`: {} trials, {} succeeded\n\n",
            self.suite, self.trials, self.successes
        ));
        if let Some(c) = first {
            md.push_str(&format!(
                "Code {}, seeds from {}, sensor: {}.\n\n",
                c.provenance.code_version, c.first_seed, c.provenance.sensor
            ));
        }
        md.push_str(
            "| table | task | variant | method | policy | flags | ours | paper | at the paper's \
             rate | failures | largest force |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in &self.cells {
            let s = &c.cell;
            let policy = if s.corrections.is_empty() {
                s.policy.clone()
            } else {
                format!("{} + {}", s.policy, s.corrections.join(" + "))
            };
            for r in &c.results {
                let beside = c.paper.iter().find(|p| p.variant == r.variant);
                let ours = match beside {
                    Some(p) if matches!(p.paper, PaperFigure::Stages(_)) => p
                        .bar
                        .iter()
                        .map(|(st, _, ours)| format!("{st} {ours}/{}", r.trials))
                        .collect::<Vec<_>>()
                        .join(", "),
                    _ => format!("{}/{}", r.successes, r.trials),
                };
                let (paper, bar) = match beside {
                    None => ("—".to_string(), "—".to_string()),
                    Some(p) => (
                        match &p.paper {
                            PaperFigure::Success(f) => f.to_string(),
                            PaperFigure::Stages(m) => p
                                .bar
                                .iter()
                                .filter_map(|(st, _, _)| m.get(st).map(|f| format!("{st} {f}")))
                                .collect::<Vec<_>>()
                                .join(", "),
                        },
                        format!(
                            "{} {}",
                            p.bar
                                .iter()
                                .map(|(_, need, _)| format!("≥ {need}"))
                                .collect::<Vec<_>>()
                                .join(", "),
                            match (p.meets, s.method) {
                                (true, _) => "✓",
                                (false, Method::Ec) => "**short**",
                                (false, _) => "(below; a baseline)",
                            }
                        ),
                    ),
                };
                let failures = if r.failures.is_empty() {
                    "—".to_string()
                } else {
                    r.failures
                        .iter()
                        .map(|(f, n)| format!("{n}× {f}"))
                        .collect::<Vec<_>>()
                        .join("; ")
                        .replace('|', "\\|")
                };
                md.push_str(&format!(
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} N ({:.2} F_m) |\n",
                    s.table.as_deref().unwrap_or("—"),
                    s.task,
                    r.variant,
                    s.method.name(),
                    policy,
                    if s.flags.is_empty() {
                        "—".to_string()
                    } else {
                        format!("`{}`", s.flags.join(" "))
                    },
                    ours,
                    paper,
                    bar,
                    failures,
                    r.max_force_n,
                    r.max_force_ratio
                ));
            }
        }
        if !self.not_built.is_empty() {
            md.push_str(
                "\nNot in this build yet (no cell runs them):\n\n| table | task | paper | why \
                 |\n|---|---|---|---|\n",
            );
            for n in &self.not_built {
                md.push_str(&format!(
                    "| {} | {} | {} | {} |\n",
                    n.table, n.task, n.paper, n.reason
                ));
            }
        }
        md.push_str(&format!(
            "\nEC cells under the paper's rate: {}.\n\n{} trials in {:.0} s ({:.1} trials/min, \
             {} at once).\n",
            if self.short_of_the_paper.is_empty() {
                "none".to_string()
            } else {
                self.short_of_the_paper.join("; ")
            },
            self.trials,
            self.wall_secs,
            self.trials_per_minute,
            self.jobs
        ));
        md
    }
}

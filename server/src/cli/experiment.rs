//! `studio experiment`: the paper's experiments in the simulated cell.

use std::path::PathBuf;

use crate::experiments::alignment;
use crate::experiments::contact_force::{self, ContactForceSettings};
use crate::plot;

/// Experiments of the paper in the simulated cell.
#[derive(clap::Subcommand, Debug)]
pub enum Args {
    /// Paper Fig. 8: contact force under wrench limits 5/10 N and stiffness 500–2500 N/m.
    ContactForce {
        /// Print JSON (without the curves).
        #[arg(long)]
        json: bool,
        /// Write the ten force curves to this PNG.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Approach speed, m/s (Fig. 8: 0.02; Table I's V_m: 0.03).
        #[arg(long, default_value_t = contact_force::APPROACH_SPEED_M_S)]
        speed: f64,
    },
    /// The appendix: visual alignment's error from 10 start poses on a 15 cm circle around a
    /// target over the puzzle board, with and without vision-based augmentation, in the
    /// default and the extra light.
    Appendix {
        #[arg(long)]
        json: bool,
        /// How many start poses.
        #[arg(long, default_value_t = 10)]
        starts: usize,
    },
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (json, png, speed) = match args {
        Args::ContactForce { json, plot, speed } => (json, plot, speed),
        Args::Appendix { json, starts } => return appendix(json, starts),
    };
    if !(speed > 0.0 && speed <= 0.2) {
        anyhow::bail!("--speed: {speed} m/s is outside (0, 0.2]");
    }
    let settings = ContactForceSettings {
        approach_speed_m_s: speed,
        ..Default::default()
    };
    let cases = contact_force::run_all(&settings)?;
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

fn appendix(json: bool, starts: usize) -> anyhow::Result<()> {
    if !(1..=100).contains(&starts) {
        anyhow::bail!("--starts: {starts} is outside 1..=100");
    }
    let task = crate::tasks::find_task(&crate::paths::tasks_dir(), "insertion_puzzle")?;
    let settings = alignment::AppendixSettings {
        starts,
        ..Default::default()
    };
    let cases = alignment::run(&task, &settings)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&cases)?);
        return Ok(());
    }
    for c in &cases {
        println!(
            "{:<13} {:<9} {:>4} features  aligned {:>2}/{}  mean error {:>6.2} mm {:>6.3}°",
            if c.extra_light {
                "extra light"
            } else {
                "default light"
            },
            if c.augmented { "augmented" } else { "plain" },
            c.features,
            c.aligned,
            c.trials.len(),
            c.mean_mm,
            c.mean_deg
        );
        for t in c.trials.iter().filter(|t| t.failure.is_some()) {
            println!(
                "    start {}: {}",
                t.start,
                t.failure.as_deref().unwrap_or("")
            );
        }
    }
    Ok(())
}

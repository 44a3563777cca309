//! `studio experiment`: the paper's experiments in the simulated cell.

use std::path::PathBuf;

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
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Args::ContactForce {
        json,
        plot: png,
        speed,
    } = args;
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

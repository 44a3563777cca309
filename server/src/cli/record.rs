//! `studio record`: a short free-space run of the cell recorded to an MCAP file (a square tour
//! above the ready pose, the gripper half closed).

use std::path::{Path, PathBuf};

use robot_bridge::{CellConfig, Command, Gains, Robot, SimCell};

use crate::drive::GoalTour;
use crate::paths;
use crate::recording::RecorderOptions;
use crate::session::Session;

/// Record a short free-space run of the cell to an MCAP file.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output file.
    #[arg(long)]
    out: PathBuf,
    /// Length of the run, s.
    #[arg(long, default_value_t = 5.0)]
    secs: f64,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let n = free_space_run(&paths::scene("cell.xml"), &args.out, args.secs)?;
    eprintln!("wrote {} ({n} ticks)", args.out.display());
    Ok(())
}

/// Records `secs` of free-space motion on `scene` to `out`. Returns the number of ticks.
fn free_space_run(scene: &Path, out: &Path, secs: f64) -> anyhow::Result<u64> {
    let cell = SimCell::new(CellConfig::new(scene))?;
    let start = cell.state().base_from_ee;
    let mut tour = GoalTour::square_around(start, Gains::TABLE_I, secs / 5.0);
    let options = RecorderOptions::with_metadata([
        ("kind", "execution".to_string()),
        ("scene", scene.display().to_string()),
        ("profile", cell.profile().name.to_string()),
    ]);
    let mut session = Session::headless(cell);
    session.start_recording(out, options)?;
    session.send(&Command::Gripper { g: 0.5 })?;
    let ticks = (secs * 1000.0).round() as u64;
    let report = session.run(Some(&mut tour), ticks)?;
    session.stop_recording()?;
    Ok(report.ticks)
}

//! `studio segment`: a recording's segments, fits and un-augmented policy — a table for
//! people, JSON for programs, the paper's Fig. 3 layout as a PNG.

use std::path::PathBuf;

use crate::plot;
use crate::teach::segment_recording;

/// Segment a recorded demonstration (paper Sec. V-A) and fit its constraint models.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The recording (MCAP).
    recording: PathBuf,
    /// Print segments, fits, the un-augmented policy and the plot data as JSON.
    #[arg(long)]
    json: bool,
    /// Draw the paper's Fig. 3 layout to this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let report = segment_recording(&args.recording, &Default::default())?;
    if let Some(p) = &args.plot {
        let title = format!(
            "{} — {} segments",
            args.recording.display(),
            report.segmentation.segments.len()
        );
        plot::segmentation_png(&report.segmentation, &title, p)?;
        eprintln!("wrote {}", p.display());
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else if args.plot.is_none() {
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

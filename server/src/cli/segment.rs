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

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let report = segment_recording(&args.recording, &Default::default())?;
    // A recording cut short (a crash, a copy stopped early) is read up to its last complete
    // chunk: say so, and how much of it the segments cover.
    let truncated = report.truncated.as_ref().map(|why| {
        format!(
            "{}: the recording is truncated after {:.3} s ({} waypoints read): {why}",
            args.recording.display(),
            report.duration_secs,
            report.waypoints
        )
    });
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
    } else if let (Some(t), Some(_)) = (&truncated, &args.plot) {
        eprintln!("note: {t}");
    }
    if !args.json && args.plot.is_none() {
        if let Some(t) = &truncated {
            println!("{t}");
        }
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

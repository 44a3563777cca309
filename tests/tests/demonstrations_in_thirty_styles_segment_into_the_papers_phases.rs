//! Demonstrations as people give them: 30 seeded styles per task, 15 `natural` (rests of
//! 0–0.2 s or none, 1.2–1.8× the program's speeds, ramps, hesitations, small overshoots) and 15
//! `hurried` (rests under 0.05 s, 1.5–1.75×, short ramps, overshoots up to 6 mm), recorded
//! through the teaching hand with the wrist sensor model and read back. The puzzle segments into
//! its seven phases and the drawer into its three in at least 95 % of them; the test prints the
//! others with their style and why.

use studio_server::tasks::{StyleRanges, Task, load_task};
use studio_server::teach::{DemoOptions, record_demo, segment_recording};

/// Per style: seed, style, phase count, and whether the demonstration did the task.
fn phase_counts(task: &str) -> Vec<(u64, String, usize, bool)> {
    let t: Task = load_task(&studio_tests::repo_root().join("assets/tasks").join(task))
        .expect("the task loads");
    let dir = tempfile::tempdir().expect("temp dir");
    (0..30)
        .map(|seed| {
            let ranges = if seed < 15 {
                StyleRanges::NATURAL
            } else {
                StyleRanges::HURRIED
            };
            let opts = DemoOptions {
                seed,
                style: Some(ranges),
                ..Default::default()
            };
            let out = dir.path().join(format!("{task}-{seed}.mcap"));
            let summary =
                record_demo(&t, &t.file.demo.variant, &opts, &out).expect("the demo runs");
            let done = summary.problem.is_none()
                && summary.stop.is_none()
                && summary.stages.iter().all(|(_, ok)| *ok);
            let report =
                segment_recording(&out, &Default::default()).expect("the recording segments");
            (
                seed,
                summary.style,
                report.segmentation.segments.len(),
                done,
            )
        })
        .collect()
}

fn at_least_95_percent(task: &str, phases: usize) {
    let counts = phase_counts(task);
    let others: Vec<_> = counts
        .iter()
        .filter(|(_, _, n, done)| *n != phases || !done)
        .map(|(seed, style, n, done)| {
            let why = if *done {
                format!("{n} phases instead of {phases}")
            } else {
                "the demonstration did not do the task".to_string()
            };
            format!("seed {seed}, {style}: {why}")
        })
        .collect();
    eprintln!(
        "{task}: {} of {} styles give {phases} phases; the others: {others:#?}",
        counts.len() - others.len(),
        counts.len()
    );
    assert!(
        (counts.len() - others.len()) as f64 >= 0.95 * counts.len() as f64,
        "{task}: fewer than 95 % give {phases} phases: {others:#?}"
    );
    // The styles did differ: speeds spread over their ranges.
    let speeds: Vec<f64> = counts
        .iter()
        .filter_map(|(_, s, _, _)| s.split("speed ×").nth(1)?.split(',').next()?.parse().ok())
        .collect();
    let (lo, hi) = speeds
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
    assert!(speeds.len() == 30 && lo < 1.35 && hi > 1.65, "{speeds:?}");
}

#[test]
fn the_puzzle_segments_into_seven_phases_in_thirty_styles() {
    at_least_95_percent("insertion_puzzle", 7);
}

#[test]
fn the_drawer_segments_into_three_phases_in_thirty_styles() {
    at_least_95_percent("drawer", 3);
}

//! `studio bench pacing` runs the paced loop with the real-time measures off and on, idle and
//! loaded, and reports for each run what the system granted and how late the ticks started.
//! Nothing here judges the timings (the machine is shared): only that each run ran its ticks
//! and that its figures are consistent with one another.

use robot_bridge::RealTimeOptions;
use studio_server::bench::pacing;

#[test]
fn the_pacing_bench_reports_four_consistent_runs() {
    let b = pacing(0.25, 1, RealTimeOptions::STUDIO).expect("the benchmark runs");
    let names: Vec<(&str, usize)> = b.runs.iter().map(|r| (r.options, r.load_threads)).collect();
    assert_eq!(
        names,
        [("plain", 0), ("studio", 0), ("plain", 1), ("studio", 1)]
    );
    for r in &b.runs {
        assert_eq!(r.ticks, 250, "{r:?}");
        assert_eq!(r.lateness.ticks, 250, "every paced tick is counted: {r:?}");
        let l = r.lateness;
        assert!(
            l.p50_us <= l.p99_us && l.p99_us <= l.p999_us && l.p999_us <= l.max_us.max(1.0),
            "{r:?}"
        );
        assert!(
            r.overruns <= r.ticks && r.mean_compute_us <= r.max_compute_us,
            "{r:?}"
        );
        assert!(
            r.secs >= 0.25 * 0.99,
            "a paced run keeps to the wall clock: {r:?}"
        );
    }
    // The plain options ask for nothing; the studio's ask for everything, and whatever the
    // system refused is named.
    let plain = &b.runs[0].grant;
    assert!(plain.fifo_priority.is_none() && !plain.memory_locked && plain.refused.is_empty());
    let studio = &b.runs[1].grant;
    assert_eq!(
        studio.fifo_priority.is_some() as usize
            + studio.memory_locked as usize
            + studio.tight_timer_slack as usize
            + studio.refused.len(),
        3,
        "{studio:?}"
    );
}

//! Telemetry leaves the tick through a bounded ring that drops the oldest sample: a reader that
//! stops reading can neither block the loop nor slow it; it only loses old samples.

use robot_bridge::{LoopConfig, TelemetryRing};
use studio_tests::cell;

#[test]
fn a_full_ring_drops_the_oldest_and_the_loop_runs_every_tick() {
    // Headless, deterministic: 3000 ticks into a ring of 100 that nobody reads.
    let mut c = cell("cell.xml");
    let ring = TelemetryRing::new(100);
    let cfg = LoopConfig {
        max_ticks: Some(3000),
        ..LoopConfig::default()
    };
    let report = robot_bridge::runtime::run::<_, studio_tests::HoldGoal>(
        &mut c,
        None,
        &cfg,
        robot_bridge::LoopIo {
            telemetry: Some(&ring),
            ..Default::default()
        },
    );
    assert_eq!(report.ticks, 3000);
    assert_eq!(ring.pushed(), 3000);
    assert_eq!(ring.dropped(), 2900);
    let kept: Vec<u64> = std::iter::from_fn(|| ring.pop()).map(|s| s.tick).collect();
    assert_eq!(
        kept,
        (2900..3000).collect::<Vec<_>>(),
        "the newest samples are kept, in order"
    );
}

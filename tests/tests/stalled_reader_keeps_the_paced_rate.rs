//! A reader that stops reading telemetry cannot slow the paced 1 kHz loop: it only loses the
//! oldest samples. In a file of its own, so that no other test competes for the cores while it
//! measures the pace (its bounds are loose: a blocking ring would stop the loop at 306 ticks).

use std::time::{Duration, Instant};

use robot_bridge::{CellHandle, LoopConfig, Pacing};
use studio_tests::cell;

#[test]
fn a_stalled_reader_does_not_change_the_paced_tick_rate() {
    let measure = |stall: bool| {
        let c = cell("cell.xml");
        let cfg = LoopConfig {
            pacing: Pacing::RealTime,
            ..LoopConfig::default()
        };
        let mut h = CellHandle::spawn(c, None, cfg, 256).expect("the loop starts");
        let ring = h.telemetry.clone();
        let reader = std::thread::spawn(move || {
            let until = Instant::now() + Duration::from_millis(1200);
            let mut read = 0u64;
            while Instant::now() < until {
                if stall && read >= 50 {
                    std::thread::sleep(Duration::from_millis(5)); // stalled: holds on, reads nothing
                    continue;
                }
                if ring.pop().is_some() {
                    read += 1;
                } else {
                    std::thread::yield_now();
                }
            }
            read
        });
        let t0 = Instant::now();
        std::thread::sleep(Duration::from_millis(1000));
        let ticks = h.stats.report().ticks;
        let wall = t0.elapsed().as_secs_f64();
        let read = reader.join().expect("reader thread");
        let (pushed, dropped) = (h.telemetry.pushed(), h.telemetry.dropped());
        h.shutdown();
        (ticks, wall, read, pushed, dropped)
    };
    let (ticks_ok, wall_ok, read_ok, _, dropped_ok) = measure(false);
    let (ticks_stalled, wall_stalled, read_stalled, pushed, dropped) = measure(true);
    eprintln!(
        "reading: {ticks_ok} ticks in {wall_ok:.3} s ({read_ok} read, {dropped_ok} dropped); \
         stalled: {ticks_stalled} ticks in {wall_stalled:.3} s ({read_stalled} read, {dropped} dropped)"
    );
    // The stalled reader read 50 samples and then nothing: everything past the ring's 256 was
    // dropped, and the loop kept its 1 kHz pace (a blocking ring would have stopped it at 306).
    assert_eq!(read_stalled, 50);
    assert!(
        dropped > 0 && pushed >= dropped + 256,
        "pushed {pushed}, dropped {dropped}"
    );
    assert!(
        ticks_stalled as f64 > 0.7 * 1000.0 * wall_stalled,
        "{ticks_stalled} ticks in {wall_stalled:.3} s"
    );
    assert!(
        ticks_ok as f64 > 0.7 * 1000.0 * wall_ok,
        "{ticks_ok} ticks in {wall_ok:.3} s"
    );
    // Both runs keep the 1 kHz pace (within a quarter, for a shared machine): the pace does not
    // depend on whether the reader reads.
    let ratio = ticks_stalled as f64 / ticks_ok as f64;
    assert!(
        (0.75..=1.33).contains(&ratio),
        "stalled/reading tick ratio {ratio:.3}"
    );
}

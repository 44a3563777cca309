//! A live cell runs one 1 kHz loop for its whole life while what drives it changes: a source
//! started replaces the running one at the next supervisory poll, comes back to whoever
//! started it — finished, replaced or stopped — with what it learnt, and the robot holds
//! whenever nothing drives it. The loop never stops for a swap.

use std::time::{Duration, Instant};

use robot_bridge::{
    CellHandle, Command, ControlMode, Flow, Gains, LoopConfig, Pacing, Retired, Retirement,
    RobotState, Setpoint, SetpointSource,
};

/// Counts its polls and tracks the pose it finds (the robot in `Track` while it runs);
/// finishes after `finish_after` polls (never when `None`).
struct Counter {
    polls: u64,
    finish_after: Option<u64>,
    first_time_secs: Option<f64>,
}

impl Counter {
    fn new(finish_after: Option<u64>) -> Box<Self> {
        Box::new(Counter {
            polls: 0,
            finish_after,
            first_time_secs: None,
        })
    }
}

/// The robot's mode as the latest telemetry says.
fn mode(handle: &CellHandle) -> ControlMode {
    std::thread::sleep(Duration::from_millis(30));
    let mut last = None;
    while let Some(s) = handle.telemetry.pop() {
        last = Some(s.state.mode);
    }
    last.expect("telemetry flows")
}

impl SetpointSource for Counter {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        self.polls += 1;
        let _ = send(Command::Setpoint(Setpoint {
            base_from_goal: state.base_from_ee,
            gains: Gains::TABLE_I,
        }));
        self.first_time_secs.get_or_insert(state.time_secs);
        if self.finish_after.is_some_and(|n| self.polls >= n) {
            Flow::Finished
        } else {
            Flow::Continue
        }
    }
}

fn wait_for<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let t0 = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "waited for {what}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn counter(r: Retired) -> (u64, Retirement, Counter) {
    let c = r
        .source
        .into_any()
        .downcast::<Counter>()
        .expect("a Counter");
    (r.id, r.why, *c)
}

#[test]
fn sources_are_swapped_handed_back_and_the_robot_holds_between_them() {
    let cell = studio_tests::cell("cell.xml");
    let cfg = LoopConfig {
        pacing: Pacing::RealTime,
        ..LoopConfig::default()
    };
    let (mut handle, mut control) = CellHandle::spawn_live(cell, cfg, 4096).expect("starts");
    let ticks = || {
        handle
            .stats
            .ticks
            .load(std::sync::atomic::Ordering::Relaxed)
    };

    assert!(control.start(1, Counter::new(None)).is_ok());
    wait_for("source 1 to run", || {
        (control.active() == Some(1)).then_some(())
    });
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(mode(&handle), ControlMode::Track);
    // Replaced by one that finishes after 20 polls (200 ms).
    assert!(control.start(2, Counter::new(Some(20))).is_ok());
    let (id, why, first) = counter(wait_for("source 1 back", || control.retired()));
    assert_eq!((id, why), (1, Retirement::Replaced));
    assert!(first.polls >= 5, "polled {} times in 100 ms", first.polls);
    let (id, why, second) = counter(wait_for("source 2 back", || control.retired()));
    assert_eq!((id, why), (2, Retirement::Finished));
    assert_eq!(second.polls, 20);
    assert_eq!(control.active(), None);
    assert_eq!(
        mode(&handle),
        ControlMode::Hold,
        "a finished source leaves a hold"
    );
    // The loop kept running through both swaps, and keeps running with nothing to drive it.
    let t = ticks();
    std::thread::sleep(Duration::from_millis(100));
    assert!(ticks() > t + 50, "the loop stopped: {} → {}", t, ticks());
    assert!(handle.is_running());

    // A source stopped from outside is handed back, and the robot holds.
    assert!(control.start(3, Counter::new(None)).is_ok());
    wait_for("source 3 to run", || {
        (control.active() == Some(3)).then_some(())
    });
    assert!(control.stop());
    let (id, why, third) = counter(wait_for("source 3 back", || control.retired()));
    assert_eq!((id, why), (3, Retirement::Stopped));
    assert!(
        third.first_time_secs.unwrap_or(0.0) > second.first_time_secs.unwrap_or(0.0),
        "the cell's clock ran on between the sources"
    );
    assert_eq!(
        mode(&handle),
        ControlMode::Hold,
        "a stopped source leaves a hold"
    );
    assert!(handle.is_running());
    handle.shutdown();
}

//! MuJoCo's warnings reach the program's log, not a `MUJOCO_LOG.TXT` in whatever folder the
//! process runs in (MuJoCo's default appends to one there). A joint velocity beyond any
//! physical value makes MuJoCo warn inside its step; the cell restores the last good state and
//! stops as unstable, and no log file appears.

use std::path::Path;

use robot_bridge::{Robot, SimFault, StopReason};
use studio_tests::{cell, idle};

#[test]
fn a_mujoco_warning_stops_the_cell_and_writes_no_log_file() {
    // Integration tests run in the package folder (`tests/`).
    let log = Path::new("MUJOCO_LOG.TXT");
    if log.exists() {
        std::fs::remove_file(log).expect("an old log file can be removed");
    }
    let mut c = cell("cell.xml");
    idle(&mut c, 50);
    c.inject_fault(SimFault::HugeJointVelocity);
    idle(&mut c, 50);
    let s = c.state();
    assert!(
        matches!(s.stop, Some(StopReason::SimulationUnstable { .. })),
        "MuJoCo's warning should stop the cell as unstable, got {:?}",
        s.stop
    );
    assert!(
        s.q.iter()
            .chain(&s.dq)
            .all(|x| x.is_finite() && x.abs() < 100.0),
        "the last good state is restored: q {:?}, dq {:?}",
        s.q,
        s.dq
    );
    assert!(
        !log.exists(),
        "MuJoCo wrote {} into {}",
        log.display(),
        std::env::current_dir()
            .map(|d| d.display().to_string())
            .unwrap_or_default()
    );
}

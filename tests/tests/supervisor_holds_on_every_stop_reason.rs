//! The safety supervisor stops the robot for each reason — e-stop, wrench over the hard limit,
//! NaN, simulation instability, leaving the workspace, nearing a joint limit, a stalled setpoint
//! producer — records the reason as an event, then holds the pose until an explicit recovery.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_bridge::{
    CellEventKind, Command, ControlMode, Flow, Gains, Robot, RobotState, SetpointSource, SimCell,
    SimFault, StopReason, SupervisorConfig,
};
use studio_tests::{cell, dist, goal, idle, run};

/// Asserts the cell is stopped for a reason matching `expect`, that the stop was emitted as an
/// event, that the robot then holds still, ignores setpoints, and recovers on request.
fn assert_stopped_and_holding(cell: &mut SimCell, expect: fn(&StopReason) -> bool) -> StopReason {
    let s = *cell.state();
    assert_eq!(s.mode, ControlMode::Stopped, "not stopped: {s:?}");
    let reason = s.stop.expect("a stopped cell says why");
    assert!(expect(&reason), "unexpected reason {reason:?}");
    let mut events: Vec<_> = std::iter::from_fn(|| cell.events().pop()).collect();
    assert!(
        events
            .iter()
            .any(|e| e.kind == CellEventKind::Stopped { stop: reason }),
        "no stop event in {events:?}"
    );
    // Holds: comes to rest at the pose it stopped at, ignoring setpoints elsewhere.
    let stop_pose = s.base_from_desired;
    idle(cell, 300);
    let away = Translation3::new(0.1, 0.0, 0.0) * stop_pose;
    let mut src = goal(away, Gains::TABLE_I);
    let samples = run(cell, Some(&mut src), 1200);
    let s = *cell.state();
    assert_eq!(s.mode, ControlMode::Stopped);
    assert!(samples.iter().all(|x| x.state.mode == ControlMode::Stopped && x.state.base_from_desired == stop_pose));
    let off = dist(&s.base_from_ee, &stop_pose);
    assert!(off < 3e-3, "{off:.4} m from the stop pose");
    let settled = dist(
        &s.base_from_ee,
        &samples[samples.len() - 200].state.base_from_ee,
    );
    assert!(
        settled < 5e-4,
        "still moving: {settled:.5} m in the last 0.2 s"
    );
    assert!(s.q.iter().chain(&s.dq).all(|x| x.is_finite()));
    events.extend(std::iter::from_fn(|| cell.events().pop()));
    let ignored = events
        .iter()
        .filter(|e| e.kind == CellEventKind::CommandIgnoredWhileStopped)
        .count();
    assert_eq!(
        ignored, 1,
        "the first ignored command is reported, once per stop"
    );
    let held = s.base_from_ee;
    // Recovery is explicit and lands in Hold at the current pose.
    cell.command(&Command::Recover).expect("recover is valid");
    idle(cell, 50);
    assert_eq!(cell.state().mode, ControlMode::Hold);
    assert_eq!(cell.state().stop, None);
    assert!(dist(&cell.state().base_from_ee, &held) < 2e-3);
    reason
}

#[test]
fn estop_holds_until_recovered() {
    let mut c = cell("cell.xml");
    idle(&mut c, 20);
    c.command(&Command::EStop).expect("e-stop is valid");
    idle(&mut c, 1);
    assert_stopped_and_holding(&mut c, |r| *r == StopReason::EStop);
}

#[test]
fn wrench_over_the_hard_limit_stops_a_person_shoving_the_arm_into_a_surface() {
    let mut c = cell("contact_surface.xml");
    let start = c.state().base_from_ee;
    // The teaching hand pulls 10 cm into the surface: its spring reaches 60 N > 40 N.
    let hand = Translation3::new(0.0, 0.0, -0.10) * start;
    for _ in 0..3000 {
        c.command(&Command::Guide {
            base_from_hand: hand,
        })
        .expect("valid guide");
        idle(&mut c, 10);
        if c.state().mode == ControlMode::Stopped {
            break;
        }
    }
    let r = assert_stopped_and_holding(&mut c, |r| {
        matches!(r, StopReason::WrenchOverLimit { axis: 2, .. })
    });
    if let StopReason::WrenchOverLimit { value, limit, .. } = r {
        assert!(value.abs() > limit && limit == 40.0, "{r:?}");
    }
}

#[test]
fn nan_in_the_state_restores_the_last_good_state_and_holds() {
    let mut c = cell("cell.xml");
    idle(&mut c, 100);
    let before = c.state().base_from_ee;
    c.inject_fault(SimFault::NanJointVelocity);
    idle(&mut c, 1);
    assert!(dist(&c.state().base_from_ee, &before) < 1e-3);
    assert_stopped_and_holding(&mut c, |r| matches!(r, StopReason::NonFinite { .. }));
}

#[test]
fn simulation_instability_stops_and_holds() {
    let mut c = cell("cell.xml");
    idle(&mut c, 100);
    c.inject_fault(SimFault::JointKick);
    idle(&mut c, 1);
    assert_stopped_and_holding(&mut c, |r| {
        matches!(r, StopReason::SimulationUnstable { .. })
    });
}

#[test]
fn leaving_the_workspace_box_stops() {
    let mut c = cell("cell.xml");
    let mut sup = c.config().supervisor;
    sup.workspace_min_m = [0.1, -0.3, 0.45];
    c.set_supervisor(sup).expect("a valid box");
    let down = Translation3::new(0.0, 0.0, -0.1) * c.state().base_from_ee;
    let mut src = goal(down, Gains::TABLE_I);
    run(&mut c, Some(&mut src), 3000);
    let r = assert_stopped_and_holding(&mut c, |r| matches!(r, StopReason::Workspace { .. }));
    if let StopReason::Workspace { position_m } = r {
        assert!(position_m[2] < 0.45, "{position_m:?}");
    }
}

#[test]
fn nearing_a_joint_limit_stops() {
    let mut c = cell("cell.xml");
    // Turn the hand 170° about its own axis: joint 7 (at 0.785 rad) runs into +2.897 rad.
    let start = c.state().base_from_ee;
    let turned =
        start * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 170f64.to_radians()));
    let mut src = goal(
        Isometry3::from_parts(start.translation, turned.rotation),
        Gains::TABLE_I,
    );
    run(&mut c, Some(&mut src), 12000);
    assert_stopped_and_holding(&mut c, |r| {
        matches!(r, StopReason::JointLimit { joint: 6, .. })
    });
}

/// Streams setpoints for `for_secs`, then goes silent.
struct Stalls {
    inner: studio_tests::HoldGoal,
    for_secs: f64,
}

impl SetpointSource for Stalls {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        if state.time_secs < self.for_secs {
            self.inner.poll(state, send)
        } else {
            Flow::Continue
        }
    }
}

#[test]
fn a_stalled_setpoint_producer_trips_the_watchdog() {
    let mut c = cell("cell.xml");
    let timeout = SupervisorConfig::default().watchdog_timeout_secs;
    let here = c.state().base_from_ee;
    let mut src = Stalls {
        inner: goal(here, Gains::TABLE_I),
        for_secs: 0.2,
    };
    let samples = run(&mut c, Some(&mut src), 600);
    let stopped_at = samples
        .iter()
        .find(|s| s.state.mode == ControlMode::Stopped)
        .map(|s| s.state.time_secs)
        .expect("the watchdog fired");
    // The last setpoint came at the last poll before 0.2 s; the stop follows one timeout later.
    assert!(
        (stopped_at - 0.2 - timeout).abs() < 0.015,
        "stopped at {stopped_at}"
    );
    assert_stopped_and_holding(&mut c, |r| matches!(r, StopReason::Watchdog { .. }));
}

#[test]
fn a_joint_moving_faster_than_its_velocity_limit_stops() {
    let mut c = cell("cell.xml");
    // A lower velocity limit on joint 1 than a fast (0.3 rad/s) turn about the base needs.
    let mut sup = c.config().supervisor;
    sup.joint_velocity_limit_rad_s[0] = 0.1;
    c.set_supervisor(sup).expect("valid limits");
    let start = c.state().base_from_ee;
    let turned = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.5)) * start;
    let mut src = goal(turned, Gains::TABLE_I);
    run(&mut c, Some(&mut src), 3000);
    assert_stopped_and_holding(&mut c, |r| {
        matches!(r, StopReason::JointVelocity { joint: 0, .. })
    });
}

#[test]
fn the_model_carries_the_panda_velocity_limits() {
    let c = cell("cell.xml");
    assert_eq!(
        c.layout().arm_velocity_limit_rad_s,
        [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
    );
    assert_eq!(
        c.config().supervisor.joint_velocity_limit_rad_s,
        c.layout().arm_velocity_limit_rad_s
    );
}

#[test]
fn after_recovering_outside_the_workspace_the_arm_may_move_back_but_not_further_out() {
    let mut c = cell("cell.xml");
    let mut sup = c.config().supervisor;
    sup.workspace_min_m[2] = 0.45;
    c.set_supervisor(sup).expect("valid box");
    let start = c.state().base_from_ee;
    let mut down = goal(Translation3::new(0.0, 0.0, -0.1) * start, Gains::TABLE_I);
    run(&mut c, Some(&mut down), 3000);
    assert!(matches!(c.state().stop, Some(StopReason::Workspace { .. })));
    c.command(&Command::Recover).expect("valid");
    idle(&mut c, 100);
    assert_eq!(
        c.state().mode,
        ControlMode::Hold,
        "recovery holds, outside the box"
    );
    // Further out: stops again.
    let here = c.state().base_from_ee;
    let mut further = goal(Translation3::new(0.0, 0.0, -0.02) * here, Gains::TABLE_I);
    run(&mut c, Some(&mut further), 2000);
    assert!(
        matches!(c.state().stop, Some(StopReason::Workspace { .. })),
        "{:?}",
        c.state().stop
    );
    // Back in: allowed, and the box is enforced in full again once inside.
    c.command(&Command::Recover).expect("valid");
    let mut back = goal(start, Gains::TABLE_I);
    run(&mut c, Some(&mut back), 3000);
    assert_eq!(c.state().mode, ControlMode::Track, "{:?}", c.state().stop);
    assert!(dist(&c.state().base_from_ee, &start) < 2e-3);
}

//! Simulated kinesthetic teaching: a person's hand pulls the gravity-compensated arm through a
//! soft spring on link 7, above the wrist F/T sensor. The arm follows the hand; the sensor sees
//! the contacts the arm makes, not the person pulling.

use nalgebra::Translation3;
use robot_bridge::{Command, ControlMode, Robot};
use studio_tests::{cell, dist, idle};

/// Moves the hand from the arm's pose by `delta` (m, base frame) over `secs`, then holds it
/// there for `hold_secs`, streaming at 100 Hz as a person's hand tracker would. Returns the
/// largest |force| the F/T sensor reported while moving in free space and at the end.
fn guide(
    c: &mut robot_bridge::SimCell,
    delta: [f64; 3],
    secs: f64,
    hold_secs: f64,
) -> Vec<[f64; 6]> {
    let start = c.state().base_from_ee;
    let steps = (secs * 100.0) as usize;
    let mut wrenches = Vec::new();
    for k in 0..=steps + (hold_secs * 100.0) as usize {
        let a = (k.min(steps) as f64) / steps as f64;
        let s = a * a * (3.0 - 2.0 * a); // smooth start and stop, like a person
        let hand = Translation3::new(delta[0] * s, delta[1] * s, delta[2] * s) * start;
        c.command(&Command::Guide {
            base_from_hand: hand,
        })
        .expect("valid guide");
        for x in idle(c, 10) {
            wrenches.push(x.state.wrench_base);
        }
    }
    wrenches
}

fn force_norm(w: &[f64; 6]) -> f64 {
    (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt()
}

#[test]
fn the_arm_follows_the_hand_and_the_sensor_ignores_the_pull() {
    let mut c = cell("cell.xml");
    let start = c.state().base_from_ee;
    let w = guide(&mut c, [0.10, -0.08, 0.05], 2.0, 1.0);
    assert_eq!(c.state().mode, ControlMode::Guided);
    let target = Translation3::new(0.10, -0.08, 0.05) * start;
    let off = dist(&c.state().base_from_ee, &target);
    assert!(off < 0.01, "the arm lags the hand by {off:.4} m at rest");
    let peak = w.iter().map(force_norm).fold(0.0, f64::max);
    // The person pulls with up to tens of newtons; the free-space wrench is only the hand's
    // own inertia under a smooth motion.
    assert!(
        peak < 1.0,
        "free-space guiding shows {peak:.2} N at the wrist"
    );
    // Letting go: the arm holds where it was left.
    c.command(&Command::Hold).expect("valid");
    idle(&mut c, 500);
    assert_eq!(c.state().mode, ControlMode::Hold);
    assert!(dist(&c.state().base_from_ee, &target) < 0.012);
}

#[test]
fn guiding_into_a_surface_records_the_contact_force() {
    let mut c = cell("contact_surface.xml");
    // The fingertips are 1.6 cm above the surface; the hand goes 2.6 cm down: 1 cm "into" it.
    let w = guide(&mut c, [0.0, 0.0, -0.026], 1.5, 1.0);
    let last = w.last().copied().unwrap_or([0.0; 6]);
    // Statics: the spring (600 N/m × ~1 cm) is balanced by the surface, seen by the sensor.
    assert!(
        last[2] > 3.0 && last[2] < 9.0,
        "contact force {:.2} N",
        last[2]
    );
    assert!(
        force_norm(&[last[0], last[1], 0.0, 0.0, 0.0, 0.0]) < 1.0,
        "tangential {last:?}"
    );
    assert_eq!(c.state().mode, ControlMode::Guided);
}

//! The compliant controller reaches a reachable free-space target within 1 mm and 0.5°, and the
//! twist limit V_m bounds the desired pose's step at every tick.

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use robot_bridge::control::CONTROL_PERIOD_SECS;
use robot_bridge::math::se3_log;
use robot_bridge::{Gains, Robot};
use studio_tests::{cell, goal, run};

#[test]
fn reaches_a_reachable_target_within_1mm_and_half_a_degree_respecting_vm() {
    let mut cell = cell("cell.xml");
    let start = cell.state().base_from_ee;
    let rot = UnitQuaternion::from_scaled_axis(Vector3::new(0.15, -0.2, 0.25));
    let target = Translation3::new(0.08, -0.12, -0.06) * start * rot;
    let gains = Gains::TABLE_I;
    let mut src = goal(target, gains);
    let samples = run(&mut cell, Some(&mut src), 9000);

    let end = cell.state().base_from_ee;
    let pos_err_mm = (end.translation.vector - target.translation.vector).norm() * 1e3;
    let rot_err_deg = end.rotation.angle_to(&target.rotation).to_degrees();
    assert!(pos_err_mm < 1.0, "position error {pos_err_mm:.3} mm");
    assert!(rot_err_deg < 0.5, "orientation error {rot_err_deg:.3}°");

    // V_m at every tick: the desired pose's step, in its own frame, element-wise.
    let mut worst = [0.0f64; 6];
    let mut max_speed = 0.0f64;
    for w in samples.windows(2) {
        let step =
            se3_log(&(w[0].state.base_from_desired.inverse() * w[1].state.base_from_desired));
        for i in 0..6 {
            let ratio = step[i].abs() / (gains.twist_limit[i] * CONTROL_PERIOD_SECS);
            worst[i] = worst[i].max(ratio);
        }
        let v = &w[1].state.ee_twist_base;
        max_speed = max_speed.max(Vector3::new(v[0], v[1], v[2]).norm());
    }
    for (i, r) in worst.iter().enumerate() {
        assert!(*r <= 1.0 + 1e-9, "axis {i}: desired step {r:.4} × V_m·Δt");
    }
    // The motion really was limited (it ran at the limit, not below it).
    assert!(worst[..3].iter().any(|r| *r > 0.99), "{worst:?}");
    eprintln!(
        "pos err {pos_err_mm:.3} mm, rot err {rot_err_deg:.3}°, worst step/V_m {worst:.3?}, max EE speed {max_speed:.4} m/s"
    );
}

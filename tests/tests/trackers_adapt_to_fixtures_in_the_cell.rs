//! The trackers adapt in the simulated cell, through the compliant controller and the
//! primitive adapter: the translation primitive follows a rail 20° off its fitted direction to
//! the stop and ends with making-contact; the rotation primitive turns a lever (the paper's
//! coffee-machine experiment on a simple revolute fixture: a flat grip the hand cannot tilt
//! about) with its axis initialised 20° and 10 cm off within the wrench limit, where the
//! fixed-axis replay of the same model turns less and pushes past it.

use lfd::policy::TransitionEvent;
use lfd::primitives::{TranslationConfig, TranslationPrimitive};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_bridge::{CONTROLLER_TOLERANCE, Command, ForceMonitor, ForceRecord, Robot, SimCell};
use studio_server::drive::PrimitiveSource;
use studio_tests::{cell, idle, run};

/// The hand placed around a bar at `at` (TCP 1.7 cm below its centre, pointing down, turned
/// `yaw_deg`), fingers closed on it.
fn grasp(scene: &str, at: Vector3<f64>, yaw_deg: f64) -> SimCell {
    let mut c = cell(scene);
    let pose = Isometry3::from_parts(
        Translation3::new(at.x, at.y, at.z - 0.017),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, yaw_deg.to_radians()),
    );
    c.place_ee(&pose).expect("reachable");
    c.command(&Command::Gripper { g: 0.0 }).expect("valid");
    idle(&mut c, 600);
    assert_eq!(
        c.state().stop,
        None,
        "grasping stopped the robot: {:?}",
        c.state().stop
    );
    assert!(
        c.state().gripper.opening_m > 0.015,
        "the fingers closed on the bar"
    );
    c
}

/// Runs `source` until it finishes; returns the force record (F_m 5 N on every axis).
fn drive<P: lfd::primitives::Primitive>(
    c: &mut SimCell,
    source: &mut PrimitiveSource<P>,
    max_secs: f64,
) -> ForceRecord {
    let mut monitor = ForceMonitor::counting_from(c.state().time_secs + 0.05);
    monitor.set_limit([5.0; 3]);
    for _ in 0..(max_secs * 2.0) as usize {
        let samples = run(c, Some(&mut *source), 500);
        for s in &samples {
            monitor.observe(&s.state);
        }
        if samples.len() < 500 {
            break;
        }
    }
    monitor.record()
}

/// Slides the rail from its start with the translation primitive at `speed_m_s`, the fitted
/// direction 20° off; returns the distance slid, the direction error, the event, the force.
fn slide(speed_m_s: f64) -> (f64, f64, Option<TransitionEvent>, ForceRecord) {
    let rail = Vector3::new(
        (200f64).to_radians().cos(),
        (200f64).to_radians().sin(),
        0.0,
    );
    let guess = UnitQuaternion::from_scaled_axis(Vector3::z() * 20f64.to_radians()) * rail;
    let mut c = grasp("fixtures.xml", Vector3::new(0.5, -0.2, 0.25), 110.0);
    let config = TranslationConfig {
        speed_m_s,
        ..TranslationConfig::default()
    };
    let prim = TranslationPrimitive::new(config, guess, 5);
    let mut src = PrimitiveSource::new(prim, 60.0);
    let force = drive(&mut c, &mut src, 60.0);
    let travelled = c.ground_truth_joint_position("slider_slide").unwrap_or(0.0);
    let est = src.primitive.direction_estimate().expect("ran");
    let err = est.dot(&rail).clamp(-1.0, 1.0).acos().to_degrees();
    (travelled, err, src.ended, force)
}

#[test]
fn the_translation_tracker_follows_a_rail_twenty_degrees_off_to_its_stop() {
    let (travelled, err, ended, force) = slide(TranslationConfig::default().speed_m_s);
    eprintln!(
        "translation: {travelled:.3} m of 0.15, direction {err:.1}° off, ended {ended:?}, \
         force {:.2} N ({:.0} % of F_m), raw {:.1} N",
        force.max_force_n,
        100.0 * force.max_ratio,
        force.raw_peak_n
    );
    assert_eq!(ended, Some(TransitionEvent::MakingContact));
    assert!(travelled > 0.14, "slid {travelled:.3} m of the 0.15 m rail");
    assert!(err < 8.0, "direction still {err:.1}° off");
    // It runs into the stop at the approach speed: the wrench limit holds there.
    assert!(
        force.max_ratio <= 1.0 + CONTROLLER_TOLERANCE,
        "contact force {:.2} N against F_m 5 N",
        force.max_force_n
    );
}

/// Turns the lever with a rotation primitive whose axis is initialised 20° and 10 cm off;
/// returns (angle reached, rad; the largest filtered force component over F_m; the event).
fn turn_lever(adapt: bool) -> (f64, f64, Option<TransitionEvent>) {
    use lfd::primitives::{RotationConfig, RotationPrimitive};
    let hinge = Vector3::new(0.55, 0.08, 0.25);
    let mut c = grasp("fixtures.xml", Vector3::new(0.55, 0.0, 0.25), 90.0);
    // The wrong model: tilted 20° and 10 cm away from the true (vertical) axis.
    let axis = UnitQuaternion::from_scaled_axis(Vector3::x() * 20f64.to_radians()) * Vector3::z();
    let point = hinge + Vector3::new(0.1, 0.0, 0.0);
    let config = RotationConfig {
        adapt,
        ..RotationConfig::default()
    };
    let prim = RotationPrimitive::new(config, axis, point, 3);
    let mut src = PrimitiveSource::new(prim, 30.0);
    let mut worst = 0.0f64;
    let mut filtered = [0.0f64; 3];
    for _ in 0..60 {
        let samples = run(&mut c, Some(&mut src), 500);
        for s in &samples {
            for (i, f) in filtered.iter_mut().enumerate() {
                *f += (s.state.wrench_ee[i] - *f) * (0.001 / 0.02);
                worst = worst.max(f.abs() / 5.0);
            }
        }
        let q = c.ground_truth_joint_position("lever_hinge").unwrap_or(0.0);
        if samples.len() < 500 || q.abs() > 0.9 || c.state().stop.is_some() {
            break;
        }
    }
    let q = c.ground_truth_joint_position("lever_hinge").unwrap_or(0.0);
    (q.abs(), worst, src.ended)
}

#[test]
fn the_rotation_tracker_turns_a_lever_whose_axis_it_had_wrong_where_the_fixed_axis_replay_pushes_past_the_limit()
 {
    let (q_adapt, f_adapt, e_adapt) = turn_lever(true);
    let (q_fixed, f_fixed, e_fixed) = turn_lever(false);
    eprintln!(
        "adaptive: turned {:.2} rad, force {:.0} % of F_m, {e_adapt:?}; fixed axis: {:.2} rad, {:.0} % of F_m, {e_fixed:?}",
        q_adapt,
        100.0 * f_adapt,
        q_fixed,
        100.0 * f_fixed
    );
    assert!(
        q_adapt > 0.9,
        "the adaptive primitive turned {q_adapt:.2} rad"
    );
    assert!(q_fixed < q_adapt, "the fixed axis turned {q_fixed:.2} rad");
    assert!(
        f_fixed > 1.2,
        "the fixed-axis replay stayed at {:.0} % of F_m",
        100.0 * f_fixed
    );
    // The adaptive turn stays within the wrench limit plus a margin under the controller's
    // tolerance; the fixed axis fights the hinge.
    assert!(
        f_adapt <= 1.15,
        "the adaptive turn pushed to {:.0} % of F_m",
        100.0 * f_adapt
    );
}

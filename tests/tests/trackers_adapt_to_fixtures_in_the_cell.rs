//! The trackers adapt in the simulated cell, through the compliant controller and the
//! primitive adapter: the translation primitive follows a rail 20° off its fitted direction to
//! the stop and ends with making-contact; the rotation primitive turns a lever (the paper's
//! coffee-machine experiment on a simple revolute fixture: a flat grip the hand cannot tilt
//! about) with its axis initialised 20° and 10 cm off within the wrench limit, where the
//! fixed-axis replay of the same model turns less and pushes past it.

use lfd::policy_graph::TransitionEvent;
use lfd::translation_primitive::{TranslationConfig, TranslationPrimitive};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_bridge::{Command, Robot, SimCell};
use studio_server::primitive_source::PrimitiveSource;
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

/// Runs `source` until it finishes or `done` holds; returns the largest contact force seen, N.
fn drive<P: lfd::primitive::Primitive>(
    c: &mut SimCell,
    source: &mut PrimitiveSource<P>,
    max_secs: f64,
    done: impl Fn(&SimCell) -> bool,
) -> f64 {
    let mut peak = 0.0f64;
    for _ in 0..(max_secs * 2.0) as usize {
        let samples = run(c, Some(&mut *source), 500);
        for s in &samples {
            let f = s.state.wrench_base;
            peak = peak.max((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt());
        }
        if samples.len() < 500 || done(c) {
            break;
        }
    }
    peak
}

#[test]
fn the_translation_tracker_follows_a_rail_twenty_degrees_off_to_its_stop() {
    let rail = Vector3::new(
        (200f64).to_radians().cos(),
        (200f64).to_radians().sin(),
        0.0,
    );
    let guess = UnitQuaternion::from_scaled_axis(Vector3::z() * 20f64.to_radians()) * rail;
    let mut c = grasp("fixtures.xml", Vector3::new(0.5, -0.2, 0.25), 110.0);
    let prim = TranslationPrimitive::new(TranslationConfig::default(), guess, 5);
    let mut src = PrimitiveSource::new(prim, 40.0);
    let peak = drive(&mut c, &mut src, 40.0, |_| false);
    let travelled = c.ground_truth_joint_position("slider_slide").unwrap_or(0.0);
    let est = src.primitive.direction_estimate().expect("ran");
    let err = est.dot(&rail).clamp(-1.0, 1.0).acos().to_degrees();
    eprintln!(
        "translation: {travelled:.3} m of 0.15, direction {err:.1}° off, ended {:?}, peak {peak:.1} N",
        src.ended
    );
    assert_eq!(src.ended, Some(TransitionEvent::MakingContact));
    assert!(travelled > 0.14, "slid {travelled:.3} m of the 0.15 m rail");
    assert!(err < 8.0, "direction still {err:.1}° off");
    assert!(
        peak < 1.5 * 5.0,
        "contact force {peak:.1} N against F_m 5 N"
    );
}

/// Turns the lever with a rotation primitive whose axis is initialised 20° and 10 cm off;
/// returns (angle reached, rad; the largest filtered force component over F_m; the event).
fn turn_lever(adapt: bool) -> (f64, f64, Option<TransitionEvent>) {
    use lfd::rotation_primitive::{RotationConfig, RotationPrimitive};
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
    // The adaptive turn stays within the wrench limit plus the controller's tolerance (Fig. 8:
    // 12.7 % at 2 cm/s); the fixed axis fights the hinge.
    assert!(
        f_adapt <= 1.15,
        "the adaptive turn pushed to {:.0} % of F_m",
        100.0 * f_adapt
    );
}

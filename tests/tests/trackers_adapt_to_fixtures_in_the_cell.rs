//! The trackers adapt in the simulated cell, through the compliant controller and the
//! primitive adapter: the translation primitive follows a rail 20° off its fitted direction to
//! the stop and ends with making-contact. (The rotation primitive's cell test on the lever of
//! `fixtures.xml` is still to be written: see the issue notes.)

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
    assert_eq!(c.state().stop, None, "grasping stopped the robot");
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

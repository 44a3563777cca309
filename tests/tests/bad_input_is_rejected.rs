//! Bad input gets a clear error that names the file or parameter and the reason, and the cell
//! keeps its previous state.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use robot_bridge::{CellConfig, Command, Gains, Robot, Setpoint, SimCell, SupervisorConfig};
use studio_tests::{cell, idle, repo_root};

fn fixture(name: &str) -> std::path::PathBuf {
    repo_root().join("tests/fixtures").join(name)
}

fn load_err(path: std::path::PathBuf) -> String {
    SimCell::new(CellConfig::new(&path))
        .expect_err("must be rejected")
        .to_string()
}

#[test]
fn a_missing_scene_names_the_file() {
    let e = load_err(fixture("does_not_exist.xml"));
    assert!(
        e.contains("does_not_exist.xml") && e.contains("No such file"),
        "{e}"
    );
}

#[test]
fn a_malformed_scene_names_the_file_and_the_reason() {
    let e = load_err(fixture("malformed.xml"));
    assert!(
        e.contains("malformed.xml") && e.contains("does not compile"),
        "{e}"
    );
    assert!(
        e.to_lowercase().contains("xml") || e.contains("line"),
        "MuJoCo's reason is kept: {e}"
    );
}

#[test]
fn a_scene_without_the_robot_names_what_is_missing() {
    let e = load_err(fixture("no_robot.xml"));
    assert!(
        e.contains("no_robot.xml") && e.contains("joint") && e.contains("joint1"),
        "{e}"
    );
}

#[test]
fn a_scene_with_the_wrong_timestep_is_refused() {
    let e = load_err(fixture("wrong_timestep.xml"));
    assert!(
        e.contains("wrong_timestep.xml") && e.contains("0.001"),
        "{e}"
    );
}

#[test]
fn an_unknown_profile_lists_the_known_ones_and_changes_nothing() {
    let mut cfg = CellConfig::new(studio_tests::scene("cell.xml"));
    cfg.profile = "doors".into();
    let e = SimCell::new(cfg).expect_err("unknown profile").to_string();
    assert!(
        e.contains("'doors'") && e.contains("drawers") && e.contains("door_locks"),
        "{e}"
    );

    let mut c = cell("cell.xml");
    c.set_profile("drawers").expect("a known profile");
    assert_eq!(c.gains().wrench_limit[0], 25.0);
    let e = c.set_profile("nope").expect_err("unknown").to_string();
    assert!(e.contains("'nope'"), "{e}");
    assert_eq!(c.profile().name, "drawers");
    assert_eq!(c.gains().wrench_limit[0], 25.0);
    assert_eq!(c.config().supervisor.hard_wrench_limit[0], 70.0);
}

#[test]
fn nan_or_negative_gains_name_the_parameter_and_change_nothing() {
    let mut c = cell("cell.xml");
    let before = *c.gains();
    let mut g = Gains::TABLE_I;
    g.stiffness[1] = -5.0;
    let e = c.set_gains(g).expect_err("negative").to_string();
    assert!(e.contains("stiffness.y") && e.contains("negative"), "{e}");
    let mut g = Gains::TABLE_I;
    g.damping[5] = f64::NAN;
    let e = c.set_gains(g).expect_err("NaN").to_string();
    assert!(e.contains("damping.rz") && e.contains("finite"), "{e}");
    let mut g = Gains::TABLE_I;
    g.twist_limit[0] = 0.0;
    let e = c.set_gains(g).expect_err("zero limit").to_string();
    assert!(e.contains("twist_limit.x"), "{e}");
    assert_eq!(*c.gains(), before);

    // The same through a setpoint: rejected before it reaches the controller.
    let pose = c.state().base_from_ee;
    let mut g = Gains::TABLE_I;
    g.wrench_limit[2] = -1.0;
    let e = c
        .command(&Command::Setpoint(Setpoint {
            base_from_goal: pose,
            gains: g,
        }))
        .expect_err("bad")
        .to_string();
    assert!(e.contains("wrench_limit.z"), "{e}");
    let nan_pose = Isometry3::from_parts(
        Translation3::new(f64::NAN, 0.0, 0.0),
        UnitQuaternion::identity(),
    );
    let e = c
        .command(&Command::Setpoint(Setpoint {
            base_from_goal: nan_pose,
            gains: Gains::TABLE_I,
        }))
        .expect_err("NaN pose")
        .to_string();
    assert!(e.contains("base_from_goal"), "{e}");
    let not_unit = Isometry3::from_parts(
        Translation3::new(0.3, 0.0, 0.4),
        UnitQuaternion::new_unchecked(Quaternion::new(2.0, 0.0, 0.0, 0.0)),
    );
    assert!(
        c.command(&Command::Guide {
            base_from_hand: not_unit
        })
        .is_err()
    );
    // A goal kilometres away, and a damping no controller should be asked for.
    let far = Isometry3::from_parts(
        Translation3::new(1e300, 0.0, 0.4),
        UnitQuaternion::identity(),
    );
    let e = c
        .command(&Command::Setpoint(Setpoint {
            base_from_goal: far,
            gains: Gains::TABLE_I,
        }))
        .expect_err("out of reach")
        .to_string();
    assert!(e.contains("base_from_goal") && e.contains("reach"), "{e}");
    let e = c
        .command(&Command::Guide {
            base_from_hand: far,
        })
        .expect_err("out of reach")
        .to_string();
    assert!(e.contains("base_from_hand") && e.contains("x = "), "{e}");
    let mut g = Gains::TABLE_I;
    g.damping[0] = 1e12;
    let e = c
        .command(&Command::Setpoint(Setpoint {
            base_from_goal: pose,
            gains: g,
        }))
        .expect_err("damping 1e12")
        .to_string();
    assert!(e.contains("damping.x"), "{e}");
    let e = c
        .command(&Command::Gripper { g: 1.5 })
        .expect_err("out of range")
        .to_string();
    assert!(e.contains("g") && e.contains("1.5"), "{e}");
    idle(&mut c, 100);
    assert_eq!(
        c.state().mode,
        robot_bridge::ControlMode::Hold,
        "nothing was applied"
    );
    assert!((c.state().gripper.command_g - 1.0).abs() < 1e-12);
}

#[test]
fn invalid_supervisor_limits_are_refused() {
    let mut c = cell("cell.xml");
    let before = c.config().supervisor;
    let s = SupervisorConfig {
        watchdog_timeout_secs: -1.0,
        ..SupervisorConfig::default()
    };
    let e = c
        .set_supervisor(s)
        .expect_err("negative timeout")
        .to_string();
    assert!(e.contains("watchdog_timeout_secs"), "{e}");
    let mut s = SupervisorConfig::default();
    s.workspace_min_m[2] = 2.0;
    assert!(
        c.set_supervisor(s)
            .expect_err("empty box")
            .to_string()
            .contains("workspace")
    );
    assert_eq!(c.config().supervisor, before);
}

#[test]
fn loading_a_bad_scene_leaves_the_running_cell_as_it_was() {
    let mut c = cell("cell.xml");
    idle(&mut c, 200);
    let before = *c.state();
    let e = c
        .with_scene(&fixture("malformed.xml"))
        .expect_err("bad scene")
        .to_string();
    assert!(e.contains("malformed.xml"), "{e}");
    assert_eq!(c.layout().scene_path, studio_tests::scene("cell.xml"));
    idle(&mut c, 200);
    assert_eq!(c.state().mode, before.mode);
    assert!(studio_tests::dist(&c.state().base_from_ee, &before.base_from_ee) < 1e-4);
}

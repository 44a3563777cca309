//! Visual alignment in the cell, reduced for CI (the 20-trial tables are `studio eval`, the
//! appendix's 10 start poses `studio experiment appendix`): teaching takes the first
//! free-space node's reference features from the wrist camera; with the cabinet moved as the
//! drawer's task file declares, and with the puzzle board moved ±3 cm / ±15°, the policy finds
//! the fixture by visual servoing on them and completes, its alignment within 2 mm and 1° of
//! the fixture's true displacement (judged from ground truth after the trial). A reference
//! that matches nothing is "no alignment": the robot holds and asks for a correction. The
//! appendix experiment's error stays within 3 mm and 1° in the default light, and
//! vision-based augmentation lowers it under the extra light. The plane primitive servoes
//! towards its last waypoint's reference image: with the free-space alignment left out, it
//! slides the part to the hole the replay missed; a reference it cannot match is reported as
//! "no alignment" and the spiral searches from where the replay ended.

use lfd::executor::ExecEvent;
use lfd::policy::{PolicyGraph, PrimitiveParams};
use robot_bridge::{CONTROLLER_TOLERANCE, ControlMode};
use studio_server::eval::{Method, TrialOptions, TrialOutcome, run_trial};
use studio_server::experiments::alignment::{AppendixSettings, run as appendix};
use studio_server::tasks::{Task, load_task};

fn task(name: &str) -> Task {
    load_task(&studio_tests::repo_root().join("assets/tasks").join(name)).expect("the task loads")
}

fn teach(t: &Task, seed: u64) -> PolicyGraph {
    let dir = tempfile::tempdir().expect("temp dir");
    let r = studio_server::teach::teach(
        t,
        &t.file.demo.variant,
        None,
        &studio_server::teach::DemoOptions::seeded(seed),
        dir.path(),
    )
    .expect("teaching runs");
    assert!(
        r.vision.contains("reference features") && r.vision.contains("viewpoint sweep"),
        "{}",
        r.vision
    );
    r.policy
}

/// One EC trial with the fixtures moved as the task declares.
fn trial(t: &Task, variant: &str, policy: &PolicyGraph, seed: u64) -> TrialOutcome {
    run_trial(
        t,
        variant,
        policy,
        Method::Ec,
        seed,
        TrialOptions::default(),
    )
    .expect("runs")
}

/// Completed, within the wrench limit, aligned within 2 mm and 1° of the truth.
fn found_and_done(o: &TrialOutcome) {
    let what = format!("{} seed {}", o.variant, o.seed);
    assert!(o.success, "{what}: {:?}", o.failure);
    assert!(
        o.force.max_ratio <= 1.0 + CONTROLLER_TOLERANCE,
        "{what}: force {:.0} % of F_m",
        100.0 * o.force.max_ratio
    );
    let [mm, deg] = o
        .alignment_error
        .unwrap_or_else(|| panic!("{what}: the policy did not align"));
    assert!(
        mm < 2.0 && deg < 1.0,
        "{what}: alignment off by {mm:.2} mm {deg:.2}°"
    );
}

#[test]
fn the_drawer_opens_with_its_cabinet_moved() {
    let drawer = task("drawer");
    let f = drawer
        .file
        .initial
        .fixture_offset
        .as_ref()
        .expect("declared");
    assert!(f.xy_m >= 0.02 && f.yaw_deg >= 5.0, "{f:?}");
    let policy = teach(&drawer, 0);
    for (variant, seed) in [("silver", 1), ("silver", 2), ("black", 3), ("black", 4)] {
        found_and_done(&trial(&drawer, variant, &policy, seed));
    }
}

#[test]
fn the_puzzle_is_found_on_a_moved_board() {
    let mut puzzle = task("insertion_puzzle");
    let policy = teach(&puzzle, 0);
    let f = puzzle
        .file
        .initial
        .fixture_offset
        .as_mut()
        .expect("declared");
    (f.xy_m, f.yaw_deg) = (0.03, 15.0);
    for seed in [5, 6, 7] {
        found_and_done(&trial(&puzzle, "orange", &policy, seed));
    }
}

#[test]
fn a_reference_that_matches_nothing_holds_and_asks() {
    let drawer = task("drawer");
    let mut policy = teach(&drawer, 0);
    let PrimitiveParams::FreeSpace {
        visual_reference: Some(r),
        ..
    } = &mut policy.nodes[0].params
    else {
        panic!("p1 has a visual reference");
    };
    // Every descriptor the same: Lowe's ratio test passes no match.
    r.descriptors.iter_mut().for_each(|d| *d = 7);
    let o = run_trial(
        &drawer,
        "silver",
        &policy,
        Method::Ec,
        1,
        TrialOptions::default(),
    )
    .expect("runs");
    assert!(!o.success);
    let c = o.correction.expect("a correction request");
    assert!(
        c.node == "p1" && c.message.contains("no visual alignment"),
        "{}",
        c.message
    );
    assert_eq!(o.final_mode, ControlMode::Hold, "the robot holds");
    // It never moved on: the drawer was not touched.
    assert!(
        o.stages
            .iter()
            .filter(|s| s.stage != "let go")
            .all(|s| !s.reached),
        "{:?}",
        o.stages
    );
}

#[test]
fn the_appendix_error_is_small_and_augmentation_helps_in_the_extra_light() {
    let puzzle = task("insertion_puzzle");
    let cases = appendix(
        &puzzle,
        &AppendixSettings {
            starts: 4,
            ..Default::default()
        },
    )
    .expect("runs");
    let case = |augmented: bool, extra: bool| {
        cases
            .iter()
            .find(|c| c.augmented == augmented && c.extra_light == extra)
            .expect("the case ran")
    };
    for c in &cases {
        assert_eq!(c.aligned, c.trials.len(), "{c:?}");
    }
    for augmented in [false, true] {
        let c = case(augmented, false);
        assert!(c.mean_mm <= 3.0 && c.mean_deg <= 1.0, "{c:?}");
    }
    let (plain, pruned) = (case(false, true), case(true, true));
    assert!(
        pruned.features < plain.features,
        "{} {}",
        pruned.features,
        plain.features
    );
    assert!(
        pruned.mean_mm < plain.mean_mm,
        "extra light: {:.2} mm with augmentation, {:.2} mm without",
        pruned.mean_mm,
        plain.mean_mm
    );
}

/// The plane servo's report of a trial: (looks, slid m, why it stopped).
fn servoed(o: &TrialOutcome) -> (usize, f64, String) {
    o.events
        .iter()
        .find_map(|e| match e {
            ExecEvent::Servoed {
                looks,
                moved_m,
                report,
                ..
            } => Some((*looks, *moved_m, report.clone())),
            _ => None,
        })
        .unwrap_or_else(|| panic!("seed {}: the plane did not servo", o.seed))
}

#[test]
fn the_plane_servoes_to_the_hole_an_unaligned_replay_missed() {
    let puzzle = task("insertion_puzzle");
    let mut policy = teach(&puzzle, 0);
    assert!(
        matches!(
            &policy.nodes[1].params,
            PrimitiveParams::Plane {
                visual_reference: Some(r),
                ..
            } if r.len() > 50
        ),
        "p2 has its last waypoint's reference"
    );
    // The board 8 mm aside, and p1 replayed in the demonstration's frame: p2's replay ends
    // 8 mm beside the slot. (12 mm aside, the unaligned replay itself presses 131 % of F_m
    // sliding past the slot's edge, before the servo begins.)
    let options = TrialOptions {
        free_space_alignment: false,
        fixture_shift: Some([0.0, 0.008, 0.0]),
        ..TrialOptions::default()
    };
    let o = run_trial(&puzzle, "orange", &policy, Method::Ec, 5, options.clone()).expect("runs");
    let (looks, moved, report) = servoed(&o);
    assert!(o.success, "{:?} (servo: {report})", o.failure);
    assert!(
        looks >= 1 && moved > 0.006 && moved < 0.02,
        "{looks} looks, slid {:.1} mm: {report}",
        moved * 1e3
    );
    assert!(
        o.force.max_ratio <= 1.0 + CONTROLLER_TOLERANCE,
        "force {:.0} % of F_m in {:?} at {:.2} s",
        100.0 * o.force.max_ratio,
        o.force_node,
        o.force.at_secs
    );
    // A reference that matches nothing: said, and the hand is not slid anywhere.
    if let PrimitiveParams::Plane {
        visual_reference: Some(r),
        ..
    } = &mut policy.nodes[1].params
    {
        r.descriptors.iter_mut().for_each(|d| *d = 7);
    }
    let o = run_trial(&puzzle, "orange", &policy, Method::Ec, 5, options).expect("runs");
    let (looks, moved, report) = servoed(&o);
    assert!(
        report.starts_with("no alignment") && looks == 1 && moved == 0.0,
        "{looks} looks, slid {:.1} mm: {report}",
        moved * 1e3
    );
}

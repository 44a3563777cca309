//! Tasks are data: they load from any folder, and a bad task file gets an error that names the
//! file and the line or field, without affecting the other tasks.

use std::path::Path;

use studio_server::tasks::{find_task, load_task, load_tasks};

fn write_task(dir: &Path, name: &str, toml: &str) -> std::path::PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).expect("temp dir");
    std::fs::write(d.join("task.toml"), toml).expect("writable");
    // Scenes refer to the robot by a relative path: give the folder one.
    let scene = std::fs::read_to_string(studio_tests::scene("cell.xml")).expect("readable");
    let robot = studio_tests::repo_root().join("assets/robot/panda.xml");
    std::fs::write(
        d.join("scene.xml"),
        scene.replace("../robot/panda.xml", &robot.display().to_string()),
    )
    .expect("writable");
    d
}

const GOOD: &str = r#"
name = "reach"
[initial]
[[variants]]
name = "only"
scene = "scene.xml"
success = [{ stage = "reached", joint = "joint1", min = -1.0 }]
[demo]
variant = "only"
steps = [{ do = "move", by_m = [0.02, 0.0, 0.0], secs = 0.5 }]
"#;

#[test]
fn the_shipped_tasks_load_and_a_new_folder_adds_a_task_without_code() {
    let shipped: Vec<_> = load_tasks(&studio_tests::repo_root().join("assets/tasks"));
    assert!(
        shipped.iter().all(|t| t.is_ok()),
        "{:?}",
        shipped
            .iter()
            .filter_map(|t| t.as_ref().err())
            .collect::<Vec<_>>()
    );
    let names: Vec<String> = shipped
        .iter()
        .flatten()
        .map(|t| t.file.name.clone())
        .collect();
    assert_eq!(
        names,
        [
            "coffee_machine",
            "door_locks",
            "drawer",
            "fmb",
            "insertion_puzzle",
            "latches",
            "one_leg"
        ]
    );
    let puzzle = shipped
        .iter()
        .flatten()
        .find(|t| t.file.name == "insertion_puzzle")
        .expect("there");
    let variants: Vec<&str> = puzzle
        .file
        .variants
        .iter()
        .map(|v| v.name.as_str())
        .collect();
    assert_eq!(variants, ["orange", "green", "blue"]);
    assert!(
        puzzle.file.variants.iter().all(|v| v.success.len() == 2),
        "insertion and completion stages"
    );

    let dir = tempfile::tempdir().expect("temp dir");
    write_task(dir.path(), "reach", GOOD);
    let loaded = load_tasks(dir.path());
    assert_eq!(loaded.len(), 1);
    assert_eq!(
        loaded[0].as_ref().map(|t| t.file.name.as_str()).ok(),
        Some("reach")
    );
}

fn error_for(toml: &str) -> String {
    let dir = tempfile::tempdir().expect("temp dir");
    let d = write_task(dir.path(), "bad", toml);
    load_task(&d).expect_err("must be rejected").to_string()
}

#[test]
fn an_unknown_key_is_named_with_its_line() {
    let e = error_for(&GOOD.replace("[initial]", "[initial]\ncolour = \"red\""));
    assert!(
        e.contains("task.toml") && e.contains("colour") && e.contains("line"),
        "{e}"
    );
}

#[test]
fn a_missing_scene_names_the_variant_and_the_file() {
    let e = error_for(&GOOD.replace("scene = \"scene.xml\"", "scene = \"nowhere.xml\""));
    assert!(
        e.contains("variants[0].scene") && e.contains("nowhere.xml"),
        "{e}"
    );
}

#[test]
fn a_variant_without_a_success_predicate_is_refused() {
    let e = error_for(&GOOD.replace(
        "success = [{ stage = \"reached\", joint = \"joint1\", min = -1.0 }]",
        "success = []",
    ));
    assert!(
        e.contains("variants[0].success") && e.contains("no success predicate"),
        "{e}"
    );
    let e = error_for(&GOOD.replace(
        "success = [{ stage = \"reached\", joint = \"joint1\", min = -1.0 }]",
        "description = \"x\"",
    ));
    assert!(e.contains("success"), "{e}");
}

#[test]
fn success_stages_must_name_what_the_scene_has() {
    let e = error_for(&GOOD.replace("joint = \"joint1\"", "joint = \"hinge9\""));
    assert!(
        e.contains("variants[0].success[0]") && e.contains("hinge9"),
        "{e}"
    );
    let e = error_for(&GOOD.replace("joint = \"joint1\", min = -1.0", "joint = \"joint1\""));
    assert!(e.contains("min, max"), "{e}");
}

#[test]
fn bad_profiles_demo_variants_and_steps_are_named() {
    let e = error_for(&GOOD.replace("name = \"reach\"", "name = \"reach\"\nprofile = \"doors\""));
    assert!(e.contains("profile") && e.contains("doors"), "{e}");
    let e = error_for(&GOOD.replace("variant = \"only\"", "variant = \"other\""));
    assert!(e.contains("demo.variant") && e.contains("other"), "{e}");
    let e = error_for(&GOOD.replace("secs = 0.5", "secs = -1.0"));
    assert!(e.contains("demo.steps[0]") && e.contains("secs"), "{e}");
    let e = error_for(&GOOD.replace("do = \"move\"", "do = \"teleport\""));
    assert!(e.contains("teleport"), "{e}");
}

#[test]
fn scripted_corrections_are_checked_and_fixture_moves_stay_out_of_demonstrations() {
    let to_fixture =
        r#"{ do = "move_to_fixture", body = "board", offset_m = [0.0, 0.0, 0.1], secs = 2.0 }"#;
    let e = error_for(&GOOD.replace(
        r#"steps = [{ do = "move", by_m = [0.02, 0.0, 0.0], secs = 0.5 }]"#,
        &format!("steps = [{to_fixture}]"),
    ));
    assert!(
        e.contains("demo.steps[0]") && e.contains("scripted corrections only"),
        "{e}"
    );
    let correction = |name: &str, steps: &str| {
        format!("\n[[corrections]]\nname = \"{name}\"\nsteps = [{steps}]\n")
    };
    let twice = format!(
        "{GOOD}{}{}",
        correction("lift", to_fixture),
        correction("lift", to_fixture)
    );
    let e = error_for(&twice);
    assert!(
        e.contains("corrections[1].name") && e.contains("used twice"),
        "{e}"
    );
    let e = error_for(&format!("{GOOD}{}", correction("none", "")));
    assert!(
        e.contains("corrections[0].steps") && e.contains("no steps"),
        "{e}"
    );
    let e = error_for(&format!(
        "{GOOD}{}",
        correction("neg", &to_fixture.replace("secs = 2.0", "secs = 0.0"))
    ));
    assert!(
        e.contains("corrections[0].steps[0]") && e.contains("secs"),
        "{e}"
    );
    let wiggle = r#"{ do = "wiggle_until_free", axis = "tool_z", deg = 8.0, hz = 0.0, free_m = 0.004, max_secs = 4.0 }"#;
    let e = error_for(&format!("{GOOD}{}", correction("wiggle", wiggle)));
    assert!(
        e.contains("corrections[0].steps[0]") && e.contains("hz"),
        "{e}"
    );
    let fine = format!(
        "{GOOD}{}",
        correction("wiggle", &wiggle.replace("hz = 0.0", "hz = 1.0"))
    );
    let dir = tempfile::tempdir().expect("temp dir");
    load_task(&write_task(dir.path(), "fine", &fine)).expect("a good wiggle loads");
}

#[test]
fn one_bad_task_does_not_stop_the_others_from_loading() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_task(dir.path(), "a_good", GOOD);
    write_task(
        dir.path(),
        "b_bad",
        &GOOD.replace("[initial]", "[initial]\nbogus = 1"),
    );
    let loaded = load_tasks(dir.path());
    assert_eq!(loaded.len(), 2);
    assert!(loaded[0].is_ok());
    assert!(
        loaded[1]
            .as_ref()
            .err()
            .is_some_and(|e| e.to_string().contains("b_bad"))
    );
}

/// What `run`, `eval` and `teach` say when the task asked for is not there to run: the
/// loader's own error for a folder of that name that does not load, else the tasks that did
/// load and a line for each folder that did not; a folder that does not exist says so.
#[test]
fn a_task_that_does_not_load_is_reported_with_the_loaders_error() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_task(dir.path(), "a_good", GOOD);
    let bad = GOOD
        .replace("name = \"reach\"", "name = \"b_bad\"")
        .replace("[initial]", "[initial]\nbogus = 1");
    write_task(dir.path(), "b_bad", &bad);
    let e = find_task(dir.path(), "b_bad")
        .expect_err("does not load")
        .to_string();
    assert!(e.starts_with("task 'b_bad' does not load"), "{e}");
    assert!(e.contains("bogus") && e.contains("line"), "{e}");
    assert!(find_task(dir.path(), "reach").is_ok());
    let e = find_task(dir.path(), "nosuch")
        .expect_err("no such task")
        .to_string();
    assert!(e.contains("(tasks: reach)"), "{e}");
    assert!(
        e.contains("\n  did not load:") && e.contains("b_bad"),
        "{e}"
    );
    let e = find_task(&dir.path().join("missing"), "reach")
        .expect_err("no folder")
        .to_string();
    assert!(e.contains("no such folder"), "{e}");
}

#[test]
fn start_poses_are_perturbed_within_the_declared_range_and_reproducibly() {
    let t =
        load_task(&studio_tests::repo_root().join("assets/tasks/insertion_puzzle")).expect("loads");
    let nominal = t.file.initial.start_pose.expect("declared").isometry();
    let limit = t.file.initial.start_rotation_deg.to_radians();
    assert!(
        (limit - 15f64.to_radians()).abs() < 1e-12,
        "the paper's U(-15°, 15°)"
    );
    let mut largest = 0.0f64;
    for seed in 0..200 {
        let p = studio_server::tasks::perturbed_start(&t, seed).expect("declared");
        assert_eq!(
            p.translation, nominal.translation,
            "only the orientation is perturbed"
        );
        let (rx, ry, rz) = (p.rotation * nominal.rotation.inverse()).euler_angles();
        for a in [rx, ry, rz] {
            assert!(
                a.abs() <= limit + 1e-9,
                "seed {seed}: {:.2}°",
                a.to_degrees()
            );
            largest = largest.max(a.abs());
        }
        assert_eq!(
            Some(p),
            studio_server::tasks::perturbed_start(&t, seed),
            "seeded"
        );
    }
    assert!(
        largest > 0.9 * limit,
        "the range is used: {:.2}°",
        largest.to_degrees()
    );
}

#[test]
fn fixtures_move_together_within_the_declared_range() {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks/drawer")).expect("loads");
    let f = t
        .file
        .initial
        .fixture_offset
        .clone()
        .expect("the drawer declares one");
    let v = t.variant("silver").expect("variant");
    let mut moved = 0.0f64;
    for seed in 0..5 {
        let mut cell =
            studio_server::tasks::task_cell(&t, v, robot_bridge::SensorModel::IDEAL).expect("cell");
        let before: Vec<_> = f
            .bodies
            .iter()
            .map(|b| cell.ground_truth_body_pose(b).expect("body"))
            .collect();
        let handle_before = cell.ground_truth_body_pose("handle").expect("child body");
        let shift = studio_server::tasks::perturb_fixtures(&t, &mut cell, seed).expect("applies");
        for (b, p0) in f.bodies.iter().zip(&before) {
            let p1 = cell.ground_truth_body_pose(b).expect("body");
            let expect = shift * p0;
            assert!(
                (p1.translation.vector - expect.translation.vector).norm() < 1e-9,
                "{b} moves with the shift"
            );
        }
        // The drawer and its handle are children of the cabinet: they come along.
        let handle = cell.ground_truth_body_pose("handle").expect("child body");
        assert!(
            (handle.translation.vector - (shift * handle_before).translation.vector).norm() < 1e-6
        );
        let (_, _, yaw) = shift.rotation.euler_angles();
        assert!(yaw.abs() <= f.yaw_deg.to_radians() + 1e-12);
        let d = cell
            .ground_truth_body_pose(&f.bodies[0])
            .expect("body")
            .translation
            .vector
            - before[0].translation.vector;
        assert!(d.x.abs() <= f.xy_m + 1e-12 && d.y.abs() <= f.xy_m + 1e-12 && d.z.abs() < 1e-12);
        moved = moved.max(d.norm());
    }
    assert!(moved > 0.005, "the offsets are used");
    let e = error_for(&GOOD.replace(
        "[initial]",
        "[initial]\nfixture_offset = { bodies = [\"nothing\"], xy_m = 0.01 }",
    ));
    assert!(e.contains("nothing"), "{e}");
}

/// The FMB plate tilts as well as moving: up to `tilt_deg` about the base's x and y through the
/// square hole, the fixture on it (a child body) tilting with it; drawn per seed, and the
/// tasks without a tilt draw what they drew before (the drawer's moves above are unchanged).
#[test]
fn a_tilted_plate_tilts_within_its_range_about_its_first_body() {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks/fmb")).expect("loads");
    let f = t.file.initial.fixture_offset.clone().expect("declared");
    assert!(f.tilt_deg > 0.0);
    let v = t.variant("square_circle").expect("variant");
    let mut largest = 0.0f64;
    for seed in 0..6 {
        let mut cell =
            studio_server::tasks::task_cell(&t, v, robot_bridge::SensorModel::IDEAL).expect("cell");
        let pivot = cell
            .ground_truth_body_pose("plate")
            .expect("plate")
            .translation
            .vector;
        let fixture0 = cell.ground_truth_body_pose("fixture").expect("fixture");
        let shift = studio_server::tasks::perturb_fixtures(&t, &mut cell, seed).expect("applies");
        let (roll, pitch, _) = shift.rotation.euler_angles();
        let limit = f.tilt_deg.to_radians() + 1e-9;
        assert!(
            roll.abs() <= limit && pitch.abs() <= limit,
            "seed {seed}: {roll} {pitch}"
        );
        largest = largest.max(roll.abs().max(pitch.abs()));
        // The pivot moves only across the table, and the fixture goes where the shift takes it.
        let plate = cell
            .ground_truth_body_pose("plate")
            .expect("plate")
            .translation
            .vector;
        assert!((plate.z - pivot.z).abs() < 1e-12);
        let fixture = cell.ground_truth_body_pose("fixture").expect("fixture");
        assert!(
            (fixture.translation.vector - (shift * fixture0).translation.vector).norm() < 1e-6,
            "seed {seed}: the fixture tilts with the plate"
        );
    }
    assert!(
        largest > 0.5 * f.tilt_deg.to_radians(),
        "the tilt is used: {largest}"
    );
}

#[test]
fn a_resting_joint_starts_within_its_declared_range_and_reproducibly() {
    // Lock 2's plug rests up to a few degrees into its turn, drawn per trial from the seed.
    let t = load_task(&studio_tests::repo_root().join("assets/tasks/door_locks")).expect("loads");
    let v = t.variant("lock2_pose1").expect("variant");
    let rest = v
        .joint_rest
        .first()
        .expect("Lock 2 declares its plug's rest");
    let [lo, hi] = rest.deg.map(f64::to_radians);
    let at = |seed: u64| {
        let (cell, _) = studio_server::tasks::perturbed_task_cell(
            &t,
            v,
            seed,
            studio_server::tasks::Sensor::Ideal,
        )
        .expect("cell");
        cell.ground_truth_joint_position(&rest.joint)
            .expect("the plug")
    };
    let qs: Vec<f64> = (0..6).map(at).collect();
    for q in &qs {
        assert!(
            *q >= lo - 1e-9 && *q <= hi + 1e-9,
            "{q} rad outside [{lo}, {hi}]"
        );
    }
    assert!(
        qs.iter().any(|q| (q - qs[0]).abs() > 0.01),
        "drawn per seed: {qs:?}"
    );
    assert_eq!(at(3), qs[3], "the same seed, the same rest");
    // Lock 1's plug is not declared to rest anywhere else: it starts home.
    let v1 = t.variant("lock1_pose1").expect("variant");
    let (cell, _) =
        studio_server::tasks::perturbed_task_cell(&t, v1, 4, studio_server::tasks::Sensor::Ideal)
            .expect("cell");
    assert_eq!(cell.ground_truth_joint_position("lock_plug"), Some(0.0));
    // A joint the scene does not have, or a range that is not one, is named.
    let e = error_for(&GOOD.replace(
        "success = [",
        "joint_rest = [{ joint = \"hinge9\", deg = [0.0, 5.0] }]\nsuccess = [",
    ));
    assert!(
        e.contains("variants[0].joint_rest[0]") && e.contains("hinge9"),
        "{e}"
    );
    let e = error_for(&GOOD.replace(
        "success = [",
        "joint_rest = [{ joint = \"joint1\", deg = [5.0, 0.0] }]\nsuccess = [",
    ));
    assert!(
        e.contains("variants[0].joint_rest[0].deg") && e.contains("not a range"),
        "{e}"
    );
    let e = error_for(&GOOD.replace(
        "success = [",
        "joint_rest = [{ joint = \"joint1\", deg = [0.0, 200.0] }]\nsuccess = [",
    ));
    assert!(
        e.contains("variants[0].joint_rest[0].deg")
            && e.contains("outside the range of joint 'joint1'"),
        "{e}"
    );
}

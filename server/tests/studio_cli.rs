//! The `studio` binary as automation runs it (no terminal): `studio eval`'s line per trial on
//! stderr, every outcome in the `--outcomes` file as it ends, the report as JSON on stdout; bad
//! flags and broken task folders refused, named, before anything runs or is written; `studio
//! segment` saying when a recording is cut short.

mod common;

use common::{studio, teach};

#[test]
fn eval_reports_each_trial_and_writes_every_outcome() {
    let dir = tempfile::tempdir().expect("temp dir");
    let outcomes = dir.path().join("outcomes.jsonl");
    let out = studio()
        .args([
            "eval",
            "--task",
            "drawer",
            "--variants",
            "silver,black",
            "--trials",
            "1",
            "--fixed-fixtures",
            "--json",
            // One at a time: the lines and the file in plan order (with more, in the order the
            // trials end).
            "--jobs",
            "1",
            "--outcomes",
        ])
        .arg(&outcomes)
        .output()
        .expect("studio runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("drawer ec 1/2: silver seed 1000"),
        "{stderr}"
    );
    assert!(
        stderr.contains("drawer ec 2/2: black seed 1000"),
        "{stderr}"
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    let results = report["results"].as_array().expect("results");
    assert_eq!(results.len(), 2);
    for r in results {
        assert_eq!(r["trials"], 1, "{r}");
        assert!(
            r["max_force_ratio"].as_f64().is_some_and(|x| x > 0.5),
            "{r}"
        );
        assert!(r["max_force_at"]["node"].is_string(), "{r}");
    }
    let text = std::fs::read_to_string(&outcomes).expect("outcomes written");
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["variant"], "silver");
    assert_eq!(lines[1]["variant"], "black");
    for (o, r) in lines.iter().zip(results) {
        assert_eq!(o["success"].as_bool(), Some(r["successes"] == 1), "{o}");
        assert!(o["events"].as_array().is_some_and(|e| !e.is_empty()));
    }
}

#[test]
fn bad_trial_flags_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().expect("temp dir");
    let outcomes = dir.path().join("never.jsonl");
    for (args, says) in [
        (
            vec!["eval", "--task", "drawer", "--approach-speed", "0.5"],
            "--approach-speed: 0.5 m/s",
        ),
        (
            vec!["eval", "--task", "drawer", "--trials", "0"],
            "--trials: must be at least 1",
        ),
        (
            vec!["eval", "--task", "drawer", "--jobs", "0"],
            "--jobs: must be at least 1",
        ),
        (
            vec![
                "eval",
                "--task",
                "drawer",
                "--first-seed",
                "18446744073709551610",
            ],
            "--first-seed: 18446744073709551610 + 20 trials runs past the largest seed",
        ),
        (
            vec!["eval", "--task", "drawer", "--trials", "10000000000"],
            "--trials: 10000000000 is more than 100000 per variant",
        ),
        (
            vec!["eval", "--task", "drawer", "--variants", "silver,silver"],
            "--variants: 'silver' is named twice",
        ),
        (
            vec![
                "eval", "--task", "drawer", "--method", "replay", "--policy", "p.json",
            ],
            "--policy: the replay baseline replays a demonstration",
        ),
        (
            vec![
                "eval",
                "--task",
                "drawer",
                "--tasks-dir",
                "/nonexistent/tasks",
            ],
            "/nonexistent/tasks: no such folder",
        ),
        (
            vec!["eval", "--task", "drawer", "--variants", "wooden"],
            "wooden",
        ),
        (
            vec![
                "eval",
                "--task",
                "drawer",
                "--outcomes",
                "/nonexistent/dir/o.jsonl",
            ],
            "--outcomes /nonexistent/dir/o.jsonl",
        ),
    ] {
        let mut cmd = studio();
        cmd.args(&args);
        if !args.contains(&"--outcomes") {
            cmd.arg("--outcomes").arg(&outcomes);
        }
        let out = cmd.output().expect("studio runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("teaching"),
            "{args:?} taught first: {stderr}"
        );
    }
    assert!(!outcomes.exists(), "a refused eval wrote its outcomes file");
}

#[test]
fn a_broken_task_file_is_named_by_run_eval_and_teach() {
    // A tasks folder whose drawer task file has an unknown key: every command that looks the
    // task up shows the loader's error, with the file and the line.
    let dir = tempfile::tempdir().expect("temp dir");
    let drawer = dir.path().join("drawer");
    std::fs::create_dir_all(&drawer).expect("writable");
    let good = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/tasks/drawer/task.toml"),
    )
    .expect("the shipped task file");
    std::fs::write(
        drawer.join("task.toml"),
        good.replacen(
            "profile = \"drawers\"",
            "profile = \"drawers\"\nspeed = 3",
            1,
        ),
    )
    .expect("writable");
    for cmd in [
        vec!["eval", "--task", "drawer"],
        vec!["run", "--task", "drawer", "--variant", "silver"],
        vec!["teach", "--task", "drawer", "--out", "p.json"],
    ] {
        let out = studio()
            .args(&cmd)
            .arg("--tasks-dir")
            .arg(dir.path())
            .output()
            .expect("studio runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{cmd:?} was accepted");
        assert!(
            stderr.contains("task 'drawer' does not load")
                && stderr.contains("task.toml")
                && stderr.contains("line 8")
                && stderr.contains("speed"),
            "{cmd:?}: {stderr}"
        );
    }
}

#[test]
fn run_draws_the_force_against_time_with_its_nodes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = dir.path().join("drawer.json");
    teach("drawer", &policy);
    // Kept where the other figures are, to be looked at.
    let figures = concat!(env!("CARGO_MANIFEST_DIR"), "/../target/figures");
    std::fs::create_dir_all(figures).expect("figures dir");
    let png = std::path::Path::new(figures).join("run_drawer_silver.png");
    let out = studio()
        .args([
            "run",
            "--task",
            "drawer",
            "--variant",
            "silver",
            "--seed",
            "1",
            "--fixed-fixtures",
            "--policy",
        ])
        .arg(&policy)
        .arg("--plot")
        .arg(&png)
        .output()
        .expect("studio runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("success"), "{stdout}");
    let bytes = std::fs::read(&png).expect("the plot is written");
    assert!(
        bytes.starts_with(b"\x89PNG") && bytes.len() > 20_000,
        "{} bytes",
        bytes.len()
    );
}

/// Every outcome of an eval, wall time left out, in plan order.
fn outcomes_of(jobs: &str, dir: &std::path::Path) -> Vec<serde_json::Value> {
    let file = dir.join(format!("jobs{jobs}.jsonl"));
    let out = studio()
        .args([
            "eval",
            "--task",
            "drawer",
            "--variants",
            "silver,black",
            "--trials",
            "3",
            "--fixed-fixtures",
            "--jobs",
            jobs,
            "--outcomes",
        ])
        .arg(&file)
        .output()
        .expect("studio runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&file).expect("outcomes written");
    let mut all: Vec<serde_json::Value> = text
        .lines()
        .map(|l| {
            let mut o: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
            o.as_object_mut().expect("an object").remove("wall_secs");
            o
        })
        .collect();
    all.sort_by_key(|o| (o["variant"].to_string(), o["seed"].as_u64()));
    all
}

#[test]
fn trials_run_at_once_end_as_they_do_one_after_another() {
    let dir = tempfile::tempdir().expect("temp dir");
    let one = outcomes_of("1", dir.path());
    let three = outcomes_of("3", dir.path());
    assert_eq!(one.len(), 6);
    assert!(
        one == three,
        "outcomes differ between --jobs 1 and --jobs 3"
    );
}

#[test]
fn segment_says_when_a_recording_is_cut_short() {
    // A recording cut in the middle of a chunk (a copy stopped early): readable up to the
    // last complete chunk.
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("cut.mcap");
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes/cell.xml");
    let cell = robot_bridge::SimCell::new(robot_bridge::CellConfig::new(&scene)).expect("loads");
    let mut session = studio_server::session::Session::headless(cell);
    let options = studio_server::recording::RecorderOptions {
        flush_every_ticks: Some(300),
        ..Default::default()
    };
    session.start_recording(&path, options).expect("created");
    session.run(None, 900).expect("records");
    session.stop_recording().expect("closes");
    let bytes = std::fs::read(&path).expect("written");
    std::fs::write(&path, &bytes[..bytes.len() * 3 / 4]).expect("writable");
    let out = studio()
        .arg("segment")
        .arg(&path)
        .output()
        .expect("studio runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let said = stdout
        .lines()
        .find(|l| l.contains("the recording is truncated after"))
        .unwrap_or_else(|| panic!("no word of the cut: {stdout}"));
    assert!(
        said.contains("cut.mcap") && said.contains("waypoints read"),
        "{said}"
    );
}

#[test]
fn bad_styles_and_generator_ranges_are_refused_by_name_and_write_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let demo = dir.path().join("demo.mcap");
    for (style, named) in [
        ("natural,speed_scale=2..1", "style.speed_scale"),
        ("rest_secs=-0.1..0.2", "style.rest_secs"),
        ("lazy", "no preset 'lazy'"),
    ] {
        let out = studio()
            .args(["demo", "--task", "drawer", "--style", style, "--out"])
            .arg(&demo)
            .output()
            .expect("studio runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{style}: accepted");
        assert!(stderr.contains(named), "{style}: {stderr}");
        assert!(!demo.exists(), "{style}: a recording was written");
    }
    let gen_dir = dir.path().join("gen");
    for args in [
        vec!["puzzle", "--gap1-deg", "250..260"],
        vec!["puzzle", "--ledge1-depth-m", "0.04..0.03"],
        vec!["drawer", "--latch-deg", "60"],
    ] {
        let out = studio()
            .arg("generate")
            .args(&args)
            .arg("--out")
            .arg(&gen_dir)
            .output()
            .expect("studio runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}: accepted");
        let field = args[1].trim_start_matches("--").replace('-', "_");
        assert!(
            stderr.contains(&field) || stderr.contains("no valid puzzle"),
            "{args:?}: {stderr}"
        );
        assert!(!gen_dir.exists(), "{args:?}: something was written");
    }
}

#[test]
fn correct_answers_a_failed_run_with_the_scripted_correction_and_the_new_version_succeeds() {
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = dir.path().join("puzzle.json");
    teach("insertion_puzzle", &policy);
    let correct = |extra: &[&str], out: &std::path::Path| {
        studio()
            .args([
                "correct",
                "--task",
                "insertion_puzzle",
                "--variant",
                "green",
                "--seed",
                "7",
                "--json",
                "--policy",
            ])
            .arg(&policy)
            .arg("--out")
            .arg(out)
            .args(extra)
            .output()
            .expect("studio runs")
    };
    // The board 15 cm from where it was taught: the camera does not accept it, the run asks.
    let out = dir.path().join("corrected.json");
    let shifted = [
        "--fixture-shift",
        "0.15,0,0",
        "--correction",
        "over_the_board",
    ];
    let o = correct(&shifted, &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_str(&stdout).expect("JSON");
    assert_eq!(r["request"]["observed"]["kind"], "alignment_failed", "{r}");
    assert_eq!(
        (r["kind"].as_str(), r["node"].as_str()),
        (Some("replace"), Some("p1"))
    );
    assert_eq!(r["before"]["success"], false, "{r}");
    assert_eq!(
        r["after"]["success"], true,
        "the corrected policy succeeds there: {r}"
    );
    let v2 = lfd::policy::PolicyGraph::from_json(&std::fs::read_to_string(&out).expect("written"))
        .expect("a valid policy");
    let v1 =
        lfd::policy::PolicyGraph::from_json(&std::fs::read_to_string(&policy).expect("taught"))
            .expect("a valid policy");
    assert_eq!(v2.parent_version, Some(v1.version));
    assert!(v2.nodes[0].corrected_by.is_some());
    assert!(dir.path().join("corrected.correction.mcap").is_file());
    // Nothing to correct where the run succeeds; an unknown correction is named; an existing
    // --out is not overwritten.
    let o = correct(
        &["--correction", "over_the_board"],
        &dir.path().join("x.json"),
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && stderr.contains("nothing to correct"),
        "{stderr}"
    );
    assert!(!dir.path().join("x.json").exists());
    let o = correct(&["--correction", "wiggle"], &dir.path().join("y.json"));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("no scripted correction 'wiggle'; known: over_the_board"),
        "{stderr}"
    );
    let o = correct(&shifted, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("exists"), "{stderr}");
}

/// `studio correct --json` of `correction` on `variant` of `task` with `seed`, from `policy`
/// into `out`, with `extra` flags: its report.
fn correct_json(
    task: &str,
    variant: &str,
    seed: u64,
    correction: &str,
    policy: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> serde_json::Value {
    let o = studio()
        .args(["correct", "--task", task, "--variant", variant, "--json"])
        .args(["--seed", &seed.to_string(), "--correction", correction])
        .arg("--policy")
        .arg(policy)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("studio runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON")
}

/// `studio run --json` of `policy` on `variant` of `task` with `seed` and `extra` flags: its
/// report.
fn run_json(
    task: &str,
    variant: &str,
    seed: u64,
    policy: &std::path::Path,
    extra: &[&str],
) -> serde_json::Value {
    let o = studio()
        .args(["run", "--task", task, "--variant", variant, "--json"])
        .args(["--seed", &seed.to_string()])
        .arg("--policy")
        .arg(policy)
        .args(extra)
        .output()
        .expect("studio runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("JSON")
}

/// The nodes a `studio run --json` report went through, each with the event it ended on.
fn node_events(r: &serde_json::Value) -> Vec<(&str, &str)> {
    r["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .map(|n| (n[0].as_str().unwrap_or(""), n[1].as_str().unwrap_or("")))
        .collect()
}

#[test]
fn lock_2_asks_at_once_and_two_corrections_take_the_key_past_the_camera_and_into_its_keyway() {
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = dir.path().join("lock1.json");
    teach("door_locks", &policy);
    let out = dir.path().join("lock2.json");
    let r = correct_json(
        "door_locks",
        "lock2_pose1",
        7,
        "to_the_lock",
        &policy,
        &out,
        &[],
    );
    // Lock 2 looks different: the camera does not find the lock it was taught on.
    assert_eq!(r["request"]["node"], "p1", "{r}");
    assert_eq!(r["request"]["observed"]["kind"], "alignment_failed", "{r}");
    assert_eq!(r["kind"], "replace", "{r}");
    assert!(
        r["vision"]
            .as_str()
            .unwrap_or("")
            .contains("reference features"),
        "{r}"
    );
    // With the correction the same trial gets past the camera: it does not ask at p1 again.
    assert_ne!(r["after"]["correction"]["node"], "p1", "{r}");
    assert!(
        !r["after"]["failure"]
            .as_str()
            .unwrap_or("")
            .contains("failed alignment"),
        "{r}"
    );
    // Lock 2's plug does not always turn all the way home: where it rests a few degrees into
    // its turn (seed 16) the key reaches the keyhole and catches on its edge, and the slide
    // ends on the tangential force — the paper's second failure. The technician wiggles the key
    // in; the policy grows a plane node taken on that event.
    let wiggled = dir.path().join("lock2_wiggle.json");
    let r = correct_json(
        "door_locks",
        "lock2_pose1",
        16,
        "wiggle_in",
        &out,
        &wiggled,
        &[],
    );
    assert_eq!(r["request"]["node"], "p2", "{r}");
    assert_eq!(r["request"]["observed"]["event"], "making_contact", "{r}");
    assert_eq!(
        (r["kind"].as_str(), r["node"].as_str()),
        (Some("recovery"), Some("p2c1"))
    );
    assert_eq!(r["after"]["success"], true, "{r}");
    // Another trial, on the other pose, whose plug rests turned too: the slide catches again
    // and the grown node wiggles the key in.
    let r = run_json("door_locks", "lock2_pose2", 12, &wiggled, &[]);
    assert_eq!(r["success"], true, "{}", r["failure"]);
    assert_eq!(
        node_events(&r),
        [
            ("p1", "making_contact"),
            ("p2", "making_contact"),
            ("p2c1", "breaking_contact"),
            ("p3", "done")
        ],
        "the slide catches on the keyhole's edge, the grown node wiggles the key in"
    );
}

#[test]
fn lock_1s_policy_opens_lock_1_in_its_other_pose_knowing_where_it_stands() {
    // Taught on pose 1; pose 2 stands 4 cm aside, tilted 10° more and turned 10°.
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = dir.path().join("lock1.json");
    teach("door_locks", &policy);
    let r = run_json("door_locks", "lock1_pose2", 11, &policy, &[]);
    assert_eq!(r["success"], true, "{}", r["failure"]);
    // The alignment's error is judged against where the lock stood in the demonstration (pose
    // 1, unmoved), not against this trial's own fixture move: a fraction of a millimetre.
    let err = &r["alignment_error"];
    let (mm, deg) = (err[0].as_f64().unwrap(), err[1].as_f64().unwrap());
    assert!(
        mm < 1.0 && deg < 1.0,
        "alignment error {mm:.2} mm {deg:.2}°"
    );
}

#[test]
fn a_key_slid_past_the_keyhole_grows_a_plane_node_that_the_next_run_takes() {
    // The slide replayed alone (no servo, no spiral, no hold) on pose 2 passes the keyhole: the plane
    // observes no-contact. The technician slides the key back until it drops in; the policy
    // grows a plane node taken on that event, which a run on another seed takes too. (Seed 5:
    // on several other seeds the scripted slide, straight back to the keyhole, catches the
    // key's tip on the mouth's corner — a person would slide along the keyhole first.)
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = dir.path().join("lock1.json");
    teach("door_locks", &policy);
    let replay_alone = ["--no-plane-servo", "--no-spiral", "--no-plane-hold"];
    let out = dir.path().join("keyhole.json");
    let r = correct_json(
        "door_locks",
        "lock1_pose2",
        5,
        "to_the_keyhole",
        &policy,
        &out,
        &replay_alone,
    );
    assert_eq!(r["request"]["node"], "p2", "{r}");
    assert_eq!(r["request"]["observed"]["event"], "no_contact", "{r}");
    assert_eq!(
        (r["kind"].as_str(), r["node"].as_str()),
        (Some("recovery"), Some("p2c1"))
    );
    assert_eq!(r["after"]["success"], true, "{r}");
    let v2 = lfd::policy::PolicyGraph::from_json(&std::fs::read_to_string(&out).expect("written"))
        .expect("a valid policy");
    assert_eq!(
        v2.next("p2", lfd::policy::TransitionEvent::NoContact)
            .map(|n| n.id.as_str()),
        Some("p2c1")
    );
    let r = run_json("door_locks", "lock1_pose2", 12, &out, &replay_alone);
    assert_eq!(r["success"], true, "{}", r["failure"]);
    assert_eq!(
        node_events(&r),
        [
            ("p1", "making_contact"),
            ("p2", "no_contact"),
            ("p2c1", "breaking_contact"),
            ("p3", "done")
        ],
        "the original slide misses again, the grown node takes the key in"
    );
}

#[test]
fn fingers_closed_on_nothing_are_regrasped_and_the_corrected_grasp_finds_the_longer_handle() {
    // The long handle's bar stands 7 cm further out than the silver drawer's, which the camera
    // (it sees the mat in front of the cabinet) does not tell: the hand closes where the bar
    // was and the grasp is lost. The technician regrasps; the correction replaces the
    // free-space node, and a run on another seed grasps the bar and opens the drawer.
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = dir.path().join("drawer.json");
    teach("drawer", &policy);
    let out = dir.path().join("regrasped.json");
    let r = correct_json("drawer", "long", 7, "regrasp", &policy, &out, &[]);
    assert_eq!(r["request"]["node"], "p1", "{r}");
    assert_eq!(r["request"]["observed"]["kind"], "grasp_lost", "{r}");
    assert_eq!(
        (r["kind"].as_str(), r["node"].as_str()),
        (Some("replace"), Some("p1"))
    );
    assert_eq!(r["after"]["success"], true, "{r}");
    let r = run_json("drawer", "long", 12, &out, &[]);
    assert_eq!(r["success"], true, "{}", r["failure"]);
    assert_eq!(
        node_events(&r)[0],
        ("p1", "gripper_close"),
        "the corrected grasp closes on the bar"
    );
}

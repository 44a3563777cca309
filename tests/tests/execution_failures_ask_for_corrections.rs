//! Failure detection (paper Sec. V-D): when a primitive ends with another event than its node
//! expects, the executor stops in a safe hold and asks for a targeted correction naming the
//! node, the expected and the observed event and the robot's state. Two of the paper's cases:
//! a missed insertion (the board moved out of the spiral search's reach: no breaking-contact)
//! and a lost grasp (the drawer moved away: the fingers close on nothing); and a blocked
//! approach (the drawer moved nearer: an unexpected contact in free space). Bad policies and
//! evaluation plans are refused before anything runs.

use lfd::executor::Observed;
use lfd::policy::{PolicyGraph, PrimitiveParams, TransitionEvent};
use robot_bridge::ControlMode;
use studio_server::eval::{EvalPlan, Method, TrialOptions, check_policy_for_task, run_trial};
use studio_server::tasks::{Task, load_task};

fn task(name: &str) -> Task {
    load_task(&studio_tests::repo_root().join("assets/tasks").join(name)).expect("the task loads")
}

/// `policy` without its wrist-camera reference (as if taught where no camera is): its
/// free-space nodes replay where they were demonstrated.
fn blind(mut policy: PolicyGraph) -> PolicyGraph {
    for n in &mut policy.nodes {
        if let PrimitiveParams::FreeSpace {
            visual_reference, ..
        } = &mut n.params
        {
            *visual_reference = None;
        }
    }
    policy
}

fn taught(t: &Task) -> PolicyGraph {
    let dir = tempfile::tempdir().expect("temp dir");
    studio_server::teach::teach(
        t,
        &t.file.demo.variant,
        None,
        &studio_server::teach::DemoOptions::seeded(0),
        dir.path(),
    )
    .expect("teaching runs")
    .policy
}

#[test]
fn a_missed_insertion_and_a_lost_grasp_each_ask_for_a_correction_from_a_safe_hold() {
    // The puzzle board 3 cm along x and 5 cm along y from where it was demonstrated (the hole
    // 6 cm from where the slide ends, the board still under the whole slide): the plane
    // primitive replays the slide and searches a 3 cm spiral without finding the hole. (A shift
    // along x alone moves the hole under the point where the part lands.)
    // A blind policy, so that it replays the slide where it was demonstrated instead of
    // finding the board.
    let puzzle = task("insertion_puzzle");
    let policy = blind(taught(&puzzle));
    let dir = tempfile::tempdir().expect("temp dir");
    let recording = dir.path().join("missed.mcap");
    let opts = TrialOptions {
        fixture_shift: Some([0.03, -0.05, 0.0]),
        record: Some(recording.clone()),
        ..TrialOptions::default()
    };
    let o = run_trial(&puzzle, "orange", &policy, Method::Ec, 1, opts).expect("runs");
    let r = o.correction.expect("a correction request");
    assert_eq!(r.node, "p2", "{r:?}");
    assert_eq!(r.expected, TransitionEvent::BreakingContact);
    assert_ne!(
        r.observed,
        Observed::Event(TransitionEvent::BreakingContact)
    );
    assert!(r.message.contains("p2") && r.message.contains("BreakingContact"));
    assert!(!o.stages[0].reached, "the part did not go in");
    assert_eq!(o.final_mode, ControlMode::Hold);
    // Where it stopped: still on the board, holding the part.
    assert!(r.position_m[2] > 0.2, "{:?}", r.position_m);
    assert!(r.gripper_g > 0.1);
    // Nothing lost: the recording of the run carries the request in its log.
    let bytes = std::fs::read(&recording).expect("recorded");
    let mut logged = Vec::new();
    for m in mcap::MessageStream::new(&bytes).expect("mcap") {
        let m = m.expect("message");
        if m.channel.topic == "/log" {
            logged.push(String::from_utf8_lossy(&m.data).to_string());
        }
    }
    assert!(
        logged
            .iter()
            .any(|l| l.contains("correction_requested") && l.contains("p2")),
        "{} log lines, none with the request",
        logged.len()
    );

    // A request after the part is through is a failure all the same: the last node made to
    // expect the gripper to open, which the policy never does.
    let mut wants_release = policy.clone();
    if let Some(last) = wants_release.nodes.last_mut() {
        last.expected_event = TransitionEvent::GripperOpen;
    }
    let o = run_trial(
        &puzzle,
        "orange",
        &wants_release,
        Method::Ec,
        2,
        TrialOptions::default(),
    )
    .expect("runs");
    assert!(
        o.stages.iter().all(|s| s.reached),
        "the part went through: {:?}",
        o.stages
    );
    let r = o.correction.as_ref().expect("a correction request");
    assert_eq!(r.expected, TransitionEvent::GripperOpen);
    assert!(!o.success, "a trial that asked for a correction succeeded");
    assert_eq!(
        o.failure.as_deref(),
        Some(format!("{} expected GripperOpen, observed MakingContact", r.node).as_str()),
        "{:?}",
        o.failure
    );

    // The drawer 10 cm further away (a blind policy: a seeing one finds it there): the grasp
    // of the handle closes on nothing.
    let drawer = task("drawer");
    let policy = blind(taught(&drawer));
    let r = drawer_shifted_asks_at_p1(&drawer, &policy, 0.10, Observed::GraspLost);
    assert!(
        r.gripper_g < 0.05,
        "the fingers closed: g = {}",
        r.gripper_g
    );

    // The drawer 5 cm nearer: the cabinet stands in the approach to the handle and the replay
    // is blocked where the demonstration moved freely — an unexpected contact, reported when
    // the replay has made no progress for 10 s, not at the node's 60 s timeout.
    let r = drawer_shifted_asks_at_p1(
        &drawer,
        &policy,
        -0.05,
        Observed::Event(TransitionEvent::MakingContact),
    );
    assert!(r.time_secs < 30.0, "asked only at {:.1} s", r.time_secs);
}

/// Runs the drawer policy with the cabinet moved `dx` along x: the grasp node p1 (expecting
/// the gripper to close) must ask for a correction with `observed`, from a hold.
fn drawer_shifted_asks_at_p1(
    drawer: &Task,
    policy: &PolicyGraph,
    dx: f64,
    observed: Observed,
) -> lfd::executor::CorrectionRequest {
    let opts = TrialOptions {
        fixture_shift: Some([dx, 0.0, 0.0]),
        ..TrialOptions::default()
    };
    let o = run_trial(drawer, "silver", policy, Method::Ec, 1, opts).expect("runs");
    let r = o
        .correction
        .unwrap_or_else(|| panic!("no correction request: {:?} {:?}", o.failure, o.nodes));
    assert_eq!(r.node, "p1", "{r:?}");
    assert_eq!(r.expected, TransitionEvent::GripperClose);
    assert_eq!(r.observed, observed);
    assert_eq!(o.final_mode, ControlMode::Hold);
    assert!(!o.success);
    r
}

#[test]
fn teaching_from_a_demonstration_the_cell_cannot_follow_stops_and_says_where() {
    // The orange demonstration augmented in the green puzzle: its first turn runs into a ledge
    // where orange has a gap. Augmentation stops there (in a hold) with the reason, at once
    // rather than at its 300 s limit.
    let puzzle = task("insertion_puzzle");
    let dir = tempfile::tempdir().expect("temp dir");
    let demo = dir.path().join("orange.mcap");
    studio_server::teach::record_demo(
        &puzzle,
        "orange",
        &studio_server::teach::DemoOptions::seeded(0),
        &demo,
    )
    .expect("the demo runs");
    let started = std::time::Instant::now();
    let err = studio_server::teach::teach(
        &puzzle,
        "green",
        Some(&demo),
        &studio_server::teach::DemoOptions::seeded(0),
        dir.path(),
    )
    .expect_err("the replay is blocked");
    let text = format!("{err:#}");
    eprintln!("{text} ({:.1} s)", started.elapsed().as_secs_f64());
    assert!(
        text.contains("augmentation stopped") && text.contains("was blocked"),
        "{text}"
    );
    assert!(text.contains("sample"), "says where: {text}");
}

#[test]
fn every_evaluation_seed_starts_from_a_reachable_perturbed_pose() {
    // Table II's 20 trials and more: a draw of the U(-15°, 15°) start perturbation the arm
    // cannot reach (joint 7 near its limit: the puzzle's start leaves it room for 270° of
    // turning) is drawn again, the same for every method; few are.
    for name in ["insertion_puzzle", "drawer"] {
        let t = task(name);
        let v = t.variant(&t.file.demo.variant).expect("variant");
        let mut redrawn = 0;
        for seed in 0..40 {
            match studio_server::tasks::perturbed_task_cell(
                &t,
                v,
                seed,
                studio_server::tasks::Sensor::Wrist,
            ) {
                Ok((_, draw)) => redrawn += usize::from(draw > 0),
                Err(e) => panic!("{name} seed {seed}: {e:#}"),
            }
        }
        assert!(redrawn <= 4, "{name}: {redrawn} of 40 starts redrawn");
    }
}

#[test]
fn bad_policies_and_plans_are_refused_before_anything_runs() {
    let puzzle = task("insertion_puzzle");
    let drawer = task("drawer");
    let dir = tempfile::tempdir().expect("temp dir");
    let demo = dir.path().join("d.mcap");
    studio_server::teach::record_demo(
        &drawer,
        "silver",
        &studio_server::teach::DemoOptions::seeded(0),
        &demo,
    )
    .expect("demo");
    let d = studio_server::teach::load_demonstration(&demo).expect("reads");
    let drawer_policy = studio_server::eval::baseline_policy(&d, "drawer");

    // Taught on another task.
    let e = check_policy_for_task(&drawer_policy, &puzzle).expect_err("wrong task");
    assert!(e.to_string().contains("taught on 'drawer'"), "{e}");

    // A free-space node without its trajectory.
    let mut bad = drawer_policy.clone();
    if let PrimitiveParams::FreeSpace { trajectory, .. } = &mut bad.nodes[0].params {
        trajectory.clear();
    }
    let e = check_policy_for_task(&bad, &drawer).expect_err("no trajectory");
    assert!(e.to_string().contains("nodes[0].params.trajectory"), "{e}");

    // Parameters the graph format refuses (a non-unit quaternion in the trajectory).
    let mut bad = drawer_policy.clone();
    if let PrimitiveParams::FreeSpace { trajectory, .. } = &mut bad.nodes[0].params {
        trajectory[3].quaternion_xyzw = [0.0, 0.0, 0.0, 2.0];
    }
    let e = check_policy_for_task(&bad, &drawer).expect_err("bad quaternion");
    assert!(
        e.to_string().contains("trajectory[3].quaternion_xyzw"),
        "{e}"
    );

    // Unknown variant, zero trials.
    let plan = |variants: &[&str], trials| EvalPlan {
        variants: variants.iter().map(|v| v.to_string()).collect(),
        trials,
        method: Method::Ec,
        first_seed: 0,
        options: TrialOptions::default(),
        jobs: 1,
    };
    let e = plan(&["silver", "purple"], 3)
        .check(&drawer)
        .expect_err("unknown variant");
    assert!(e.to_string().contains("purple"), "{e}");
    let e = plan(&["silver"], 0)
        .check(&drawer)
        .expect_err("zero trials");
    assert!(e.to_string().contains("--trials"), "{e}");
    assert!(plan(&["silver", "black"], 2).check(&drawer).is_ok());
    // And evaluate refuses the same plan before running a trial.
    let e = studio_server::eval::evaluate(&drawer, &drawer_policy, &plan(&["silver"], 0), |_| {
        panic!("no trial may run")
    })
    .expect_err("refused");
    assert!(e.to_string().contains("--trials"), "{e}");
}

#[test]
fn a_drawer_opened_but_still_held_has_not_succeeded() {
    // The demonstration lets go of the handle and takes the hand away: the taught policy does
    // the same after its last node, and the trial succeeds with the handle let go. The same
    // policy without the release opens the drawer and keeps holding the handle: not a
    // success, with the stage it missed as the reason.
    let drawer = task("drawer");
    let mut policy = taught(&drawer);
    assert!(policy.release_at_end, "the demonstration let go at its end");
    let opts = || TrialOptions {
        perturb_fixtures: false,
        ..TrialOptions::default()
    };
    let o = run_trial(&drawer, "silver", &policy, Method::Ec, 2, opts()).expect("runs");
    assert!(o.success, "{:?} {:?}", o.failure, o.stages);
    assert!(
        o.events
            .iter()
            .any(|e| matches!(e, lfd::executor::ExecEvent::Released { .. }))
    );
    policy.release_at_end = false;
    let o = run_trial(&drawer, "silver", &policy, Method::Ec, 2, opts()).expect("runs");
    let by_name = |n: &str| o.stages.iter().find(|s| s.stage == n).expect(n).reached;
    assert!(by_name("opened"), "the drawer still opens: {:?}", o.stages);
    assert!(!by_name("let go"), "{:?}", o.stages);
    assert!(!o.success);
    let why = o.failure.expect("a reason");
    assert!(why.contains("let go"), "{why}");
}

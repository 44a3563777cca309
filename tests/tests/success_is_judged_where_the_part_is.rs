//! The puzzle's success is judged where the part is in the board's frame: inside the bore's
//! footprint and 2 cm below the top is inserted, below the last ledge is completed. A part on
//! the table beside the board, or lying on the board, is neither — though it is lower than the
//! old height-only predicate asked — and the stages move with the board.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot_bridge::{CellConfig, SimCell};
use studio_server::tasks::{Axis, SuccessStage, Task, load_task};

fn puzzle() -> Task {
    load_task(&studio_tests::repo_root().join("assets/tasks/insertion_puzzle"))
        .expect("the puzzle loads")
}

/// The orange board's cell with nothing in the hand.
fn board_cell(t: &Task) -> SimCell {
    let v = t.variant("orange").expect("orange");
    SimCell::new(CellConfig::new(t.scene(v))).expect("the scene loads")
}

/// Which of (inserted, completed) hold with the part's origin (the bottom of its shaft) at
/// `p_board`, upright, in the board's frame.
fn stages_at(t: &Task, cell: &mut SimCell, p_board: [f64; 3]) -> (bool, bool) {
    let board = cell.ground_truth_body_pose("board").expect("a board");
    let part = Isometry3::from_parts(
        Translation3::from(board * nalgebra::Point3::from(Vector3::from(p_board))),
        UnitQuaternion::identity(),
    );
    cell.place_free_body("part", &part).expect("a free part");
    let s = &t.variant("orange").expect("orange").success;
    (s[0].holds(cell), s[1].holds(cell))
}

#[test]
fn a_part_on_the_table_on_the_board_or_half_in_is_not_completed() {
    let t = puzzle();
    let mut cell = board_cell(&t);
    // The old predicate: the part's height alone.
    let height_only = SuccessStage {
        stage: "completed".into(),
        joint: None,
        body: Some("part".into()),
        axis: Some(Axis::Z),
        min: None,
        max: Some(0.030),
        frame: None,
        min_m: None,
        max_m: None,
        let_go_of: None,
    };
    // On the table, 20 cm beside the board: the board's top is 0.12 m above the table.
    assert_eq!(stages_at(&t, &mut cell, [0.0, 0.2, -0.12]), (false, false));
    assert!(
        height_only.holds(&cell),
        "the height-only predicate called the part on the table completed"
    );
    // Lying on the board's top.
    assert_eq!(stages_at(&t, &mut cell, [0.0, -0.04, 0.0]), (false, false));
    // Half in the bore, on the first ledge.
    assert_eq!(stages_at(&t, &mut cell, [0.0, 0.0, -0.035]), (true, false));
    // Between the ledges.
    assert_eq!(stages_at(&t, &mut cell, [0.0, 0.0, -0.05]), (true, false));
    // Past the last ledge, on the bottom plate.
    assert_eq!(stages_at(&t, &mut cell, [0.0, 0.0, -0.094]), (true, true));
    // As deep, but outside the bore's footprint (under the board's top, beside the bore).
    assert_eq!(
        stages_at(&t, &mut cell, [0.05, 0.0, -0.094]),
        (false, false)
    );
}

#[test]
fn the_stages_move_with_the_board() {
    let t = puzzle();
    let mut cell = board_cell(&t);
    let before = cell.ground_truth_body_pose("board").expect("a board");
    let moved = Translation3::new(0.03, -0.02, 0.0)
        * before
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2);
    cell.set_fixture_pose("board", &moved)
        .expect("a mocap board");
    assert_eq!(stages_at(&t, &mut cell, [0.0, 0.0, -0.094]), (true, true));
    // Where the bore was before the board moved.
    let old_bore = before * nalgebra::Point3::new(0.0, 0.0, -0.094);
    let in_moved = moved.inverse() * old_bore;
    assert_eq!(
        stages_at(&t, &mut cell, [in_moved.x, in_moved.y, in_moved.z]),
        (false, false)
    );
}

#[test]
fn a_malformed_box_stage_is_refused_naming_the_stage() {
    let t = puzzle();
    let v = t.variant("orange").expect("orange");
    let names = robot_bridge::sim::inspect_scene(&t.scene(v)).expect("inspects");
    let mut s = v.success[1].clone();
    s.max_m = Some([0.022, -0.03, -0.07]);
    let e = s.check_against(&names).expect_err("min above max");
    assert!(e.contains("completed") && e.contains("min_m.y"), "{e}");
    let mut s = v.success[1].clone();
    s.frame = Some("no_such_body".into());
    let e = s.check_against(&names).expect_err("unknown frame");
    assert!(e.contains("no_such_body"), "{e}");
    let mut s = v.success[1].clone();
    s.axis = Some(Axis::Z);
    let e = s.check_against(&names).expect_err("axis with a box");
    assert!(e.contains("box stage"), "{e}");
}

#[test]
fn a_let_go_stage_holds_only_with_the_gripper_open_and_the_hand_clear() {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks/drawer")).expect("loads");
    let v = t.variant("silver").expect("silver");
    let stage = v
        .success
        .iter()
        .find(|s| s.let_go_of.is_some())
        .expect("the drawer has a let-go stage")
        .clone();
    // At the cell's home pose the hand is open and touches nothing.
    let cell = SimCell::new(CellConfig {
        initial_gripper_g: 1.0,
        ..CellConfig::new(t.scene(v))
    })
    .expect("the scene loads");
    assert!(stage.holds(&cell), "{:?}", stage.value(&cell));
    // Closed, clear of the handle: not let go (it never held it open).
    let closed = SimCell::new(CellConfig {
        initial_gripper_g: 0.0,
        ..CellConfig::new(t.scene(v))
    })
    .expect("the scene loads");
    assert_eq!(stage.value(&closed), Some(0.5));
    assert!(!stage.holds(&closed));
    // (Holding the handle at the end of a trial is the executor test's case.) Malformed
    // stages are refused by name.
    let names = robot_bridge::sim::inspect_scene(&t.scene(v)).expect("inspects");
    let mut bad = stage.clone();
    bad.joint = Some("drawer_slide".into());
    let e = bad
        .check_against(&names)
        .expect_err("a joint with let_go_of");
    assert!(e.contains("let go") && e.contains("only the body"), "{e}");
    let mut bad = stage.clone();
    bad.let_go_of = Some("no_such_body".into());
    let e = bad.check_against(&names).expect_err("an unknown body");
    assert!(e.contains("no_such_body"), "{e}");
}

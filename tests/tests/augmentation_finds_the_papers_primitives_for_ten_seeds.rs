//! Contact-based augmentation (paper Sec. V-C-1), done by the robot in the cell without ground
//! truth, turns the puzzle demonstration into the paper's seven primitives (free-space, plane,
//! translation, rotation, translation, rotation, translation) and the drawer into free-space,
//! translation, translation, with the transitions verified — for 10 demonstration seeds each,
//! and the drawer from 10 demonstrations given at a person's pace.

use lfd::policy::{PolicyGraph, PrimitiveKind as K, TransitionEvent as E};
use studio_server::tasks::{StyleRanges, load_task};

/// The primitives and events taught from the demonstration of `seed`, or why the scripted
/// demonstration was refused.
fn kinds_and_events(task: &str, seed: u64) -> Result<(Vec<K>, Vec<E>), String> {
    taught(task, seed, None).map(|(kinds, events, _)| (kinds, events))
}

/// The primitives, events and policy taught from the demonstration of `seed` in `style`
/// (default: the task file's), or why the scripted demonstration was refused.
fn taught(
    task: &str,
    seed: u64,
    style: Option<StyleRanges>,
) -> Result<(Vec<K>, Vec<E>, PolicyGraph), String> {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks").join(task))
        .expect("the task loads");
    let dir = tempfile::tempdir().expect("temp dir");
    let r = match studio_server::teach::teach(
        &t,
        &t.file.demo.variant,
        None,
        &studio_server::teach::DemoOptions {
            style,
            ..studio_server::teach::DemoOptions::seeded(seed)
        },
        dir.path(),
    ) {
        Ok(r) => r,
        Err(e) if e.to_string().contains("did not do the task") => return Err(e.to_string()),
        Err(e) => panic!("{task} seed {seed}: {e:#}"),
    };
    // Nothing was decided without evidence.
    for n in &r.policy.nodes {
        if n.kind != K::FreeSpace {
            assert!(
                !n.evidence.is_empty(),
                "{task} seed {seed}: {} has no evidence",
                n.id
            );
        }
    }
    Ok((r.kinds, r.events, r.policy))
}

/// Teaches `task` from seeds 0..10: at most one demonstration refused, every other one gives
/// `want`.
fn ten_seeds_give(task: &str, want: &(Vec<K>, Vec<E>)) {
    let results: Vec<_> = (0..10)
        .map(|seed| (seed, kinds_and_events(task, seed)))
        .collect();
    let refused: Vec<_> = results.iter().filter(|(_, r)| r.is_err()).collect();
    assert!(
        refused.len() <= 1,
        "{task}: demonstrations refused: {refused:?}"
    );
    let wrong: Vec<_> = results
        .iter()
        .filter(|(_, r)| r.as_ref().is_ok_and(|got| got != want))
        .collect();
    assert!(wrong.is_empty(), "{task}: {wrong:?}");
}

#[test]
fn the_puzzle_becomes_seven_primitives_for_ten_seeds() {
    let want_kinds = vec![
        K::FreeSpace,
        K::Plane,
        K::Translation,
        K::Rotation,
        K::Translation,
        K::Rotation,
        K::Translation,
    ];
    let want_events = vec![
        E::MakingContact,
        E::BreakingContact,
        E::MakingContact,
        E::BreakingContact,
        E::MakingContact,
        E::BreakingContact,
        E::Done,
    ];
    ten_seeds_give("insertion_puzzle", &(want_kinds, want_events));
}

#[test]
fn the_drawer_becomes_free_space_translation_translation_for_ten_seeds() {
    let want = (
        vec![K::FreeSpace, K::Translation, K::Translation],
        vec![E::GripperClose, E::BreakingContact, E::Done],
    );
    ten_seeds_give("drawer", &want);
}

/// A person pushes the handle down only just past where the latch lets go (11–12° on silver,
/// which unlatches near 11°), and the slower replay of augmentation, whose probes let the
/// handle spring back up, stops short of it: before augmentation pressed through the latch, 6
/// of these 10 demonstrations were refused. Each is now taught, and the transition's evidence
/// says how hard the replay pressed to break the contact (within the wrench limit).
#[test]
fn the_drawer_is_taught_from_ten_natural_demonstrations() {
    let want = (
        vec![K::FreeSpace, K::Translation, K::Translation],
        vec![E::GripperClose, E::BreakingContact, E::Done],
    );
    for seed in 1..=10 {
        let (kinds, events, policy) = taught("drawer", seed, Some(StyleRanges::NATURAL))
            .unwrap_or_else(|e| panic!("natural seed {seed}: {e}"));
        assert_eq!((kinds, events), want, "natural seed {seed}");
        let transition = policy.nodes[1]
            .evidence
            .iter()
            .find(|e| e.action == "transition")
            .expect("p2's transition was tried");
        assert!(transition.blocked, "natural seed {seed}: {transition:?}");
        let pressed: f64 = transition
            .decision
            .split("broke through it pressing ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("natural seed {seed}: {}", transition.decision));
        assert!(
            pressed > 0.0 && pressed <= 25.0,
            "natural seed {seed}: pressed {pressed} N, the drawers' wrench limit is 25 N"
        );
    }
}

/// Latch 1's slide, lift, slide and lower are four translations, each found to end when the
/// slot's next channel opens (the next motion, tried at the phase's midpoint, is blocked): for
/// ten scripted demonstrations and five given at a person's pace.
#[test]
fn the_latch_becomes_free_space_and_four_translations_for_ten_seeds() {
    let want = (
        vec![
            K::FreeSpace,
            K::Translation,
            K::Translation,
            K::Translation,
            K::Translation,
        ],
        vec![
            E::GripperClose,
            E::BreakingContact,
            E::BreakingContact,
            E::BreakingContact,
            E::Done,
        ],
    );
    ten_seeds_give("latches", &want);
    for seed in 1..=5 {
        let (kinds, events, _) = taught("latches", seed, Some(StyleRanges::NATURAL))
            .unwrap_or_else(|e| panic!("natural seed {seed}: {e}"));
        assert_eq!((kinds, events), want, "natural seed {seed}");
    }
}

/// The one-leg's grasp, carry, slide into the socket, regrasp and screw: the paper's five
/// primitives for ten scripted demonstrations and three given at a person's pace — the lift out
/// of the stand and the carry one free-space phase, the slide one plane that ends with the leg
/// let go, the regrasp in place a free-space phase of its own.
#[test]
fn the_one_leg_becomes_its_five_primitives_for_ten_seeds() {
    let want = (
        vec![
            K::FreeSpace,
            K::FreeSpace,
            K::Plane,
            K::FreeSpace,
            K::Rotation,
        ],
        vec![
            E::GripperClose,
            E::MakingContact,
            E::GripperOpen,
            E::GripperClose,
            E::Done,
        ],
    );
    ten_seeds_give("one_leg", &want);
    for seed in 1..=3 {
        let (kinds, events, _) = taught("one_leg", seed, Some(StyleRanges::NATURAL))
            .unwrap_or_else(|e| panic!("natural seed {seed}: {e}"));
        assert_eq!((kinds, events), want, "natural seed {seed}");
    }
}

/// The FMB single-object insertion's grasp from the tray, carry and set-down in the fixture,
/// regrasp, carry to the board, slide into the square hole and push home: the paper's six
/// primitives (Fig. 14a) for ten scripted demonstrations and three given at a person's pace —
/// four free-space phases (each grasp and each letting go ends one), the slide a plane ended by
/// the peg dropping in, the push home a translation.
#[test]
fn the_fmb_insertion_becomes_its_six_primitives_for_ten_seeds() {
    let want = (
        vec![
            K::FreeSpace,
            K::FreeSpace,
            K::FreeSpace,
            K::FreeSpace,
            K::Plane,
            K::Translation,
        ],
        vec![
            E::GripperClose,
            E::GripperOpen,
            E::GripperClose,
            E::MakingContact,
            E::BreakingContact,
            E::Done,
        ],
    );
    ten_seeds_give("fmb", &want);
    for seed in 1..=3 {
        let (kinds, events, _) = taught("fmb", seed, Some(StyleRanges::NATURAL))
            .unwrap_or_else(|e| panic!("natural seed {seed}: {e}"));
        assert_eq!((kinds, events), want, "natural seed {seed}");
    }
}

/// The coffee machine's push up onto the group head's lip, slide until the lug rises into the
/// opening, push home and turn about the basket's axis: the paper's three primitives (Sec.
/// VI-E) — free-space until the lip is met, a plane ended by the lug rising into the opening
/// (the next phase, tried at the slide's midpoint, is the push along the basket's axis, blocked
/// by the lip), a rotation about a fitted axis 6.5 cm from the hand, turned to its end — for
/// ten scripted demonstrations and three given at a person's pace.
#[test]
fn the_coffee_machine_becomes_free_space_plane_rotation_for_ten_seeds() {
    let want = (
        vec![K::FreeSpace, K::Plane, K::Rotation],
        vec![E::MakingContact, E::BreakingContact, E::Done],
    );
    ten_seeds_give("coffee_machine", &want);
    for seed in 1..=3 {
        let (kinds, events, policy) = taught("coffee_machine", seed, Some(StyleRanges::NATURAL))
            .unwrap_or_else(|e| panic!("natural seed {seed}: {e}"));
        assert_eq!((kinds, events), want, "natural seed {seed}");
        // The turn's axis is the basket's, not the hand's: vertical, its point 6.5 cm from
        // where the hand starts the turn.
        let Some(lfd::policy::PrimitiveParams::Rotation {
            axis,
            point_m,
            about_tool_axis,
            hand_start: Some(h),
            ..
        }) = policy.nodes.last().map(|n| &n.params)
        else {
            panic!("natural seed {seed}: the last node is no rotation with its hand start");
        };
        assert!(!about_tool_axis, "natural seed {seed}");
        assert!(axis[2].abs() > 0.99, "natural seed {seed}: axis {axis:?}");
        let r = ((point_m[0] - h.position_m[0]).powi(2) + (point_m[1] - h.position_m[1]).powi(2))
            .sqrt();
        assert!(
            (r - 0.065).abs() < 0.005,
            "natural seed {seed}: the axis {:.1} cm from the hand",
            r * 100.0
        );
    }
}

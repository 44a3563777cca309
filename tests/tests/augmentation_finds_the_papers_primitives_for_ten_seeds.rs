//! Contact-based augmentation (paper Sec. V-C-1), done by the robot in the cell without ground
//! truth, turns the puzzle demonstration into the paper's seven primitives (free-space, plane,
//! translation, rotation, translation, rotation, translation) and the drawer into free-space,
//! translation, translation, with the transitions verified — for 10 demonstration seeds each.

use lfd::policy::{PrimitiveKind as K, TransitionEvent as E};
use studio_server::tasks::load_task;

/// The primitives and events taught from the demonstration of `seed`, or why the scripted
/// demonstration was refused.
fn kinds_and_events(task: &str, seed: u64) -> Result<(Vec<K>, Vec<E>), String> {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks").join(task))
        .expect("the task loads");
    let dir = tempfile::tempdir().expect("temp dir");
    let r = match studio_server::teach::teach(
        &t,
        &t.file.demo.variant,
        None,
        &studio_server::teach::DemoOptions::seeded(seed),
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
    Ok((r.kinds, r.events))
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

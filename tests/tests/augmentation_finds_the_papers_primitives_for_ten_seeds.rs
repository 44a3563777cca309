//! Contact-based augmentation (paper Sec. V-C-1), done by the robot in the cell without ground
//! truth, turns the puzzle demonstration into the paper's seven primitives (free-space, plane,
//! translation, rotation, translation, rotation, translation) and the drawer into free-space,
//! translation, translation, with the transitions verified — for 10 demonstration seeds each.

use lfd::policy::{PrimitiveKind as K, TransitionEvent as E};
use studio_server::tasks::load_task;

fn kinds_and_events(task: &str, seed: u64) -> (Vec<K>, Vec<E>) {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks").join(task))
        .expect("the task loads");
    let dir = tempfile::tempdir().expect("temp dir");
    let r = studio_server::teach::teach(&t, &t.file.demo.variant, None, seed, dir.path())
        .unwrap_or_else(|e| panic!("{task} seed {seed}: {e:#}"));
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
    (r.kinds, r.events)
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
    let wrong: Vec<_> = (0..10)
        .map(|seed| (seed, kinds_and_events("insertion_puzzle", seed)))
        .filter(|(_, (k, e))| *k != want_kinds || *e != want_events)
        .collect();
    assert!(wrong.is_empty(), "{wrong:?}");
}

#[test]
fn the_drawer_becomes_free_space_translation_translation_for_ten_seeds() {
    let want = (
        vec![K::FreeSpace, K::Translation, K::Translation],
        vec![E::GripperClose, E::BreakingContact, E::Done],
    );
    let wrong: Vec<_> = (0..10)
        .map(|seed| (seed, kinds_and_events("drawer", seed)))
        .filter(|(_, got)| *got != want)
        .collect();
    assert!(wrong.is_empty(), "{wrong:?}");
}

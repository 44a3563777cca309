//! The scripted demonstrations, recorded through the kinesthetic teaching hand and read back
//! like a person's, segment into the paper's phase counts for 10 seeds each: the drawer into
//! three (grasp; push the handle down; pull), the insertion puzzle into seven (approach; slide
//! on the board; push down; turn; push down; turn; push down), the door lock into three
//! (approach; slide the key into the keyhole; turn it).

use lfd::segmentation::SegmentLabel;
use studio_server::tasks::load_task;
use studio_server::teach::segment_recording;

/// Seed, segment labels, success stages of one recorded demonstration.
type DemoPhases = (u64, Vec<SegmentLabel>, Vec<(String, bool)>);

fn phases(task: &str, seeds: std::ops::Range<u64>) -> Vec<DemoPhases> {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks").join(task))
        .expect("the task loads");
    let dir = tempfile::tempdir().expect("temp dir");
    seeds
        .map(|seed| {
            let out = dir.path().join(format!("{task}-{seed}.mcap"));
            let summary = studio_server::teach::record_demo(
                &t,
                &t.file.demo.variant,
                &studio_server::teach::DemoOptions::seeded(seed),
                &out,
            )
            .expect("the demo runs");
            assert_eq!(
                summary.problem, None,
                "seed {seed}: the script did not go as planned"
            );
            assert_eq!(
                summary.stop, None,
                "seed {seed}: the supervisor stopped the demonstration"
            );
            let report =
                segment_recording(&out, &Default::default()).expect("the recording segments");
            let labels = report
                .segmentation
                .segments
                .iter()
                .map(|s| s.label)
                .collect();
            (seed, labels, summary.stages)
        })
        .collect()
}

#[test]
fn the_drawer_demonstration_has_three_phases_for_ten_seeds() {
    use SegmentLabel::{FreeSpace, InContact};
    for (seed, labels, stages) in phases("drawer", 0..10) {
        assert_eq!(labels, [FreeSpace, InContact, InContact], "seed {seed}");
        assert!(
            stages.iter().all(|(_, ok)| *ok),
            "seed {seed}: the demonstration itself must open the drawer: {stages:?}"
        );
    }
}

#[test]
fn the_puzzle_demonstration_has_seven_phases_for_ten_seeds() {
    use SegmentLabel::{FreeSpace, InContact};
    for (seed, labels, stages) in phases("insertion_puzzle", 0..10) {
        assert_eq!(
            labels,
            [
                FreeSpace, InContact, InContact, InContact, InContact, InContact, InContact
            ],
            "seed {seed}"
        );
        assert!(
            stages.iter().all(|(_, ok)| *ok),
            "seed {seed}: the demonstration itself must complete the puzzle: {stages:?}"
        );
    }
}

#[test]
fn the_door_lock_demonstration_has_three_phases_for_ten_seeds() {
    // The paper's Sec. VI-D: approach, slide the key on the lock's face into the keyhole,
    // turn it 120° (the push to the keyhole's bottom lies within the turn's phase: it moves
    // less than the 2 cm merge).
    use SegmentLabel::{FreeSpace, InContact};
    for (seed, labels, stages) in phases("door_locks", 0..10) {
        assert_eq!(labels, [FreeSpace, InContact, InContact], "seed {seed}");
        assert!(
            stages.iter().all(|(_, ok)| *ok),
            "seed {seed}: the demonstration itself must toggle the lock: {stages:?}"
        );
    }
}

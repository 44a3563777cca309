//! An episode's F/T sensor reads like a real one — noise, an offset drawn per episode — and is
//! tared over a rest window with the part in the hand, so that at the start of the episode the
//! estimate every decision reads is near zero while the raw sample is noisy.

use robot_bridge::{Robot, SensorModel};
use studio_server::tasks::{TARE_WINDOW_SECS, load_task, task_cell};

#[test]
fn the_part_in_the_hand_and_the_offset_are_tared_away() {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks/insertion_puzzle"))
        .expect("the task loads");
    let v = t.variant("orange").expect("orange");
    for seed in [3, 4] {
        let cell = task_cell(&t, v, SensorModel::wrist(seed)).expect("the cell stages");
        assert!(!cell.taring());
        let s = cell.state();
        assert!(
            s.time_secs >= TARE_WINDOW_SECS,
            "the tare ran: t = {}",
            s.time_secs
        );
        let est = (0..3).map(|i| s.wrench_ee[i].abs()).fold(0.0, f64::max);
        assert!(
            est < 0.3,
            "seed {seed}: estimate after the tare {:?}",
            s.wrench_ee
        );
        let noise = (0..3)
            .map(|i| (s.raw_wrench_ee[i] - s.wrench_ee[i]).abs())
            .fold(0.0, f64::max);
        assert!(noise > 1e-3, "seed {seed}: the raw sample carries noise");
    }
    // An ideal sensor is tared too, and reads (almost) exactly zero: the part's weight is not
    // taken from the model.
    let cell = task_cell(&t, v, SensorModel::IDEAL).expect("the cell stages");
    let s = cell.state();
    assert!(
        s.wrench_ee[..3].iter().all(|f| f.abs() < 0.05),
        "{:?}",
        s.wrench_ee
    );
}

#[test]
fn a_bad_sensor_model_is_refused_by_name() {
    let t = load_task(&studio_tests::repo_root().join("assets/tasks/insertion_puzzle"))
        .expect("the task loads");
    let v = t.variant("orange").expect("orange");
    let mut m = SensorModel::wrist(0);
    m.force_noise_n = -0.2;
    let e = task_cell(&t, v, m).expect_err("refused").to_string();
    assert!(e.contains("sensor.force_noise_n"), "{e}");
}

//! Segmentation on synthetic demonstrations with planted force edges, gripper actions and
//! zero-velocity crossings; and on broken input, which must give diagnostics, not panics.

use lfd::Demonstration;
use lfd::segmentation::{BoundarySource, SegmentLabel, SegmentationParams, segment};

use lfd::synthetic::{Phase, phase};

fn demo(phases: &[Phase], force_noise_n: f64, seed: u64) -> Demonstration {
    lfd::synthetic::demonstration(phases, 1000.0, force_noise_n, seed)
}

fn survivors(s: &lfd::Segmentation, src: BoundarySource) -> Vec<f64> {
    s.boundaries
        .iter()
        .filter(|b| b.survived && b.source == src)
        .map(|b| b.time_secs)
        .collect()
}

#[test]
fn planted_force_edges_are_found_in_noise() {
    let d = demo(
        &[
            phase(1.0, [0.05, 0.0, 0.0], 0.0, 0.0, 1.0),
            phase(2.0, [0.0, 0.06, 0.0], 0.0, 15.0, 1.0),
            phase(1.0, [-0.05, 0.0, 0.0], 0.0, 0.0, 1.0),
        ],
        0.8,
        1,
    );
    let s = segment(&d, &SegmentationParams::default());
    let rising = survivors(&s, BoundarySource::ForceRising);
    let falling = survivors(&s, BoundarySource::ForceFalling);
    assert_eq!(rising.len(), 1, "{:?}", s.boundaries);
    assert_eq!(falling.len(), 1, "{:?}", s.boundaries);
    assert!(
        (rising[0] - 1.0).abs() < 0.01 && (falling[0] - 3.0).abs() < 0.01,
        "{rising:?} {falling:?}"
    );
    let labels: Vec<_> = s.segments.iter().map(|x| x.label).collect();
    assert_eq!(
        labels,
        [
            SegmentLabel::FreeSpace,
            SegmentLabel::InContact,
            SegmentLabel::FreeSpace
        ]
    );
    // TVD removed the noise: the denoised force inside the contact is flat within 0.5 N.
    let inner = &s.denoised_force_n[1500..2500];
    let (lo, hi) = inner
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
    assert!(hi - lo < 0.5, "denoised spread {:.3}", hi - lo);
}

#[test]
fn planted_zero_velocity_crossings_split_an_in_contact_segment() {
    let d = demo(
        &[
            phase(0.8, [0.06, 0.0, 0.0], 0.0, 15.0, 0.0),
            phase(0.3, [0.0; 3], 0.0, 15.0, 0.0),
            phase(0.8, [0.0, 0.0, -0.05], 0.0, 15.0, 0.0),
            phase(0.3, [0.0; 3], 0.0, 15.0, 0.0),
            phase(1.0, [0.0; 3], std::f64::consts::FRAC_PI_2, 15.0, 0.0),
        ],
        0.5,
        2,
    );
    let s = segment(&d, &SegmentationParams::default());
    let zvc = survivors(&s, BoundarySource::Zvc);
    assert_eq!(zvc.len(), 2, "{:?}", s.boundaries);
    // Each crossing is where a planted motion comes to rest (at 0.8 s and 1.9 s).
    assert!(
        (zvc[0] - 0.8).abs() < 0.05 && (zvc[1] - 1.9).abs() < 0.05,
        "{zvc:?}"
    );
    assert_eq!(s.segments.len(), 3);
    assert!(
        s.segments
            .iter()
            .all(|x| x.label == SegmentLabel::InContact)
    );
    // The last phase is a pure turn: it survives the 2 cm rule through its rotation.
    assert!(s.segments[2].displacement_m < 0.005 && s.segments[2].rotation_rad > 1.5);
}

#[test]
fn gripper_actions_are_boundaries() {
    let d = demo(
        &[
            phase(1.0, [0.05, 0.0, -0.05], 0.0, 0.0, 1.0),
            phase(0.3, [0.0; 3], 0.0, 0.0, 0.0),
            phase(1.0, [0.0, 0.0, 0.08], 0.0, 0.0, 0.0),
        ],
        0.2,
        3,
    );
    let s = segment(&d, &SegmentationParams::default());
    let g = survivors(&s, BoundarySource::Gripper);
    assert_eq!(g.len(), 1, "{:?}", s.boundaries);
    assert!((g[0] - 1.0).abs() < 0.01, "{g:?}");
    assert_eq!(s.segments.len(), 2);
}

#[test]
fn segments_that_barely_move_are_merged_away_and_say_so() {
    // A force blip while standing still: its edges are candidates that do not survive.
    let d = demo(
        &[
            phase(1.0, [0.06, 0.0, 0.0], 0.0, 0.0, 1.0),
            phase(0.5, [0.002, 0.0, 0.0], 0.0, 20.0, 1.0),
            phase(1.0, [0.0, 0.06, 0.0], 0.0, 0.0, 1.0),
        ],
        0.3,
        4,
    );
    let s = segment(&d, &SegmentationParams::default());
    assert!(
        s.boundaries
            .iter()
            .any(|b| b.source == BoundarySource::ForceRising && !b.survived)
    );
    assert!(s.segments.len() <= 2, "{:?}", s.segments);
    assert!(
        s.segments
            .iter()
            .all(|x| x.displacement_m.max(x.rotation_rad * 0.1) >= 0.02)
    );
}

#[test]
fn thresholds_are_parameters() {
    let d = demo(
        &[
            phase(1.0, [0.05, 0.0, 0.0], 0.0, 0.0, 1.0),
            phase(1.0, [0.0, 0.05, 0.0], 0.0, 8.0, 1.0),
        ],
        0.2,
        5,
    );
    let rising = |s: &lfd::Segmentation| {
        s.boundaries
            .iter()
            .filter(|b| b.source == BoundarySource::ForceRising)
            .count()
    };
    assert_eq!(
        rising(&segment(&d, &SegmentationParams::default())),
        0,
        "8 N is under the paper's 10 N"
    );
    let low = SegmentationParams {
        edge_threshold_n: 5.0,
        ..SegmentationParams::default()
    };
    let s = segment(&d, &low);
    assert_eq!(rising(&s), 1);
    assert_eq!(s.segments.len(), 2);
    assert_eq!(s.segments[0].label, SegmentLabel::FreeSpace);
}

#[test]
fn broken_demonstrations_give_diagnostics_not_panics() {
    let empty = segment(&Demonstration::default(), &SegmentationParams::default());
    assert!(empty.segments.is_empty() && !empty.diagnostics.is_empty());

    let one = demo(&[phase(0.001, [0.0; 3], 0.0, 3.0, 1.0)], 0.0, 6);
    let s = segment(&one, &SegmentationParams::default());
    assert_eq!(s.segments.len(), 1);
    assert!(!s.diagnostics.is_empty());

    let constant = demo(&[phase(2.0, [0.0; 3], 0.0, 5.0, 0.5)], 0.0, 7);
    let s = segment(&constant, &SegmentationParams::default());
    assert_eq!(s.segments.len(), 1);

    let mut nan = demo(
        &[
            phase(1.0, [0.05, 0.0, 0.0], 0.0, 0.0, 1.0),
            phase(1.0, [0.0, 0.05, 0.0], 0.0, 15.0, 1.0),
        ],
        0.3,
        8,
    );
    for (i, w) in nan.waypoints.iter_mut().enumerate() {
        if i % 97 == 0 {
            w.wrench_base[2] = f64::NAN;
            w.gripper_g = f64::NAN;
        }
        if i % 301 == 0 {
            w.time_secs = f64::NAN;
        }
    }
    let s = segment(&nan, &SegmentationParams::default());
    assert!(
        s.diagnostics.iter().any(|d| d.contains("non-finite")),
        "{:?}",
        s.diagnostics
    );
    assert!(s.denoised_force_n.iter().all(|x| x.is_finite()));
    assert_eq!(s.segments.len(), 2);
}

/// A demonstration that never comes to rest: at each waypoint (1 kHz) the hand moves with
/// `v(t)` (m/s, base frame) and turns about base z at `w(t)` (rad/s), pressing with 15 N.
fn flowing(secs: f64, v: impl Fn(f64) -> [f64; 3], w: impl Fn(f64) -> f64) -> Demonstration {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    let dt = 1e-3;
    let mut p = Vector3::new(0.4, 0.0, 0.3);
    let mut yaw = 0.0;
    let mut waypoints = Vec::new();
    let mut noise = lfd::synthetic::Noise::new(9);
    for k in 0..(secs / dt) as usize {
        let t = k as f64 * dt;
        p += Vector3::from(v(t)) * dt;
        yaw += w(t) * dt;
        let f = 15.0 + 0.3 * noise.gauss();
        waypoints.push(lfd::Waypoint {
            time_secs: t,
            base_from_ee: Isometry3::from_parts(
                Translation3::from(p),
                UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, yaw),
            ),
            wrench_ee: [0.0, 0.0, -f, 0.0, 0.0, 0.0],
            wrench_base: [0.0, 0.0, f, 0.0, 0.0, 0.0],
            gripper_g: 0.0,
            q: [0.0; 7],
            dq: [0.0; 7],
        });
    }
    Demonstration {
        waypoints,
        events: Vec::new(),
    }
}

#[test]
fn motion_that_never_rests_is_split_where_its_direction_changes() {
    // A slide at 2 cm/s straight into a drop at 5 cm/s, the drop straight into a turn at
    // 60°/s, the turn straight into another drop: no rest anywhere.
    let d = flowing(
        6.0,
        |t| match t {
            t if t < 3.0 => [-0.02, 0.0, 0.0],
            t if t < 3.6 => [0.0, 0.0, -0.05],
            t if t < 5.1 => [0.0; 3],
            _ => [0.0, 0.0, -0.03],
        },
        |t| {
            if (3.6..5.1).contains(&t) {
                60f64.to_radians()
            } else {
                0.0
            }
        },
    );
    let s = segment(&d, &SegmentationParams::default());
    let zvc = survivors(&s, BoundarySource::Zvc);
    assert_eq!(zvc.len(), 3, "{:?}", s.boundaries);
    for (got, want) in zvc.iter().zip([3.0, 3.6, 5.1]) {
        assert!((got - want).abs() < 0.06, "{zvc:?}");
    }
    assert_eq!(s.segments.len(), 4);
}

#[test]
fn a_hesitation_on_the_way_is_not_a_boundary() {
    // A push down at 2 cm/s that slows to a tenth for 0.3 s and goes on: one motion.
    let d = flowing(
        3.3,
        |t| {
            let v = if (1.5..1.8).contains(&t) { 0.002 } else { 0.02 };
            [0.0, 0.0, -v]
        },
        |_| 0.0,
    );
    let s = segment(&d, &SegmentationParams::default());
    assert!(
        survivors(&s, BoundarySource::Zvc).is_empty(),
        "{:?}",
        s.boundaries
    );
    assert_eq!(s.segments.len(), 1);
}

#[test]
fn a_curved_path_is_one_motion() {
    // The hand on an arc of 0.3 m radius at 5 cm/s, through 90° (a door's handle).
    let r = 0.3;
    let w = 0.05 / r;
    let d = flowing(
        std::f64::consts::FRAC_PI_2 / w,
        move |t| [-0.05 * (w * t).sin(), 0.05 * (w * t).cos(), 0.0],
        |_| 0.0,
    );
    let s = segment(&d, &SegmentationParams::default());
    assert!(
        survivors(&s, BoundarySource::Zvc).is_empty(),
        "{:?}",
        s.boundaries
    );
    assert_eq!(s.segments.len(), 1);
}

/// Grasp, then pull 10 cm in contact with the gripper closed; then `tail`.
fn grasp_pull_then(tail: &[Phase]) -> Demonstration {
    let mut phases = vec![
        phase(1.0, [0.0, 0.0, -0.05], 0.0, 0.0, 1.0),
        phase(0.3, [0.0; 3], 0.0, 0.0, 0.27),
        phase(2.0, [-0.1, 0.0, 0.0], 0.0, 14.0, 0.27),
    ];
    phases.extend_from_slice(tail);
    demo(&phases, 0.3, 5)
}

#[test]
fn letting_go_and_withdrawing_ends_the_demonstration_not_a_phase() {
    // Let go, take the hand away — the way back pushed on by what was let go (a handle
    // springing back) for its first part.
    let d = grasp_pull_then(&[
        phase(0.5, [0.0; 3], 0.0, 12.0, 1.0),
        phase(0.5, [0.0, 0.0, 0.03], 0.0, 8.0, 1.0),
        phase(1.0, [0.0, 0.0, 0.05], 0.0, 0.0, 1.0),
    ]);
    let s = segment(&d, &SegmentationParams::default());
    let labels: Vec<_> = s.segments.iter().map(|x| x.label).collect();
    assert_eq!(
        labels,
        [SegmentLabel::FreeSpace, SegmentLabel::InContact],
        "{:?}",
        s.segments
    );
    let w = s.withdrawal.as_ref().expect("the withdrawal is found");
    assert!(
        (w.start_secs - 3.3).abs() < 0.05,
        "starts at {}",
        w.start_secs
    );
    assert_eq!(w.end, d.len());
    assert_eq!(s.segments.last().map(|x| x.end), Some(w.start));
    // Releasing and staying in contact to the end is not a withdrawal.
    let held = grasp_pull_then(&[phase(1.0, [0.0, 0.0, 0.05], 0.0, 12.0, 1.0)]);
    assert!(
        segment(&held, &SegmentationParams::default())
            .withdrawal
            .is_none()
    );
}

/// A part grasped, lifted, carried over (both free), then slid on a surface pressing 5 N: the
/// grasped stretch's mean force is over 2 N, so zero-velocity crossings refine it — at the
/// lift's rest and at the slide's start — but the lift and the carry, free both, are one
/// free-space phase: no contact changed between them.
#[test]
fn free_motions_that_only_a_rest_separates_are_one_phase() {
    let d = demo(
        &[
            phase(1.0, [0.0, 0.0, -0.05], 0.0, 0.2, 1.0),
            phase(0.5, [0.0; 3], 0.0, 0.2, 0.0),
            phase(1.0, [0.0, 0.0, 0.06], 0.0, 0.3, 0.0),
            phase(0.3, [0.0; 3], 0.0, 0.3, 0.0),
            phase(1.5, [0.10, 0.12, 0.0], 0.0, 0.3, 0.0),
            phase(0.4, [0.0; 3], 0.0, 5.0, 0.0),
            phase(4.0, [0.0, 0.06, 0.0], 0.0, 5.0, 0.0),
            phase(0.4, [0.0; 3], 0.0, 5.0, 0.0),
        ],
        0.2,
        3,
    );
    let s = segment(&d, &SegmentationParams::default());
    let labels: Vec<_> = s.segments.iter().map(|x| x.label).collect();
    assert_eq!(
        labels,
        [
            SegmentLabel::FreeSpace,
            SegmentLabel::FreeSpace,
            SegmentLabel::InContact
        ],
        "{:?}",
        s.boundaries
    );
    // The lift's rest was a crossing, merged away; the carry's end into the slide is kept.
    let merged: Vec<_> = s
        .boundaries
        .iter()
        .filter(|b| b.source == BoundarySource::Zvc && !b.survived)
        .map(|b| b.time_secs)
        .collect();
    assert!(
        merged.iter().any(|t| (t - 2.5).abs() < 0.1),
        "{:?}",
        s.boundaries
    );
    assert!(s.segments[1].path_length_m > 0.2, "lift and carry in one");
}

//! Segmentation on synthetic demonstrations with planted force edges, gripper actions and
//! zero-velocity crossings; and on broken input, which must give diagnostics, not panics.

use lfd::segmentation::{BoundarySource, SegmentLabel, SegmentationParams, segment};
use lfd::{Demonstration, Waypoint};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const RATE: f64 = 1000.0;

struct Noise(u64);
impl Noise {
    /// Roughly Gaussian, σ ≈ 1 (sum of uniforms).
    fn next(&mut self) -> f64 {
        let mut s = 0.0;
        for _ in 0..12 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s += ((self.0 >> 11) as f64) / ((1u64 << 53) as f64);
        }
        s - 6.0
    }
}

/// A phase of a synthetic demonstration: duration, motion (m, rad about z) done smoothly over
/// it, force norm (N, along z), gripper g.
#[derive(Clone, Copy)]
struct Phase {
    secs: f64,
    moves: [f64; 3],
    turn_rad: f64,
    force_n: f64,
    g: f64,
}

fn phase(secs: f64, moves: [f64; 3], turn_rad: f64, force_n: f64, g: f64) -> Phase {
    Phase {
        secs,
        moves,
        turn_rad,
        force_n,
        g,
    }
}

fn demo(phases: &[Phase], force_noise_n: f64, seed: u64) -> Demonstration {
    let mut noise = Noise(seed);
    let mut w = Vec::new();
    let mut p = Vector3::new(0.4, 0.0, 0.3);
    let mut yaw = 0.0;
    let mut t = 0.0;
    for ph in phases {
        let n = (ph.secs * RATE) as usize;
        let start = p;
        let yaw0 = yaw;
        for k in 0..n {
            let a = (k + 1) as f64 / n as f64;
            let s = a * a * (3.0 - 2.0 * a);
            p = start + Vector3::from(ph.moves) * s;
            yaw = yaw0 + ph.turn_rad * s;
            let pose = Isometry3::from_parts(
                Translation3::from(p),
                UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, yaw),
            );
            let f = ph.force_n + force_noise_n * noise.next();
            w.push(Waypoint {
                time_secs: t,
                base_from_ee: pose,
                wrench_ee: [0.0, 0.0, -f, 0.0, 0.0, 0.0],
                wrench_base: [0.0, 0.0, f, 0.0, 0.0, 0.0],
                gripper_g: ph.g,
                q: [0.0; 7],
                dq: [0.0; 7],
            });
            t += 1.0 / RATE;
        }
    }
    Demonstration {
        waypoints: w,
        events: Vec::new(),
    }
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
    // Each crossing lies inside its planted rest (0.8–1.1 s and 1.9–2.2 s).
    assert!(
        zvc[0] > 0.8 && zvc[0] < 1.1 && zvc[1] > 1.9 && zvc[1] < 2.2,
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
    assert_eq!(
        segment(&d, &SegmentationParams::default()).segments.len(),
        1,
        "8 N is under the paper's 10 N"
    );
    let low = SegmentationParams {
        edge_threshold_n: 5.0,
        ..SegmentationParams::default()
    };
    assert_eq!(segment(&d, &low).segments.len(), 2);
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

//! Synthetic demonstrations with known structure, for tests and benchmarks: phases of smooth
//! motion with a planted force level and gripper state, and seeded noise.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::demonstration::{Demonstration, Waypoint};

/// One phase: its duration, the motion done smoothly over it (m, base frame; rad about z),
/// the force norm held (N, along base z) and the gripper opening g.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    pub secs: f64,
    pub moves_m: [f64; 3],
    pub turn_rad: f64,
    pub force_n: f64,
    pub g: f64,
}

/// A phase (shorthand).
pub fn phase(secs: f64, moves_m: [f64; 3], turn_rad: f64, force_n: f64, g: f64) -> Phase {
    Phase {
        secs,
        moves_m,
        turn_rad,
        force_n,
        g,
    }
}

/// Seeded, roughly Gaussian noise (σ ≈ 1; Irwin–Hall of 12 uniforms).
#[derive(Debug, Clone)]
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Self {
        Noise(seed.wrapping_add(0x9e37_79b9_7f4a_7c15))
    }

    pub fn gauss(&mut self) -> f64 {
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

/// A demonstration at `rate_hz` through `phases`, with force noise of σ `force_noise_n`.
pub fn demonstration(
    phases: &[Phase],
    rate_hz: f64,
    force_noise_n: f64,
    seed: u64,
) -> Demonstration {
    let mut noise = Noise::new(seed);
    let mut waypoints = Vec::new();
    let mut p = Vector3::new(0.4, 0.0, 0.3);
    let mut yaw = 0.0;
    let mut t = 0.0;
    for ph in phases {
        let n = (ph.secs * rate_hz).round().max(1.0) as usize;
        let (start, yaw0) = (p, yaw);
        for k in 0..n {
            let a = (k + 1) as f64 / n as f64;
            let s = a * a * (3.0 - 2.0 * a);
            p = start + Vector3::from(ph.moves_m) * s;
            yaw = yaw0 + ph.turn_rad * s;
            let pose = Isometry3::from_parts(
                Translation3::from(p),
                UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, yaw),
            );
            let f = ph.force_n + force_noise_n * noise.gauss();
            waypoints.push(Waypoint {
                time_secs: t,
                base_from_ee: pose,
                wrench_ee: [0.0, 0.0, -f, 0.0, 0.0, 0.0],
                wrench_base: [0.0, 0.0, f, 0.0, 0.0, 0.0],
                gripper_g: ph.g,
                q: [0.0; 7],
                dq: [0.0; 7],
            });
            t += 1.0 / rate_hz;
        }
    }
    Demonstration {
        waypoints,
        events: Vec::new(),
    }
}

//! The plane primitive (paper Sec. V-B): the plane is instantiated where contact is made (the
//! pose at the primitive's start), the demonstrated motion on it is replayed from there in the
//! plane's frame while pressing with `press_n` along the normal, then (once an aligner exists)
//! a servo step, then an Archimedean spiral search of radius `spiral_radius_m` on the surface.
//!
//! Ends on a tangential force over `mce_tangential_n` (making-contact), a displacement along
//! the normal over `bce_m` (breaking-contact: the part dropped into a hole), or no event when
//! the spiral is done (no-contact).

use ec_params::{Gains, Thresholds};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::policy::{TrajectoryPoint, TransitionEvent};
use crate::primitives::{Observation, Primitive, Step};

/// Parameters of the plane primitive (defaults: the paper's Table I).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlaneConfig {
    /// Pressing force along the normal, N.
    pub press_n: f64,
    /// Tangential force that ends it with making-contact, N (`MCE^p`).
    pub mce_tangential_n: f64,
    /// Displacement along the normal that ends it with breaking-contact, m (`BCE`).
    pub bce_m: f64,
    /// Spiral search radius, m (`r`).
    pub spiral_radius_m: f64,
    /// Distance between the spiral's turns, m.
    pub spiral_pitch_m: f64,
    /// Speed along the spiral, m/s.
    pub spiral_speed_m_s: f64,
    /// Advance the demonstration's clock only while the hand is this close to the goal, m.
    pub lead_m: f64,
    pub compliance: Gains,
}

impl Default for PlaneConfig {
    fn default() -> Self {
        PlaneConfig {
            press_n: 3.0,
            mce_tangential_n: Thresholds::TABLE_I.plane_mce_n,
            bce_m: Thresholds::TABLE_I.bce_m,
            spiral_radius_m: Thresholds::TABLE_I.spiral_radius_m,
            spiral_pitch_m: 0.004,
            spiral_speed_m_s: 0.01,
            lead_m: 0.01,
            compliance: Gains::TABLE_I,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Instance {
    base_from_start: Isometry3<f64>,
    /// Height of the plane along the normal where contact was made, m.
    height_m: f64,
    clock: f64,
    last_secs: f64,
    /// Arc length covered on the spiral, m (None while replaying).
    spiral_s: Option<f64>,
    spiral_centre: Vector3<f64>,
    spiral_rotation: UnitQuaternion<f64>,
}

/// The plane primitive's state.
#[derive(Debug, Clone)]
pub struct PlanePrimitive {
    config: PlaneConfig,
    normal: Vector3<f64>,
    trajectory: Vec<TrajectoryPoint>,
    instance: Option<Instance>,
    ended: Option<TransitionEvent>,
}

impl PlanePrimitive {
    /// A plane primitive with the fitted normal (pointing from the surface towards the hand) and
    /// the demonstrated motion on the plane.
    pub fn new(
        config: PlaneConfig,
        normal: Vector3<f64>,
        trajectory: Vec<TrajectoryPoint>,
    ) -> Self {
        PlanePrimitive {
            config,
            normal: normal.normalize(),
            trajectory,
            instance: None,
            ended: None,
        }
    }

    /// Whether the replay is over and the spiral search has begun.
    pub fn searching(&self) -> bool {
        self.instance.is_some_and(|i| i.spiral_s.is_some())
    }

    fn tangential(&self, v: &Vector3<f64>) -> Vector3<f64> {
        v - self.normal * v.dot(&self.normal)
    }

    /// The demonstrated pose at clock `c` moved to the plane instance (tangential motion and
    /// rotation relative to the demonstration's first sample).
    fn replayed(&self, inst: &Instance, c: f64) -> (Isometry3<f64>, bool) {
        let first = self.trajectory[0];
        let t0 = first.time_secs;
        let k = self
            .trajectory
            .partition_point(|p| p.time_secs - t0 <= c)
            .saturating_sub(1);
        let p0 = first.pose();
        let pk = self.trajectory[k].pose();
        let d = self.tangential(&(pk.translation.vector - p0.translation.vector));
        let rot = pk.rotation * p0.rotation.inverse() * inst.base_from_start.rotation;
        let pos = inst.base_from_start.translation.vector + d;
        (
            Isometry3::from_parts(Translation3::from(pos), rot),
            k + 1 >= self.trajectory.len(),
        )
    }
}

impl Primitive for PlanePrimitive {
    fn step(&mut self, obs: &Observation) -> Step {
        let c = self.config;
        let p = obs.base_from_ee.translation.vector;
        let n = self.normal;
        let inst = *self.instance.get_or_insert(Instance {
            base_from_start: obs.base_from_ee,
            height_m: p.dot(&n),
            clock: 0.0,
            last_secs: obs.time_secs,
            spiral_s: None,
            spiral_centre: p,
            spiral_rotation: obs.base_from_ee.rotation,
        });
        if self.ended.is_none() {
            let f = Vector3::new(obs.wrench_base[0], obs.wrench_base[1], obs.wrench_base[2]);
            if inst.height_m - p.dot(&n) > c.bce_m {
                self.ended = Some(TransitionEvent::BreakingContact);
            } else if self.tangential(&f).norm() > c.mce_tangential_n {
                self.ended = Some(TransitionEvent::MakingContact);
            }
        }
        if self.ended.is_some() {
            return Step::toward(obs, None, c.compliance, self.ended);
        }
        let dt = (obs.time_secs - inst.last_secs).max(0.0);
        let mut next = inst;
        next.last_secs = obs.time_secs;
        let goal = match inst.spiral_s {
            None if !self.trajectory.is_empty() => {
                let (goal, _) = self.replayed(&inst, inst.clock);
                if self.tangential(&(goal.translation.vector - p)).norm() <= c.lead_m {
                    next.clock += dt;
                }
                let (goal, at_end) = self.replayed(&inst, next.clock);
                if at_end && self.tangential(&(goal.translation.vector - p)).norm() < 0.002 {
                    next.spiral_s = Some(0.0);
                    next.spiral_centre = goal.translation.vector;
                    next.spiral_rotation = goal.rotation;
                }
                goal
            }
            _ => {
                // Archimedean spiral r = b θ, b = pitch / 2π, walked at constant speed.
                let s = inst.spiral_s.unwrap_or(0.0) + c.spiral_speed_m_s * dt;
                next.spiral_s = Some(s);
                let b = c.spiral_pitch_m / std::f64::consts::TAU;
                let theta = (2.0 * s / b).sqrt();
                let r = b * theta;
                if r > c.spiral_radius_m {
                    self.ended = Some(TransitionEvent::NoContact);
                }
                let e1 = self
                    .tangential(&Vector3::x())
                    .try_normalize(1e-6)
                    .unwrap_or_else(|| self.tangential(&Vector3::y()).normalize());
                let e2 = n.cross(&e1);
                let pos = inst.spiral_centre
                    + (e1 * theta.cos() + e2 * theta.sin()) * r.min(c.spiral_radius_m);
                Isometry3::from_parts(Translation3::from(pos), inst.spiral_rotation)
            }
        };
        self.instance = Some(next);
        // Press: the goal's height is the hand's own, less the press depth (the goal follows
        // the hand down, so a hole is followed into).
        let press = c.press_n / c.compliance.stiffness[2].max(1.0);
        let g = goal.translation.vector;
        let g = g - n * (g.dot(&n) - p.dot(&n)) - n * press;
        let goal = Isometry3::from_parts(Translation3::from(g), goal.rotation);
        Step::toward(obs, Some(goal), c.compliance, self.ended)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(t: f64, p: Vector3<f64>, f: [f64; 3]) -> Observation {
        Observation {
            time_secs: t,
            base_from_ee: Isometry3::from_parts(Translation3::from(p), UnitQuaternion::identity()),
            wrench_ee: [0.0; 6],
            wrench_base: [f[0], f[1], f[2], 0.0, 0.0, 0.0],
            gripper_g: 0.25,
        }
    }

    /// A board at z = 0.1 with a hole of radius `hole_r` at `hole`: the hand follows the goal
    /// at 3 cm/s on the surface and drops when over the hole. Returns the event and where.
    fn board(
        prim: &mut PlanePrimitive,
        start: Vector3<f64>,
        hole: Vector3<f64>,
        hole_r: f64,
    ) -> (Option<TransitionEvent>, Vector3<f64>) {
        let mut p = start;
        for k in 0..20_000 {
            let t = k as f64 * 0.01;
            let step = prim.step(&obs(t, p, [0.0, 0.0, 3.0]));
            if step.event.is_some() {
                return (step.event, p);
            }
            let g = step.setpoint.base_from_goal.translation.vector;
            let d = Vector3::new(g.x - p.x, g.y - p.y, 0.0);
            p += d * (0.0003 / d.norm().max(0.0003));
            let over = ((p.x - hole.x).powi(2) + (p.y - hole.y).powi(2)).sqrt() < hole_r;
            p.z = if over && g.z < p.z {
                p.z - 0.0005
            } else {
                p.z.max(0.1)
            };
            if !over {
                p.z = 0.1;
            }
        }
        (None, p)
    }

    fn slide(to: Vector3<f64>) -> Vec<TrajectoryPoint> {
        (0..=100)
            .map(|k| {
                let s = k as f64 / 100.0;
                TrajectoryPoint::new(
                    k as f64 * 0.05,
                    &Isometry3::from_parts(
                        Translation3::from(Vector3::new(0.5, 0.0, 0.1) + to * s),
                        UnitQuaternion::identity(),
                    ),
                    0.25,
                )
            })
            .collect()
    }

    #[test]
    fn the_replay_finds_the_hole_where_it_was_demonstrated() {
        let mut prim = PlanePrimitive::new(
            PlaneConfig::default(),
            Vector3::z(),
            slide(Vector3::new(0.05, 0.0, 0.0)),
        );
        let start = Vector3::new(0.45, 0.1, 0.1);
        let (e, p) = board(&mut prim, start, Vector3::new(0.5, 0.1, 0.0), 0.004);
        assert_eq!(e, Some(TransitionEvent::BreakingContact));
        assert!((p.x - 0.5).abs() < 0.005, "dropped at {p:?}");
    }

    #[test]
    fn the_spiral_finds_a_hole_two_centimetres_off_and_ends_without_one() {
        let demo = slide(Vector3::new(0.05, 0.0, 0.0));
        let mut prim = PlanePrimitive::new(PlaneConfig::default(), Vector3::z(), demo.clone());
        let start = Vector3::new(0.45, 0.0, 0.1);
        let (e, p) = board(&mut prim, start, Vector3::new(0.5, 0.02, 0.0), 0.004);
        assert!(prim.searching());
        assert_eq!(e, Some(TransitionEvent::BreakingContact), "at {p:?}");
        let mut prim = PlanePrimitive::new(PlaneConfig::default(), Vector3::z(), demo);
        let (e, _) = board(&mut prim, start, Vector3::new(0.6, 0.1, 0.0), 0.004);
        assert_eq!(e, Some(TransitionEvent::NoContact));
    }

    #[test]
    fn a_tangential_force_ends_it_with_making_contact() {
        let mut prim = PlanePrimitive::new(
            PlaneConfig::default(),
            Vector3::z(),
            slide(Vector3::new(0.05, 0.0, 0.0)),
        );
        let p = Vector3::new(0.5, 0.0, 0.1);
        assert_eq!(prim.step(&obs(0.0, p, [0.0, 0.0, 3.0])).event, None);
        let e = prim.step(&obs(0.01, p, [-6.0, 0.0, 3.0])).event;
        assert_eq!(e, Some(TransitionEvent::MakingContact));
    }
}

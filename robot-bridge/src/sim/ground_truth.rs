//! Simulator ground truth: for success checks, experiments and diagnosing scenes, never for
//! policies (they see [`RobotState`] only).

use nalgebra::{Isometry3, Translation3};

use super::cell::SimCell;

impl SimCell {
    /// Ground truth for diagnosing scenes, never for policies: the active contacts as
    /// (geom, geom, normal force N), named where the geoms have names (else `body/#id`).
    pub fn ground_truth_contacts(&self) -> Vec<(String, String, f64)> {
        let m = self.data.model();
        let name = |g: i32| {
            let g = g.max(0) as usize;
            m.id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, g)
                .map(str::to_string)
                .unwrap_or_else(|| {
                    let b = m.geom_bodyid()[g].max(0) as usize;
                    let body = m
                        .id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, b)
                        .unwrap_or("?");
                    format!("{body}/#{g}")
                })
        };
        self.data
            .contact()
            .iter()
            .enumerate()
            .map(|(i, c)| {
                (
                    name(c.geom[0]),
                    name(c.geom[1]),
                    self.data.contact_force(i)[0],
                )
            })
            .collect()
    }

    /// Ground truth for success checks, never for policies: whether the hand (its body or a
    /// finger) touches `body` or a body attached below it. `None` when the scene has no such
    /// body.
    pub fn ground_truth_hand_touches(&self, body: &str) -> Option<bool> {
        let body_obj = mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY;
        let m = self.data.model();
        let target = m.name_to_id(body_obj, body)?;
        let hand: Vec<usize> = ["hand", "finger_left", "finger_right"]
            .iter()
            .filter_map(|b| m.name_to_id(body_obj, b))
            .collect();
        let parents = m.body_parentid();
        let below_target = |mut b: usize| loop {
            if b == target {
                return true;
            }
            if b == 0 {
                return false;
            }
            b = parents[b].max(0) as usize;
        };
        let body_of = |g: i32| m.geom_bodyid()[g.max(0) as usize].max(0) as usize;
        Some(self.data.contact().iter().any(|c| {
            let (a, b) = (body_of(c.geom[0]), body_of(c.geom[1]));
            (hand.contains(&a) && below_target(b)) || (hand.contains(&b) && below_target(a))
        }))
    }

    /// Ground truth for success checks, never for policies: a joint's position (rad or m, the
    /// first coordinate of its `qpos`).
    pub fn ground_truth_joint_position(&self, joint: &str) -> Option<f64> {
        let id = self
            .data
            .model()
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_JOINT, joint)?;
        let adr = self.data.model().jnt_qposadr()[id] as usize;
        self.data.qpos().get(adr).copied()
    }

    /// Ground truth for success checks and experiments, never for policies: a body's pose.
    pub fn ground_truth_body_pose(&self, body: &str) -> Option<Isometry3<f64>> {
        let id = self
            .data
            .model()
            .name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, body)?;
        let p = self.data.xpos()[id];
        let q = self.data.xquat()[id];
        Some(Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[0], q[1], q[2], q[3],
            )),
        ))
    }
}

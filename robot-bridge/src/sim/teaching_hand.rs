//! Simulated kinesthetic teaching: a person's hand pulling the arm through a soft spring.
//!
//! On a real Panda a person guides the arm in gravity-compensation mode, holding it above the
//! wrist F/T sensor so that the sensor sees only the environment. The simulated cell does the
//! same: the arm is gravity-compensated and this spring-damper pulls link 7 (above the sensor)
//! at the TCP towards the hand's pose. The recorded wrench therefore comes from real contacts.

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::math::rotation_error;

/// The spring between the person's hand and the robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandSpring {
    /// Translational stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// Translational damping, N·s/m (on the TCP velocity).
    pub damping_n_s_per_m: f64,
    /// Rotational stiffness, N·m/rad.
    pub rot_stiffness_nm_per_rad: f64,
    /// Rotational damping, N·m·s/rad.
    pub rot_damping_nm_s_per_rad: f64,
    /// Largest force a person applies, N.
    pub max_force_n: f64,
    /// Largest torque a person applies, N·m.
    pub max_torque_nm: f64,
}

impl Default for HandSpring {
    fn default() -> Self {
        HandSpring {
            stiffness_n_per_m: 600.0,
            damping_n_s_per_m: 25.0,
            rot_stiffness_nm_per_rad: 15.0,
            rot_damping_nm_s_per_rad: 1.0,
            max_force_n: 60.0,
            max_torque_nm: 8.0,
        }
    }
}

impl HandSpring {
    /// Force and torque (base frame, at the TCP) the hand exerts on the robot.
    pub fn wrench(
        &self,
        base_from_hand: &Isometry3<f64>,
        base_from_tcp: &Isometry3<f64>,
        tcp_twist_base: &[f64; 6],
    ) -> (Vector3<f64>, Vector3<f64>) {
        let v = Vector3::new(tcp_twist_base[0], tcp_twist_base[1], tcp_twist_base[2]);
        let w = Vector3::new(tcp_twist_base[3], tcp_twist_base[4], tcp_twist_base[5]);
        let dp = base_from_hand.translation.vector - base_from_tcp.translation.vector;
        let dr = rotation_error(&base_from_hand.rotation, &base_from_tcp.rotation);
        let f = clamp_norm(
            self.stiffness_n_per_m * dp - self.damping_n_s_per_m * v,
            self.max_force_n,
        );
        let t = clamp_norm(
            self.rot_stiffness_nm_per_rad * dr - self.rot_damping_nm_s_per_rad * w,
            self.max_torque_nm,
        );
        (f, t)
    }
}

fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max { v * (max / n) } else { v }
}

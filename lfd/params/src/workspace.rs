//! Where a goal can be at all: the box, in the robot's base frame, that every setpoint, taught
//! waypoint and guide pose must lie in. A Panda reaches 0.855 m from its shoulder (0.333 m
//! above the base); the box holds that sphere with a margin, so that no plausible goal is
//! refused and a goal kilometres away is. The safety supervisor's workspace box (tighter,
//! configurable) stops the robot where it actually goes.

/// Lower corner of the reach box, base frame, m.
pub const REACH_MIN_M: [f64; 3] = [-1.2, -1.2, -0.3];
/// Upper corner of the reach box, base frame, m.
pub const REACH_MAX_M: [f64; 3] = [1.2, 1.2, 1.5];

/// Whether `p` (base frame, m) lies in the reach box; `None` when it does, else which axis is
/// out (0, 1, 2 for x, y, z).
pub fn outside_reach(p: &[f64; 3]) -> Option<usize> {
    (0..3).find(|&i| !(p[i] >= REACH_MIN_M[i] && p[i] <= REACH_MAX_M[i]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reach_box_holds_the_arms_reach_and_refuses_far_goals() {
        assert_eq!(outside_reach(&[0.5, 0.0, 0.3]), None);
        assert_eq!(outside_reach(&[0.0, 0.855, 0.333]), None);
        assert_eq!(outside_reach(&[1e300, 0.0, 0.3]), Some(0));
        assert_eq!(outside_reach(&[0.5, 0.0, f64::NAN]), Some(2));
    }
}

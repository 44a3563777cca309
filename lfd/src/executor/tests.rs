//! Tests of the executor: the funnel and the held force against a point hand under the
//! compliant controller reduced to its twist limit.

use super::*;
use crate::policy::{
    Edge, Node, PolicyGraph, PrimitiveKind, PrimitiveParams, SCHEMA_VERSION, TrajectoryPoint,
    TransitionEvent,
};
use crate::primitives::{Observation, Setpoint};
use nalgebra::UnitQuaternion;
use nalgebra::{Isometry3, Translation3, Vector3};

fn node(id: &str, kind: PrimitiveKind, params: PrimitiveParams, e: TransitionEvent) -> Node {
    Node {
        id: id.into(),
        kind,
        params,
        source_segment: None,
        expected_event: e,
        evidence: Vec::new(),
        recovery: Vec::new(),
        corrected_by: None,
    }
}

/// A demonstrated sample straight above or below `start`, at height `z`, the hand level.
fn vertical_point(start: &Vector3<f64>, t: f64, z: f64, gripper_g: f64) -> TrajectoryPoint {
    TrajectoryPoint {
        time_secs: t,
        position_m: [start.x, start.y, z],
        quaternion_xyzw: [0.0, 0.0, 0.0, 1.0],
        gripper_g,
        force_n: [0.0; 3],
    }
}

/// A free-space node replaying `trajectory` into making-contact with a floor (normal +z), then
/// a plane on it expecting breaking-contact.
fn free_space_then_plane(trajectory: Vec<TrajectoryPoint>) -> PolicyGraph {
    graph(vec![
        node(
            "p1",
            PrimitiveKind::FreeSpace,
            PrimitiveParams::FreeSpace {
                waypoints: [0, trajectory.len()],
                trajectory,
                visual_reference: None,
            },
            TransitionEvent::MakingContact,
        ),
        node(
            "p2",
            PrimitiveKind::Plane,
            PrimitiveParams::Plane {
                normal: [0.0, 0.0, 1.0],
                residual_m: 0.0,
                trajectory: Vec::new(),
                visual_reference: None,
            },
            TransitionEvent::BreakingContact,
        ),
    ])
}

fn graph(nodes: Vec<Node>) -> PolicyGraph {
    let edges = nodes
        .windows(2)
        .map(|w| Edge {
            from: w[0].id.clone(),
            to: w[1].id.clone(),
            on: w[0].expected_event,
        })
        .collect();
    PolicyGraph {
        schema_version: SCHEMA_VERSION,
        version: 1,
        parent_version: None,
        task: None,
        taught_from: None,
        start: nodes[0].id.clone(),
        nodes,
        edges,
        release_at_end: false,
    }
}

/// A point hand under the compliant controller, reduced to its twist limit: each 10 ms step
/// it moves towards the goal by at most `V_m Δt` per axis, and a floor at `floor_z` stops
/// it, pushing back with the spring force of the goal below it (up to F_m).
struct Hand {
    p: Vector3<f64>,
    t: f64,
    floor_z: f64,
    force_z: f64,
    path: Vec<(f64, Vector3<f64>)>,
    /// Where the floor is lower (a hole, a ledge's end) and a wall stands.
    world: World,
}

/// Obstacles beyond the floor: a hole of `hole_r_m` at `hole_xy` 3 cm deep, the floor ending
/// at `floor_end_x` (3 cm lower beyond), a wall at `wall_x` for `y < wall_y_max`.
#[derive(Default, Clone, Copy)]
struct World {
    hole_xy: Option<[f64; 2]>,
    hole_r_m: f64,
    floor_end_x: Option<f64>,
    wall: Option<(f64, f64)>,
}

impl World {
    fn floor(&self, floor_z: f64, p: &Vector3<f64>) -> f64 {
        let in_hole = self
            .hole_xy
            .is_some_and(|[x, y]| ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt() < self.hole_r_m);
        let beyond = self.floor_end_x.is_some_and(|x| p.x > x);
        if in_hole || beyond {
            floor_z - 0.03
        } else {
            floor_z
        }
    }
}

impl Hand {
    fn obs(&self) -> Observation {
        Observation {
            time_secs: self.t,
            base_from_ee: Isometry3::from_parts(
                Translation3::from(self.p),
                UnitQuaternion::identity(),
            ),
            wrench_ee: [0.0, 0.0, -self.force_z, 0.0, 0.0, 0.0],
            wrench_base: [0.0, 0.0, self.force_z, 0.0, 0.0, 0.0],
            gripper_g: 1.0,
        }
    }

    fn follow(&mut self, s: &Setpoint) {
        let c = s.compliance;
        let goal = s.base_from_goal.translation.vector;
        for i in 0..3 {
            let vmax = c.twist_limit[i] * 0.01;
            self.p[i] += (goal[i] - self.p[i]).clamp(-vmax, vmax);
        }
        if let Some((x, y_max)) = self.world.wall
            && self.p.y < y_max
            && self.p.x > x
        {
            self.p.x = x;
        }
        self.force_z = 0.0;
        let floor = self.world.floor(self.floor_z, &self.p);
        if self.p.z < floor {
            self.force_z = (c.stiffness[2] * (floor - goal.z)).min(c.wrench_limit[2]);
            self.p.z = floor;
        }
        self.t += 0.01;
        self.path.push((self.t, self.p));
    }

    /// A hand at rest at `p` over a floor at `floor_z`, nothing else in the way.
    fn over_floor(p: Vector3<f64>, floor_z: f64) -> Self {
        Hand {
            p,
            t: 0.0,
            floor_z,
            force_z: 0.0,
            path: Vec::new(),
            world: World::default(),
        }
    }

    /// Fastest motion along `-z` over any 0.1 s of the path between `from` and `to`, m/s.
    fn max_descent(&self, from: f64, to: f64) -> f64 {
        let pts: Vec<_> = self
            .path
            .iter()
            .filter(|(t, _)| *t >= from && *t <= to)
            .collect();
        pts.windows(11)
            .map(|w| (w[0].1.z - w[10].1.z) / (w[10].0 - w[0].0))
            .fold(0.0, f64::max)
    }
}

fn run(exec: &mut Executor, hand: &mut Hand, secs: f64) -> Vec<ExecEvent> {
    let mut events = Vec::new();
    while hand.t < secs && *exec.status() == Status::Running {
        let step = exec.step(&hand.obs());
        events.extend(exec.drain_events());
        hand.follow(&step.setpoint);
    }
    events
}

fn started(events: &[ExecEvent], id: &str) -> Option<f64> {
    events.iter().find_map(|e| match e {
        ExecEvent::NodeStarted {
            node, time_secs, ..
        } if node == id => Some(*time_secs),
        _ => None,
    })
}

#[test]
fn the_funnel_approaches_the_next_plane_at_the_approach_speed_and_makes_contact() {
    let start = Vector3::new(0.5, 0.0, 0.3);
    let point = |t: f64, z: f64| vertical_point(&start, t, z, 1.0);
    let g = free_space_then_plane(vec![point(0.0, 0.3), point(1.0, 0.29)]);
    let mut exec = Executor::new(g, ExecutorConfig::default());
    let mut hand = Hand::over_floor(start, 0.22);
    let events = run(&mut exec, &mut hand, 20.0);
    let funnel = events
        .iter()
        .find_map(|e| match e {
            ExecEvent::FunnelStarted { time_secs, .. } => Some(*time_secs),
            _ => None,
        })
        .expect("the funnel started");
    let contact = started(&events, "p2").expect("contact was made: the plane started");
    let v = hand.max_descent(funnel, contact);
    assert!(v > 0.015, "the funnel moved down at {v:.4} m/s");
    assert!(
        v <= ExecutorConfig::default().approach_speed_m_s + 1e-9,
        "the funnel moved at {v:.4} m/s, faster than the approach speed"
    );
}

#[test]
fn a_free_space_replay_that_ends_in_a_contact_stops_short_and_the_funnel_makes_it() {
    // The demonstration's segment ends where it met the floor (z = 0.22), moving at 4 cm/s:
    // replayed to its end, the hand would meet the floor at the twist limit's 3 cm/s. It stops
    // `contact_standoff_m` short; the funnel covers the rest at the approach speed.
    let start = Vector3::new(0.5, 0.0, 0.3);
    let point = |t: f64, z: f64| vertical_point(&start, t, z, 1.0);
    let trajectory: Vec<TrajectoryPoint> = (0..=20)
        .map(|k| point(k as f64 * 0.1, 0.3 - 0.004 * k as f64))
        .collect();
    let g = free_space_then_plane(trajectory);
    let c = ExecutorConfig::default();
    let floor_z = 0.22;
    let mut exec = Executor::new(g, c);
    let mut hand = Hand::over_floor(start, floor_z);
    let events = run(&mut exec, &mut hand, 20.0);
    let funnel = events
        .iter()
        .find_map(|e| match e {
            ExecEvent::FunnelStarted { time_secs, .. } => Some(*time_secs),
            _ => None,
        })
        .expect("the funnel started");
    let contact = started(&events, "p2").expect("contact was made: the plane started");
    let at_funnel = hand
        .path
        .iter()
        .find(|(t, _)| *t >= funnel)
        .map(|(_, p)| p.z)
        .expect("on the path");
    assert!(
        at_funnel - floor_z > 0.8 * c.contact_standoff_m,
        "the replay went on to {:.1} mm above the floor",
        (at_funnel - floor_z) * 1e3
    );
    let last_mm = hand
        .path
        .iter()
        .find(|(_, p)| p.z < floor_z + 0.004)
        .map(|(t, _)| *t)
        .expect("reached the floor");
    let v = hand.max_descent(last_mm, contact);
    assert!(
        v <= c.approach_speed_m_s + 1e-9,
        "met the floor at {v:.4} m/s, faster than the approach speed"
    );
    // With no stand-off the replay itself meets the floor, at its own speed.
    let mut exec = Executor::new(
        exec.graph().clone(),
        ExecutorConfig {
            contact_standoff_m: 0.0,
            ..c
        },
    );
    let mut hand = Hand::over_floor(start, floor_z);
    let events = run(&mut exec, &mut hand, 20.0);
    let contact = started(&events, "p2").expect("contact was made");
    let last_mm = hand
        .path
        .iter()
        .find(|(_, p)| p.z < floor_z + 0.004)
        .map(|(t, _)| *t)
        .expect("reached the floor");
    assert!(hand.max_descent(last_mm, contact) > c.approach_speed_m_s + 0.005);
}

#[test]
fn the_held_force_follows_a_constraint_that_gives_way_at_the_approach_speed() {
    // A translation along x, breaking contact into a translation down: while the break is
    // pending, a force is held along -z; the floor gives way at once (the hand is free), so
    // the hand descends, but no faster than the approach speed (Table I's twist limit,
    // which the point hand obeys, would let it go at 3 cm/s).
    let g = graph(vec![
        node(
            "p1",
            PrimitiveKind::Translation,
            PrimitiveParams::Translation {
                direction: [1.0, 0.0, 0.0],
                residual_m: 0.0,
            },
            TransitionEvent::BreakingContact,
        ),
        node(
            "p2",
            PrimitiveKind::Translation,
            PrimitiveParams::Translation {
                direction: [0.0, 0.0, -1.0],
                residual_m: 0.0,
            },
            TransitionEvent::Done,
        ),
    ]);
    let config = ExecutorConfig::default();
    let mut exec = Executor::new(g, config);
    let mut hand = Hand::over_floor(Vector3::new(0.5, 0.0, 0.3), f64::NEG_INFINITY);
    let events = run(&mut exec, &mut hand, 6.0);
    let broke = started(&events, "p2").unwrap_or(hand.t);
    let v = hand.max_descent(0.0, broke);
    assert!(v > 0.01, "the held force moved the hand down at {v:.4} m/s");
    assert!(
        v <= config.approach_speed_m_s + 1e-9,
        "the hand fell at {v:.4} m/s under the held force"
    );
    let v_next = hand.max_descent(broke, hand.t);
    assert!(
        v_next <= config.translation.speed_m_s + 1e-9,
        "the next translation moved at {v_next:.4} m/s"
    );
}

#[test]
fn a_policy_that_lets_go_at_the_end_opens_the_gripper_then_backs_off_along_the_tool() {
    let start = Vector3::new(0.5, 0.0, 0.3);
    let point = |t: f64, z: f64| vertical_point(&start, t, z, 0.3);
    let mut g = graph(vec![node(
        "p1",
        PrimitiveKind::FreeSpace,
        PrimitiveParams::FreeSpace {
            waypoints: [0, 2],
            trajectory: vec![point(0.0, 0.3), point(1.0, 0.29)],
            visual_reference: None,
        },
        TransitionEvent::Done,
    )]);
    let run_it = |g: PolicyGraph| {
        let mut exec = Executor::new(g, ExecutorConfig::default());
        let mut hand = Hand::over_floor(start, f64::NEG_INFINITY);
        let mut gripper = Vec::new();
        let mut events = Vec::new();
        while hand.t < 20.0 && *exec.status() == Status::Running {
            let step = exec.step(&hand.obs());
            gripper.push(step.setpoint.gripper_g);
            events.extend(exec.drain_events());
            hand.follow(&step.setpoint);
        }
        (events, hand.p, gripper)
    };
    // Without it, the hand stays where the last node ended.
    let (events, held, _) = run_it(g.clone());
    assert!(
        !events
            .iter()
            .any(|e| matches!(e, ExecEvent::Released { .. }))
    );
    assert!((held.z - 0.29).abs() < 1e-3, "ended at z {:.4}", held.z);
    g.release_at_end = true;
    let (events, end, gripper) = run_it(g);
    let released = events
        .iter()
        .position(|e| matches!(e, ExecEvent::Released { .. }))
        .expect("it let go");
    let finished = events
        .iter()
        .position(|e| matches!(e, ExecEvent::Finished { .. }))
        .expect("then finished");
    assert!(released < finished, "{events:?}");
    assert_eq!(gripper.last().copied().flatten(), Some(1.0));
    // Backed off along the tool's −z (the base's −z for this hand's orientation).
    let back = ExecutorConfig::default().release_retreat_m;
    assert!(
        (0.29 - end.z - back).abs() < 0.003,
        "backed off {:.4} m, not {back} m",
        0.29 - end.z
    );
}

/// The first commanded goal of a lone rotation node fitted with `axis` through `point`, from a
/// hand at `start` turned 180° about x (tool z down, as in the puzzle).
fn first_turn_goal(
    about_tool_axis: bool,
    axis: [f64; 3],
    point: [f64; 3],
) -> (Isometry3<f64>, Isometry3<f64>) {
    let start = Isometry3::from_parts(
        Translation3::new(0.45, 0.0, 0.1),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, -1.7),
    );
    let demo_start = TrajectoryPoint::new(0.0, &start, 0.2);
    let g = graph(vec![node(
        "p1",
        PrimitiveKind::Rotation,
        PrimitiveParams::Rotation {
            axis,
            point_m: point,
            angle_rad: 1.5,
            residual_m: 0.0,
            hand_start: Some(demo_start),
            about_tool_axis,
        },
        TransitionEvent::BreakingContact,
    )]);
    let mut exec = Executor::new(g, ExecutorConfig::default());
    let obs = |t: f64| Observation {
        time_secs: t,
        base_from_ee: start,
        wrench_ee: [0.0; 6],
        wrench_base: [0.0; 6],
        gripper_g: 0.2,
    };
    // The first sample's goal: the belief's mean, turned one step (a turn about the tool's
    // axis first waits for the hand to be still, which it is at once here).
    exec.step(&obs(0.0));
    let goal = exec.step(&obs(0.05)).setpoint.base_from_goal;
    (start, goal)
}

#[test]
fn a_turn_about_the_tool_axis_turns_in_place_whatever_the_fit_says() {
    // A fit 8° from the tool's z and 1.5 cm from the TCP, as a leaning demonstrator gives.
    let tilted = UnitQuaternion::from_scaled_axis(Vector3::x() * 8f64.to_radians()) * Vector3::z();
    let point = [0.465, 0.0, 0.1];
    let (start, goal) = first_turn_goal(true, tilted.into(), point);
    let moved = (goal.translation.vector - start.translation.vector).norm();
    let turn = goal.rotation * start.rotation.inverse();
    let (axis, angle) = turn.axis_angle().expect("it turns");
    let tool_z = start.rotation * Vector3::z();
    assert!(angle > 0.05, "turned only {angle:.3} rad");
    assert!(moved < 1e-6, "the TCP was moved {:.2} mm", moved * 1e3);
    assert!(
        axis.dot(&tool_z).abs() > 1.0 - 1e-9,
        "about {axis:?}, not the tool's z"
    );
    // The same node without the flag orbits the fitted point (the hand is carried with it).
    let (_, orbit) = first_turn_goal(false, tilted.into(), point);
    assert!((orbit.translation.vector - start.translation.vector).norm() > 5e-4);
}

#[test]
fn a_turn_about_a_fitted_axis_is_stiff_only_about_it() {
    // The first step's compliance: a fitted vertical axis 6.5 cm from the hand (a portafilter's
    // basket beside the hand on its handle) keeps Table I's stiffness about the axis — the
    // tool's z, the hand pointing down — and 5 % across it; a turn about the tool's own axis
    // keeps all of it.
    let stiffness = |about_tool_axis: bool| {
        let start = Isometry3::from_parts(
            Translation3::new(0.45, 0.0, 0.1),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        let g = graph(vec![node(
            "p1",
            PrimitiveKind::Rotation,
            PrimitiveParams::Rotation {
                axis: [0.0, 0.0, 1.0],
                point_m: [0.515, 0.0, 0.1],
                angle_rad: 0.8,
                residual_m: 0.0,
                hand_start: Some(TrajectoryPoint::new(0.0, &start, 0.2)),
                about_tool_axis,
            },
            TransitionEvent::Done,
        )]);
        let mut exec = Executor::new(g, ExecutorConfig::default());
        let obs = |t: f64| Observation {
            time_secs: t,
            base_from_ee: start,
            wrench_ee: [0.0; 6],
            wrench_base: [0.0; 6],
            gripper_g: 0.2,
        };
        exec.step(&obs(0.0));
        exec.step(&obs(0.05)).setpoint.compliance.stiffness
    };
    let full = ExecutorConfig::default().rotation.compliance.stiffness;
    let fitted = stiffness(false);
    assert!((fitted[5] - full[5]).abs() < 1e-6 * full[5], "{fitted:?}");
    for k in [3, 4] {
        assert!(
            (fitted[k] - 0.05 * full[k]).abs() < 1e-6 * full[k],
            "about the hand's axis {k}: {fitted:?}"
        );
    }
    assert_eq!(fitted[..3], full[..3], "translation untouched");
    assert_eq!(stiffness(true), full);
}

/// What the technician shows from where a run stopped: the hand's path from there by `by` over
/// `secs`, pressing on the floor with `force_z` N.
fn correction(
    from: Vector3<f64>,
    by: Vector3<f64>,
    secs: f64,
    force_z: f64,
) -> crate::Demonstration {
    let n = (secs / 0.01) as usize + 1;
    let waypoints = (0..n)
        .map(|k| {
            let p = from + by * (k as f64 / (n - 1) as f64);
            crate::Waypoint {
                time_secs: k as f64 * 0.01,
                base_from_ee: Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::identity(),
                ),
                wrench_ee: [0.0, 0.0, -force_z, 0.0, 0.0, 0.0],
                wrench_base: [0.0, 0.0, force_z, 0.0, 0.0, 0.0],
                gripper_g: 1.0,
                q: [0.0; 7],
                dq: [0.0; 7],
            }
        })
        .collect();
    crate::Demonstration {
        waypoints,
        events: Vec::new(),
    }
}

/// Runs `g` from `start` in `world` until it ends: the events, the status, where the hand is.
fn run_in(
    g: &PolicyGraph,
    start: Vector3<f64>,
    world: World,
) -> (Vec<ExecEvent>, Status, Vector3<f64>) {
    let mut exec = Executor::new(g.clone(), ExecutorConfig::default());
    let mut hand = Hand {
        p: start,
        t: 0.0,
        floor_z: start.z,
        force_z: 0.0,
        path: Vec::new(),
        world,
    };
    let events = run(&mut exec, &mut hand, 200.0);
    (events, exec.status().clone(), hand.p)
}

fn fold(g: &PolicyGraph, status: &Status, recovery: &crate::Demonstration) -> PolicyGraph {
    let Status::NeedsCorrection(r) = status else {
        panic!("the run did not ask for a correction: {status:?}");
    };
    crate::correction::fold_correction(
        g,
        &r.node,
        r,
        recovery,
        None,
        (None, None),
        &crate::correction::CorrectionConfig::default(),
    )
    .expect("the correction is folded in")
    .graph
}

#[test]
fn a_plane_that_finds_no_hole_asks_and_its_correction_slides_there_next_time() {
    // On the floor, pressing; the hole is 5 cm away, beyond the 3 cm spiral.
    let start = Vector3::new(0.5, 0.0, 0.2);
    let world = World {
        hole_xy: Some([0.55, 0.0]),
        hole_r_m: 0.004,
        ..World::default()
    };
    let g = graph(vec![
        node(
            "p1",
            PrimitiveKind::Plane,
            PrimitiveParams::Plane {
                normal: [0.0, 0.0, 1.0],
                residual_m: 0.0,
                trajectory: Vec::new(),
                visual_reference: None,
            },
            TransitionEvent::BreakingContact,
        ),
        node(
            "p2",
            PrimitiveKind::FreeSpace,
            PrimitiveParams::FreeSpace {
                waypoints: [0, 1],
                trajectory: vec![vertical_point(
                    &Vector3::new(0.55, 0.0, 0.0),
                    0.0,
                    0.185,
                    1.0,
                )],
                visual_reference: None,
            },
            TransitionEvent::Done,
        ),
    ]);
    let (_, status, at) = run_in(&g, start, world);
    let Status::NeedsCorrection(r) = &status else {
        panic!("{status:?}")
    };
    assert_eq!(r.observed, Observed::Event(TransitionEvent::NoContact));
    // The technician slides the part from where it stopped to the hole.
    let to_hole = Vector3::new(0.55, 0.0, at.z) - at;
    let corrected = fold(&g, &status, &correction(at, to_hole, 3.0, 5.0));
    let (events, status, end) = run_in(&corrected, start, world);
    assert_eq!(status, Status::Finished, "{events:?}");
    assert!(
        started(&events, "p1c1").is_some(),
        "the new plane ran: {events:?}"
    );
    assert!(
        end.z < start.z - 0.01 && (end.xy() - Vector3::new(0.55, 0.0, 0.0).xy()).norm() < 0.004,
        "the hand went down the hole: {end:?}"
    );
}

#[test]
fn a_blocked_translation_asks_and_its_correction_replays_a_recovery_then_tracks_again() {
    // Sliding along +x on the floor, a wall in the way (y < 2 cm); the floor ends at 0.6 m,
    // where the held force takes the hand down (breaking contact, as expected).
    let start = Vector3::new(0.5, 0.0, 0.2);
    let world = World {
        floor_end_x: Some(0.6),
        wall: Some((0.55, 0.02)),
        ..World::default()
    };
    let g = graph(vec![
        node(
            "p1",
            PrimitiveKind::Translation,
            PrimitiveParams::Translation {
                direction: [1.0, 0.0, 0.0],
                residual_m: 0.0,
            },
            TransitionEvent::BreakingContact,
        ),
        node(
            "p2",
            PrimitiveKind::Translation,
            PrimitiveParams::Translation {
                direction: [0.0, 0.0, -1.0],
                residual_m: 0.0,
            },
            TransitionEvent::Done,
        ),
    ]);
    let (events, status, at) = run_in(&g, start, world);
    let Status::NeedsCorrection(r) = &status else {
        panic!("{status:?} {events:?}")
    };
    assert_eq!(r.observed, Observed::Event(TransitionEvent::MakingContact));
    assert!((at.x - 0.55).abs() < 1e-6, "stopped at the wall: {at:?}");
    // The recovery: back off 1 cm and slide 4 cm to the side, pressing on the floor.
    let mut recovery = correction(at, Vector3::new(-0.01, 0.04, 0.0), 3.0, 5.0);
    for w in recovery.waypoints.iter_mut() {
        w.wrench_base[2] = 5.0;
    }
    let corrected = fold(&g, &status, &recovery);
    let n = corrected.node("p1c1").expect("a new translation");
    assert_eq!(n.recovery.len(), 301);
    let (events, status, end) = run_in(&corrected, start, world);
    assert_eq!(status, Status::Finished, "{events:?}");
    let recovered = events
        .iter()
        .position(|e| matches!(e, ExecEvent::Recovered { node, .. } if node == "p1c1"))
        .expect("the recovery was replayed");
    let p2 = events
        .iter()
        .position(|e| matches!(e, ExecEvent::NodeStarted { node, .. } if node == "p2"))
        .expect("p2 ran");
    assert!(recovered < p2);
    assert!(
        end.x > 0.6 && end.y > 0.02 && end.z < start.z - 0.02,
        "past the wall and down beyond the floor's end: {end:?}"
    );
}

/// A plane whose phase the demonstration ended by letting go (a part slid into its hole, then
/// released): on the floor, pressing, it slides to the hole on the demonstrated path; when the
/// part drops in (breaking-contact) the gripper opens, and the node ends with the gripper
/// opening its edge expects; blocked on the way instead, it asks for a correction.
#[test]
fn a_contact_phase_that_ended_in_a_release_opens_the_gripper_once_its_contact_breaks() {
    let start = Vector3::new(0.5, 0.0, 0.2);
    let path: Vec<_> = (0..=40)
        .map(|k| TrajectoryPoint {
            time_secs: k as f64 * 0.1,
            position_m: [0.5 + 0.001 * k as f64, 0.0, 0.2],
            quaternion_xyzw: [0.0, 0.0, 0.0, 1.0],
            gripper_g: 0.0,
            force_n: [0.0, 0.0, 5.0],
        })
        .collect();
    let g = graph(vec![
        node(
            "p1",
            PrimitiveKind::Plane,
            PrimitiveParams::Plane {
                normal: [0.0, 0.0, 1.0],
                residual_m: 0.0,
                trajectory: path,
                visual_reference: None,
            },
            TransitionEvent::GripperOpen,
        ),
        node(
            "p2",
            PrimitiveKind::FreeSpace,
            PrimitiveParams::FreeSpace {
                waypoints: [0, 1],
                trajectory: vec![vertical_point(
                    &Vector3::new(0.535, 0.0, 0.0),
                    0.0,
                    0.17,
                    1.0,
                )],
                visual_reference: None,
            },
            TransitionEvent::Done,
        ),
    ]);
    let hole = World {
        hole_xy: Some([0.535, 0.0]),
        hole_r_m: 0.004,
        ..World::default()
    };
    let mut exec = Executor::new(g.clone(), ExecutorConfig::default());
    let mut hand = Hand {
        world: hole,
        ..Hand::over_floor(start, start.z)
    };
    let mut opened_at = None;
    let mut events = Vec::new();
    while hand.t < 120.0 && *exec.status() == Status::Running {
        let step = exec.step(&hand.obs());
        events.extend(exec.drain_events());
        if opened_at.is_none() && step.setpoint.gripper_g == Some(1.0) {
            opened_at = Some((hand.t, hand.p));
        }
        hand.follow(&step.setpoint);
    }
    assert_eq!(*exec.status(), Status::Finished, "{events:?}");
    let ended = events.iter().find_map(|e| match e {
        ExecEvent::NodeEnded { node, event, .. } if node == "p1" => Some(*event),
        _ => None,
    });
    assert_eq!(ended, Some(TransitionEvent::GripperOpen), "{events:?}");
    // The gripper opened only once the part was down the hole.
    let (_, at) = opened_at.expect("the gripper was opened");
    assert!(
        at.z < start.z - 0.007,
        "opened at {at:?}, not down the hole"
    );
    // No hole on the way: blocked at a wall, it asks instead of letting go.
    let wall = World {
        wall: Some((0.52, 0.1)),
        ..World::default()
    };
    let (events, status, _) = run_in(&g, start, wall);
    let Status::NeedsCorrection(r) = &status else {
        panic!("{status:?} {events:?}")
    };
    assert_eq!(r.node, "p1");
    assert_ne!(r.observed, Observed::Event(TransitionEvent::GripperOpen));
}

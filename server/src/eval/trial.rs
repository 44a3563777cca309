//! One trial (`studio run`, and each of `studio eval`'s): a policy run with its method on a
//! task variant, the start pose and the fixtures perturbed per seed as the task file declares,
//! judged by the task's success stages on simulator ground truth — read only here, after the
//! run.

use std::time::Instant;

use lfd::executor::{CorrectionRequest, ExecEvent, Executor, ExecutorConfig, Status};
use lfd::policy::{PolicyGraph, PrimitiveParams, TransitionEvent};
use robot_bridge::{ForceRecord, Robot, StopReason};
use serde::{Deserialize, Serialize};

use super::method::Method;
use crate::drive::{ForceSample, StepperSource};
use crate::recording::RecorderOptions;
use crate::session::Session;
use crate::tasks::{Sensor, Task, perturb_fixtures, perturbed_task_cell, shift_fixtures};

/// The longest a trial may run, simulated s.
pub const MAX_TRIAL_SECS: f64 = 150.0;

/// Whether a policy can run on `task`: taught on it (when it says) and every node's kind one
/// the executor runs with the parameters it needs.
pub fn check_policy_for_task(policy: &PolicyGraph, task: &Task) -> anyhow::Result<()> {
    policy.validate()?;
    if let Some(t) = &policy.task
        && *t != task.file.name
    {
        anyhow::bail!(
            "policy: task: the policy was taught on '{t}', not on '{}'",
            task.file.name
        );
    }
    for (i, n) in policy.nodes.iter().enumerate() {
        if let PrimitiveParams::FreeSpace { trajectory, .. } = &n.params
            && trajectory.is_empty()
        {
            anyhow::bail!(
                "policy: nodes[{i}].params.trajectory: a free-space primitive needs its demonstrated trajectory"
            );
        }
    }
    Ok(())
}

/// One stage of the success predicate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageResult {
    pub stage: String,
    pub reached: bool,
    /// The ground-truth value it was judged on (m or rad), for the report.
    pub value: Option<f64>,
}

impl StageResult {
    /// Every success stage of `variant`, judged on `cell`'s ground truth (read only by the
    /// success check, after a run has ended).
    pub fn judge_all(variant: &crate::tasks::Variant, cell: &robot_bridge::SimCell) -> Vec<Self> {
        variant
            .success
            .iter()
            .map(|s| StageResult {
                stage: s.stage.clone(),
                reached: s.holds(cell),
                value: s.value(cell),
            })
            .collect()
    }
}

/// What one trial did (read back from a shard's JSON Lines by `studio eval merge`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrialOutcome {
    pub variant: String,
    pub seed: u64,
    pub method: Method,
    pub stages: Vec<StageResult>,
    /// Every stage reached.
    pub success: bool,
    /// Why it failed, in words (None on success).
    pub failure: Option<String>,
    pub correction: Option<CorrectionRequest>,
    /// What the executor reported, in order.
    pub events: Vec<ExecEvent>,
    /// The nodes run, in order, with the event each ended with.
    pub nodes: Vec<(String, Option<TransitionEvent>)>,
    pub sim_secs: f64,
    pub wall_secs: f64,
    pub force: ForceRecord,
    /// The node that was running when the largest force ratio was measured (and whether in
    /// its funnel).
    pub force_node: Option<String>,
    /// The filtered force at every poll, when `TrialOptions::trace` asked for it (not in the
    /// JSON: 100 samples a second).
    #[serde(skip)]
    pub trace: Vec<ForceSample>,
    /// The robot's control mode when the trial ended (a safe hold, or stopped).
    pub final_mode: robot_bridge::ControlMode,
    /// Which draw of the start perturbation was used (0 unless earlier ones were out of reach).
    pub start_draw: u64,
    /// How far the visual alignment's transform was from the fixtures' true displacement since
    /// the demonstration, at the (first) fixture body (judged from the simulator's ground
    /// truth, as success is), mm and °; None when the policy did not align or the truth is not
    /// known (a correction retook a reference).
    pub alignment_error: Option<[f64; 2]>,
}

/// Trial options.
#[derive(Debug, Clone)]
pub struct TrialOptions {
    /// Perturb the fixtures as the task file declares.
    pub perturb_fixtures: bool,
    /// The longest the trial may run, simulated s.
    pub max_secs: f64,
    /// Record the trial (every tick and cell event) to this MCAP file.
    pub record: Option<std::path::PathBuf>,
    /// Move the fixtures by this `[dx, dy, dyaw]` (m, m, rad) instead of the seeded
    /// perturbation (an out-of-distribution trial).
    pub fixture_shift: Option<[f64; 3]>,
    /// Approach expected contacts at this speed instead of the default 2 cm/s, m/s.
    pub approach_speed_m_s: Option<f64>,
    /// Keep the filtered force of every poll in the outcome (for a plot).
    pub trace: bool,
    /// The F/T sensor the trial reads with (its episode drawn from the trial's seed).
    pub sensor: Sensor,
    /// Light the wrist camera's frames with the extra light too (the appendix's change).
    pub extra_light: bool,
    /// Align on the features vision-based augmentation kept (false: on all of them).
    pub vision_augmentation: bool,
    /// Free-space nodes with reference features align by them (false: they replay unaligned).
    pub free_space_alignment: bool,
    /// Plane nodes with reference features servo after their replay.
    pub plane_servo: bool,
    /// Plane nodes search by a spiral once their replay (and servo) is done (false: they end
    /// there, with no-contact when no event came).
    pub plane_spiral: bool,
    /// Plane nodes stop sliding where the surface gives way (false: they slide on, and only
    /// breaking-contact stops them).
    pub plane_hold: bool,
    /// Start every rotation node about a fitted axis from a wrong model: its axis tilted by
    /// this many degrees and moved this far (m) across itself, each the way drawn from the
    /// trial's seed (the paper's Fig. 10: 20° and 10 cm).
    pub rotation_model_error: Option<[f64; 2]>,
    /// Rotation nodes turn about the model they start with, never updating it (the fixed-axis
    /// comparison of Fig. 10).
    pub fixed_axis: bool,
}

impl Default for TrialOptions {
    fn default() -> Self {
        TrialOptions {
            perturb_fixtures: true,
            max_secs: MAX_TRIAL_SECS,
            record: None,
            fixture_shift: None,
            approach_speed_m_s: None,
            trace: false,
            sensor: Sensor::default(),
            extra_light: false,
            vision_augmentation: true,
            free_space_alignment: true,
            plane_servo: true,
            plane_spiral: true,
            plane_hold: true,
            rotation_model_error: None,
            fixed_axis: false,
        }
    }
}

/// `policy` with every rotation node about a fitted axis (not the grasped part's own axis,
/// which the executor takes from the hand) started from a model `tilt_deg` and `offset_m`
/// off: the axis turned by `tilt_deg` towards a direction across it, and its point moved
/// `offset_m` across the axis, both directions drawn from `seed`. Errors when the policy has
/// no such node.
pub fn with_rotation_model_error(
    policy: &PolicyGraph,
    [tilt_deg, offset_m]: [f64; 2],
    seed: u64,
) -> anyhow::Result<PolicyGraph> {
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x0f1a_0010);
    let mut g = policy.clone();
    let mut changed = 0;
    for node in &mut g.nodes {
        if let PrimitiveParams::Rotation {
            axis,
            point_m,
            about_tool_axis: false,
            ..
        } = &mut node.params
        {
            let u = Vector3::from(*axis).normalize();
            let e1 = u
                .cross(&Vector3::x())
                .try_normalize(1e-6)
                .unwrap_or_else(|| u.cross(&Vector3::y()).normalize());
            let e2 = u.cross(&e1);
            let across = |a: f64| e1 * a.cos() + e2 * a.sin();
            let (tilt, shift) = (
                across(rng.random_range(0.0..std::f64::consts::TAU)),
                across(rng.random_range(0.0..std::f64::consts::TAU)),
            );
            let t = tilt_deg.to_radians();
            *axis = (u * t.cos() + tilt * t.sin()).into();
            *point_m = (Vector3::from(*point_m) + shift * offset_m).into();
            changed += 1;
        }
    }
    if changed == 0 {
        anyhow::bail!(
            "the rotation model error needs a rotation node about a fitted axis; the policy for '{}' has none",
            policy.task.as_deref().unwrap_or("?")
        );
    }
    Ok(g)
}

/// The cell of a trial before it runs: `variant` staged at the start pose perturbed by `seed`,
/// the fixtures moved as `opts` says. Returns the cell, the start draw used and how the
/// fixtures were moved.
pub fn stage_trial(
    task: &Task,
    variant: &str,
    seed: u64,
    opts: &TrialOptions,
) -> anyhow::Result<(robot_bridge::SimCell, u64, nalgebra::Isometry3<f64>)> {
    let v = task.variant(variant)?;
    let (mut cell, start_draw) = perturbed_task_cell(task, v, seed, opts.sensor)?;
    let fixtures_moved = if let Some([dx, dy, dyaw]) = opts.fixture_shift {
        shift_fixtures(task, &mut cell, dx, dy, dyaw)?
    } else if opts.perturb_fixtures {
        perturb_fixtures(task, &mut cell, seed)?
    } else {
        nalgebra::Isometry3::identity()
    };
    Ok((cell, start_draw, fixtures_moved))
}

/// Runs one trial of `policy` with `method` on `variant`, perturbed by `seed`.
pub fn run_trial(
    task: &Task,
    variant: &str,
    policy: &PolicyGraph,
    method: Method,
    seed: u64,
    opts: TrialOptions,
) -> anyhow::Result<TrialOutcome> {
    Ok(run_trial_keeping_cell(task, variant, policy, method, seed, opts)?.0)
}

/// [`run_trial`], and the cell as the trial left it (holding where a correction was asked
/// for: the failed state a technician corrects from).
pub fn run_trial_keeping_cell(
    task: &Task,
    variant: &str,
    policy: &PolicyGraph,
    method: Method,
    seed: u64,
    opts: TrialOptions,
) -> anyhow::Result<(TrialOutcome, robot_bridge::SimCell)> {
    let wall = Instant::now();
    let v = task.variant(variant)?;
    let (mut cell, start_draw, fixtures_moved) = stage_trial(task, variant, seed, &opts)?;
    let aligns = !crate::vision::reference_sizes(policy).is_empty();
    let perturbed = match opts.rotation_model_error {
        Some(e) => Some(with_rotation_model_error(policy, e, seed)?),
        None => None,
    };
    let policy = perturbed.as_ref().unwrap_or(policy);
    let mut config = ExecutorConfig::for_profile(cell.profile(), seed);
    config.rotation.adapt = !opts.fixed_axis;
    if let Some(v) = opts.approach_speed_m_s {
        config = config.with_approach_speed(v);
    }
    if method == Method::Replay {
        // The raw demonstration: its own timing, its own frame.
        config.free_space.gated = false;
        config.free_space.align = false;
    }
    config.node_timeout_secs = config.node_timeout_secs.min(opts.max_secs);
    if !opts.plane_spiral {
        config.plane.spiral_radius_m = 0.0;
    }
    config.plane.hold_on_giving_way = opts.plane_hold;
    // Free-space nodes that carry reference features align by the wrist camera.
    let executor = if !aligns || !config.free_space.align {
        Executor::new(policy.clone(), config)
    } else {
        cell.set_extra_light(opts.extra_light);
        let cam = crate::vision::WristCamera::of(&mut cell)?;
        let min_score = if opts.vision_augmentation {
            crate::vision::MIN_SCORE
        } else {
            0.0
        };
        if !opts.plane_servo {
            config.plane.servo_looks = 0;
        }
        let make = cam.aligners(min_score);
        let make: lfd::executor::AlignerFactory = if opts.free_space_alignment {
            make
        } else {
            Box::new(move |node| match node.params {
                PrimitiveParams::FreeSpace { .. } => Box::new(lfd::primitives::IdentityAligner),
                _ => make(node),
            })
        };
        Executor::with_aligners(policy.clone(), config, make)
    };
    let mut source = StepperSource::new(executor, opts.max_secs);
    if opts.trace {
        source = source.with_trace();
    }
    let t0 = cell.state().time_secs;
    let mut session = Session::headless(cell);
    if let Some(path) = &opts.record {
        session.start_recording(
            path,
            RecorderOptions::with_metadata([
                ("kind", "execution".to_string()),
                ("task", task.file.name.clone()),
                ("variant", v.name.clone()),
                ("seed", seed.to_string()),
                ("method", method.name().to_string()),
            ]),
        )?;
    }
    session.run(Some(&mut source), (opts.max_secs * 1000.0) as u64 + 1000)?;
    if opts.record.is_some() {
        // The executor's events (nodes started and ended, funnels, correction requests), in
        // the recording's log beside the cell's own.
        for (t, e) in &source.executor_events {
            let text = serde_json::to_string(e).unwrap_or_default();
            session.write_log(*t, "executor", text)?;
        }
        session.stop_recording()?;
    }
    let cell = session.cell();
    let stages = StageResult::judge_all(v, cell);
    let correction = match source.stepper.status() {
        Status::NeedsCorrection(r) => Some((**r).clone()),
        _ => None,
    };
    let failure = judge(
        method,
        &stages,
        correction.as_ref(),
        cell.state().stop,
        source.problem.as_deref(),
    );
    let success = failure.is_none();
    let force = source.force.record();
    let found = source.stepper.scene_from_demo();
    let alignment_error = if aligns && found != nalgebra::Isometry3::identity() {
        alignment_error(task, v, policy, cell, &fixtures_moved, &found)
    } else {
        None
    };
    let (nodes, force_node) = nodes_run(&source.executor_events, force.at_secs);
    let outcome = TrialOutcome {
        variant: v.name.clone(),
        seed,
        method,
        stages,
        success,
        failure,
        correction,
        nodes,
        events: source
            .executor_events
            .iter()
            .map(|(_, e)| e.clone())
            .collect(),
        sim_secs: cell.state().time_secs - t0,
        wall_secs: wall.elapsed().as_secs_f64(),
        force,
        force_node,
        trace: source.trace.take().unwrap_or_default(),
        final_mode: cell.state().mode,
        start_draw,
        alignment_error,
    };
    Ok((outcome, session.into_cell()))
}

/// How far `found` (the transform the alignment found from the demonstration's scene to this
/// one) is from the truth, judged at the task's (first) fixture body from the simulator's
/// ground truth: where `found` puts the fixture as it stood in the demonstration against where
/// it is, mm, and the angle between the two rotations, °. The demonstration's fixture stood
/// where its variant (the policy's `taught_from`, else the task's demonstration variant)
/// puts it, unmoved; for `variant` itself that is where the trial's fixture move
/// (`fixtures_moved`) started from. None without a fixture, or when a correction retook a
/// node's reference in a scene whose fixture pose is not known here.
fn alignment_error(
    task: &Task,
    variant: &crate::tasks::Variant,
    policy: &PolicyGraph,
    cell: &robot_bridge::SimCell,
    fixtures_moved: &nalgebra::Isometry3<f64>,
    found: &nalgebra::Isometry3<f64>,
) -> Option<[f64; 2]> {
    let body = &task.file.initial.fixture_offset.as_ref()?.bodies[0];
    if policy.nodes.iter().any(|n| n.corrected_by.is_some()) {
        return None;
    }
    let now = cell.ground_truth_body_pose(body)?;
    let demo_variant = policy
        .taught_from
        .as_ref()
        .and_then(|t| t.variant.as_deref())
        .unwrap_or(task.file.demo.variant.as_str());
    let demo = if demo_variant == variant.name {
        fixtures_moved.inverse() * now
    } else {
        // The scene loaded, nothing staged: a fixture stands where its scene puts it.
        let dv = task.variant(demo_variant).ok()?;
        robot_bridge::SimCell::new(robot_bridge::CellConfig::new(task.scene(dv)))
            .ok()?
            .ground_truth_body_pose(body)?
    };
    let truth = now * demo.inverse();
    let at = nalgebra::Point3::from(demo.translation.vector);
    Some([
        (found * at - truth * at).norm() * 1e3,
        found.rotation.angle_to(&truth.rotation).to_degrees(),
    ])
}

/// The nodes run, in order, with the event each ended with; and the node (or its funnel) that
/// was running at robot time `at_secs`.
fn nodes_run(
    events: &[(f64, ExecEvent)],
    at_secs: f64,
) -> (Vec<(String, Option<TransitionEvent>)>, Option<String>) {
    let mut at = None;
    let mut nodes: Vec<(String, Option<TransitionEvent>)> = Vec::new();
    for (t, e) in events {
        if *t <= at_secs {
            match e {
                ExecEvent::NodeStarted { node, .. } => at = Some(node.clone()),
                ExecEvent::FunnelStarted { node, .. } => at = Some(format!("{node} funnel")),
                _ => {}
            }
        }
        match e {
            ExecEvent::NodeStarted { node, .. } => nodes.push((node.clone(), None)),
            ExecEvent::NodeEnded { node, event, .. } => {
                if let Some(last) = nodes.iter_mut().rev().find(|(n, _)| n == node) {
                    last.1 = Some(*event);
                }
            }
            _ => {}
        }
    }
    (nodes, at)
}

/// Judges a trial: `None` when it succeeded — every stage reached, no correction asked for, no
/// supervisor stop — else why it failed, in words: the correction it asked for, the stop it
/// ended in, what stopped it early, or the first stage it did not reach. A trial that asked for
/// a correction or was stopped failed, wherever the part ended up.
pub fn judge(
    method: Method,
    stages: &[StageResult],
    correction: Option<&CorrectionRequest>,
    stop: Option<StopReason>,
    problem: Option<&str>,
) -> Option<String> {
    if stages.iter().all(|s| s.reached) && correction.is_none() && stop.is_none() {
        return None;
    }
    Some(match (correction, method) {
        (Some(r), Method::Ec) => format!(
            "{} expected {:?}, observed {}",
            r.node, r.expected, r.observed
        ),
        // A baseline has no EC logic to correct: say what its replay did.
        (Some(r), _) => format!("the {} replay ended with {}", method.name(), r.observed),
        (None, _) => match (stop, problem) {
            (Some(s), _) => format!("the robot stopped: {s}"),
            (None, Some(p)) => p.to_string(),
            (None, None) => {
                let missing = stages
                    .iter()
                    .find(|s| !s.reached)
                    .map(|s| s.stage.clone())
                    .unwrap_or_default();
                format!("the policy ended without reaching '{missing}'")
            }
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lfd::executor::Observed;
    use lfd::policy::PrimitiveKind;

    fn stages(reached: bool) -> Vec<StageResult> {
        ["inserted", "completed"]
            .iter()
            .map(|s| StageResult {
                stage: s.to_string(),
                reached,
                value: Some(0.0),
            })
            .collect()
    }

    fn request() -> CorrectionRequest {
        CorrectionRequest {
            node: "p7".into(),
            kind: PrimitiveKind::Translation,
            expected: TransitionEvent::Done,
            observed: Observed::Timeout,
            time_secs: 40.0,
            position_m: [0.45, 0.0, 0.05],
            quaternion_xyzw: [1.0, 0.0, 0.0, 0.0],
            wrench_base: [0.0; 6],
            gripper_g: 0.25,
            message: "translation primitive 'p7' expected Done but observed a timeout".into(),
            scene_from_demo: nalgebra::Isometry3::identity(),
        }
    }

    #[test]
    fn every_stage_reached_without_a_request_or_a_stop_succeeds() {
        assert_eq!(judge(Method::Ec, &stages(true), None, None, None), None);
    }

    #[test]
    fn a_trial_that_asked_for_a_correction_fails_even_with_every_stage_reached() {
        let r = request();
        let f = judge(Method::Ec, &stages(true), Some(&r), None, None);
        assert_eq!(f.as_deref(), Some("p7 expected Done, observed a timeout"));
    }

    #[test]
    fn a_supervisor_stop_fails_even_with_every_stage_reached() {
        let stop = StopReason::WrenchOverLimit {
            axis: 2,
            value: 44.0,
            limit: 40.0,
        };
        let f = judge(Method::Ec, &stages(true), None, Some(stop), None);
        assert_eq!(
            f.as_deref(),
            Some("the robot stopped: wrench z = 44.0 over the hard limit 40.0")
        );
    }

    #[test]
    fn a_missed_stage_is_named() {
        let mut s = stages(true);
        s[1].reached = false;
        let f = judge(Method::TrajectoryTransfer, &s, None, None, None);
        assert_eq!(
            f.as_deref(),
            Some("the policy ended without reaching 'completed'")
        );
    }
}

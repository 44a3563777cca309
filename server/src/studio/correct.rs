//! Corrections on the live cell (paper Sec. V-E). When an execution stopped with a correction
//! request, the technician guides the arm from the failed state — where the robot holds —
//! while the cell records, and finishes (or a task's scripted correction plays the part, for
//! tests and automation). The recording is listed (kind `correction`) and the request marked
//! `recorded` with it; a second recording replaces the first as the request's. Accepting it
//! folds it into the policy ([`accept`]): a new version of the policy the execution ran, with
//! its parent, the request and the recording, and the request `accepted`.
//!
//! The recording must start at the failed state: the robot holding within
//! [`AT_FAILED_STATE_M`] / [`AT_FAILED_STATE_DEG`] of where the execution stopped. Unlike a
//! demonstration, nothing is re-staged. Accepting is refused (409) for a request that is not
//! `recorded`, for a node that did not fail, and when the version the execution ran has been
//! superseded (a newer version of the policy exists: run that one); a recording that does not
//! answer the request (empty, away from the failed state, without the contact the EC needs)
//! is refused (422). A refusal changes nothing: the policy's versions stay as they were.

use std::sync::Arc;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use serde::{Deserialize, Serialize};

use super::guide::{GuideHandle, Guiding, Recorded, guiding_source};
use super::{Studio, StudioError, close_recording};
use crate::drive::Demonstrator;
use crate::recording::RecorderOptions;
use crate::session::{JobEnd, JobInfo, JobProgress, JobSpec, Tracked};
use crate::store::{CorrectionRow, NewPolicyVersion, PolicyVersion, RecordingKind};

/// How far the TCP may be from where the execution stopped, m.
pub const AT_FAILED_STATE_M: f64 = 0.01;
/// How far it may be turned from it, °.
pub const AT_FAILED_STATE_DEG: f64 = 5.0;
/// The longest a correction records, s.
pub const MAX_CORRECTION_SECS: f64 = 300.0;

/// Where a correction request says the robot stopped.
fn failed_pose(request: &serde_json::Value) -> Option<(Vector3<f64>, UnitQuaternion<f64>)> {
    let p: [f64; 3] = serde_json::from_value(request["position_m"].clone()).ok()?;
    let q: [f64; 4] = serde_json::from_value(request["quaternion_xyzw"].clone()).ok()?;
    Some((
        Vector3::from(p),
        UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2])),
    ))
}

/// How a correction is recorded.
#[derive(Debug, Clone, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CorrectionRecordingRequest {
    /// A scripted correction of the loaded task's file to play instead of guiding (the
    /// technician stood in for by a program); the recording ends with it.
    pub script: Option<String>,
}

/// Accepting a recorded correction.
#[derive(Debug, Clone, Default, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AcceptRequest {
    /// The node the correction is for; default: the one that failed. Another is refused (409).
    pub node: Option<String>,
    /// Who accepts it (the new version's author); default `technician`.
    pub author: Option<String>,
}

/// What accepting a correction made.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Accepted {
    /// The new policy version.
    pub policy: PolicyVersion,
    /// The request, now `accepted`.
    pub correction: CorrectionRow,
    /// `replace` (a free-space node's trajectory and reference) or `recovery` (a new node).
    #[schema(value_type = String)]
    pub kind: lfd::policy::CorrectionKind,
    /// The node replaced or added.
    pub node: String,
    /// The transitions added, as `{from, to, on}`.
    #[schema(value_type = Vec<Object>)]
    pub edges_added: Vec<lfd::policy::Edge>,
    /// What changed, in words.
    pub summary: String,
    /// The reference image taken for the corrected node, in words.
    pub vision: String,
}

pub(super) fn start(
    studio: &Studio,
    id: i64,
    req: &CorrectionRecordingRequest,
) -> Result<JobInfo, StudioError> {
    let c = studio.data.catalogue();
    let row = c.correction_request(id)?;
    if row.status != "open" && row.status != "recorded" {
        return Err(StudioError::Conflict(format!(
            "correction request {id} is {}{}",
            row.status,
            row.recording
                .as_deref()
                .map(|r| format!(" (recording '{r}')"))
                .unwrap_or_default()
        )));
    }
    let loaded = studio.loaded().ok_or(StudioError::NoTask)?;
    let (position, rotation) = failed_pose(&row.request)
        .ok_or_else(|| StudioError::Internal(format!("correction request {id} has no pose")))?;
    let state = studio
        .session
        .latest()
        .ok_or_else(|| StudioError::Internal("the cell has reported nothing yet".into()))?
        .state;
    if state.mode == robot_bridge::ControlMode::Stopped {
        return Err(StudioError::Conflict(
            "the robot is stopped: recover it (POST /api/v1/cell/recover) first".into(),
        ));
    }
    let off_m = (state.base_from_ee.translation.vector - position).norm();
    let off_deg = state.base_from_ee.rotation.angle_to(&rotation).to_degrees();
    if off_m > AT_FAILED_STATE_M || off_deg > AT_FAILED_STATE_DEG {
        return Err(StudioError::Conflict(format!(
            "the robot is no longer where execution {} stopped ({:.1} cm and {off_deg:.1}° \
             from it; at most {} cm and {AT_FAILED_STATE_DEG}°): run the execution again to \
             get back to the failed state",
            row.execution_id,
            off_m * 100.0,
            AT_FAILED_STATE_M * 100.0
        )));
    }
    // The first free name: a cancelled attempt keeps its recording.
    let name = (1..)
        .map(|k| match k {
            1 => format!("correction-{id}"),
            k => format!("correction-{id}-{k}"),
        })
        .find(|n| c.recording(n).is_err())
        .expect("a free name");
    let variant = loaded.task.variant(&loaded.variant)?.clone();
    let scene = loaded.task.scene(&variant).display().to_string();
    let options = RecorderOptions::with_metadata([
        ("kind", "correction".to_string()),
        ("task", loaded.task.file.name.clone()),
        ("variant", variant.name.clone()),
        ("correction_request", id.to_string()),
        ("execution", row.execution_id.to_string()),
        ("node", row.node.clone()),
        ("scene", scene.clone()),
    ]);
    // The program of a scripted correction, its fixture moves resolved where the scene is
    // now (the person sees it).
    let script = match &req.script {
        None => None,
        Some(name) => {
            let steps = loaded.task.correction(name)?.steps.clone();
            let task = loaded.task.clone();
            let tcp = state.base_from_ee.translation.vector;
            let steps = studio
                .session
                .with_cell(|cell| {
                    crate::tasks::resolve_fixture_moves(&steps, tcp, |b| {
                        cell.ground_truth_body_pose(b)
                    })
                })?
                .map_err(|e| {
                    StudioError::Internal(format!(
                        "{}: corrections '{name}': {e}",
                        task.dir.join("task.toml").display()
                    ))
                })?;
            Some(steps)
        }
    };
    let data = Arc::clone(&studio.data);
    let recording = name.clone();
    let on_end = Box::new(move |end: JobEnd, ctx: &crate::session::JobContext| {
        let rec = close_recording(ctx, &data)?;
        let (timed_out, problem) = match end.source.downcast::<Tracked<Guiding>>() {
            Ok(g) => (g.timed_out, None),
            Err(other) => match other.downcast::<Tracked<Demonstrator>>() {
                Ok(d) => (d.timed_out, d.inner.problem.clone()),
                Err(_) => (false, None),
            },
        };
        if end.why != robot_bridge::Retirement::Finished || timed_out || problem.is_some() {
            let why = if timed_out {
                format!("the correction ran past {MAX_CORRECTION_SECS} s unfinished")
            } else if let Some(p) = problem {
                format!("the scripted correction did not finish: {p}")
            } else {
                "the correction was stopped before it was finished".to_string()
            };
            return Err(crate::session::JobFailure::with_result(
                format!("{why}; request {id} stays open (recorded as '{name}')"),
                serde_json::json!({ "recording": rec }),
            ));
        }
        let correction = data
            .catalogue()
            .mark_correction_recorded(id, &name)
            .map_err(|e| format!("marking the request recorded: {e}"))?;
        Ok(serde_json::json!({ "correction": correction, "recording": rec }))
    });
    // The technician's hand (guiding, with its handle kept for the guide requests) or the
    // scripted one.
    let (source, progress, parts): (Box<dyn robot_bridge::LiveSource>, _, _) = match script {
        Some(steps) => {
            let demo = Demonstrator::new(steps, loaded.hand_stiffness_n_per_m, 0.0, id as u64);
            let progress = Arc::new(JobProgress::default());
            let source = Tracked::new(
                demo,
                Arc::clone(&progress),
                Demonstrator::progress,
                MAX_CORRECTION_SECS,
            );
            (Box::new(source), progress, None)
        }
        None => {
            let (source, progress, parts) = guiding_source(studio, None, MAX_CORRECTION_SECS);
            (Box::new(source), progress, Some(parts))
        }
    };
    let mut guiding = parts.is_some().then(|| studio.lock_guiding());
    let info = studio.start_recorded_job(
        &recording,
        RecordingKind::Correction,
        &scene,
        options,
        JobSpec {
            kind: "correction_recording",
            source,
            progress,
            on_end,
        },
    )?;
    if let (Some(guiding), Some(parts)) = (guiding.as_mut(), parts) {
        **guiding = Some(parts.into_handle(info.id, Some(Recorded::Correction(id))));
    }
    Ok(info)
}

/// Folds request `id`'s recorded correction into the policy its execution ran (see the
/// module's doc). The reference image is taken in a headless cell staged as the execution's
/// scene; the live cell is not touched.
pub(super) fn accept(
    studio: &Studio,
    id: i64,
    req: &AcceptRequest,
) -> Result<Accepted, StudioError> {
    let c = studio.data.catalogue();
    let row = c.correction_request(id)?;
    match row.status.as_str() {
        "recorded" => {}
        "open" => {
            return Err(StudioError::Conflict(format!(
                "correction request {id} has no correction recorded yet: record one (POST \
                 /api/v1/corrections/{id}/recording) first"
            )));
        }
        other => {
            return Err(StudioError::Conflict(format!(
                "correction request {id} is {other}{}",
                row.policy_id
                    .map(|p| format!(" (policy version {p})"))
                    .unwrap_or_default()
            )));
        }
    }
    let execution = c.execution(row.execution_id)?;
    let (version, graph) = studio.policy_graph(execution.policy_id)?;
    if let Some(newest) = c
        .policy_versions(Some(&version.name))?
        .into_iter()
        .max_by_key(|v| v.version)
        .filter(|v| v.version > version.version)
    {
        return Err(StudioError::Conflict(format!(
            "policy '{}' v{}, which execution {} ran, is superseded by v{} (id {}): run the \
             newest version and correct its failure; the policy is unchanged",
            version.name, version.version, execution.id, newest.version, newest.id
        )));
    }
    let request: lfd::executor::CorrectionRequest = serde_json::from_value(row.request.clone())
        .map_err(|e| StudioError::Internal(format!("correction request {id}: {e}")))?;
    let node = req.node.clone().unwrap_or_else(|| row.node.clone());
    let rec_name = row
        .recording
        .clone()
        .ok_or_else(|| StudioError::Internal(format!("correction request {id}: no recording")))?;
    let rec = c.recording(&rec_name)?;
    let readout = crate::recording::read_recording(&studio.data.root().join(&rec.file))?;
    let task = crate::tasks::find_task(studio.tasks_dir(), &execution.task)?;
    let shift: Option<[f64; 3]> =
        serde_json::from_value(execution.setup["fixture_shift"].clone()).unwrap_or(None);
    // The cell is staged only for a correction that passed its checks.
    let corrected = crate::teach::correct_in_scene(
        || crate::teach::failed_scene(&task, &execution.variant, execution.seed, shift),
        &graph,
        &node,
        &request,
        &readout.demonstration,
        (Some(rec_name.clone()), Some(id)),
    )
    .map_err(|e| match e {
        crate::teach::CorrectError::Refused(r) => StudioError::Correction(r),
        crate::teach::CorrectError::Cell(e) => StudioError::Internal(format!("{e:#}")),
    })?;
    let f = &corrected.folded;
    let author = req.author.clone().unwrap_or_else(|| "technician".into());
    let (policy, correction) = studio.data.accept_correction(
        id,
        NewPolicyVersion {
            name: &version.name,
            parent_id: Some(version.id),
            reason: &format!(
                "correction {id} of {} (execution {}, recording '{rec_name}'): {}",
                row.node, execution.id, f.summary
            ),
            author: &author,
            policy: &f.graph,
        },
    )?;
    tracing::info!(request = id, policy = policy.id, "{}", f.summary);
    Ok(Accepted {
        policy,
        correction,
        kind: f.kind,
        node: f.node.clone(),
        edges_added: f.edges_added.clone(),
        summary: f.summary.clone(),
        vision: corrected.vision,
    })
}

pub(super) fn finish(studio: &Studio, id: i64) -> Result<JobInfo, StudioError> {
    studio.data.catalogue().correction_request(id)?;
    GuideHandle::finish_recording(&mut studio.lock_guiding(), studio, Recorded::Correction(id))
        .ok_or_else(|| {
            StudioError::Conflict(format!("no correction for request {id} is recording"))
        })
}

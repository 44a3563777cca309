//! Recording a correction: when an execution stopped with a correction request, the
//! technician guides the arm from the failed state — where the robot holds — while the cell
//! records, and finishes. The recording is listed (kind `correction`) and the request marked
//! `recorded` with it; folding it into the policy is the next step (issue "Corrections").
//!
//! The recording must start at the failed state: the robot holding within
//! [`AT_FAILED_STATE_M`] / [`AT_FAILED_STATE_DEG`] of where the execution stopped. Unlike a
//! demonstration, nothing is re-staged.

use std::sync::Arc;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::guide::{GuideHandle, Guiding, Recorded, guiding_source};
use super::{Studio, StudioError, close_recording};
use crate::recording::RecorderOptions;
use crate::session::{JobEnd, JobInfo, JobSpec, Tracked};
use crate::store::RecordingKind;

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

pub(super) fn start(studio: &Studio, id: i64) -> Result<JobInfo, StudioError> {
    let c = studio.data.catalogue();
    let row = c.correction_request(id)?;
    if row.status != "open" {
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
    let (source, progress, parts) = guiding_source(studio, None, MAX_CORRECTION_SECS);
    let data = Arc::clone(&studio.data);
    let recording = name.clone();
    let on_end = Box::new(move |end: JobEnd, ctx: &crate::session::JobContext| {
        let rec = close_recording(ctx, &data)?;
        let timed_out = end
            .source
            .downcast::<Tracked<Guiding>>()
            .is_ok_and(|g| g.timed_out);
        if end.why != robot_bridge::Retirement::Finished || timed_out {
            let why = if timed_out {
                format!("the correction ran past {MAX_CORRECTION_SECS} s unfinished")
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
    let mut guiding = studio.lock_guiding();
    let info = studio.start_recorded_job(
        &recording,
        RecordingKind::Correction,
        &scene,
        options,
        JobSpec {
            kind: "correction_recording",
            source: Box::new(source),
            progress,
            on_end,
        },
    )?;
    *guiding = Some(parts.into_handle(info.id, Some(Recorded::Correction(id))));
    Ok(info)
}

pub(super) fn finish(studio: &Studio, id: i64) -> Result<JobInfo, StudioError> {
    studio.data.catalogue().correction_request(id)?;
    GuideHandle::finish_recording(&mut studio.lock_guiding(), studio, Recorded::Correction(id))
        .ok_or_else(|| {
            StudioError::Conflict(format!("no correction for request {id} is recording"))
        })
}

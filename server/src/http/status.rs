//! `/api/v1/status`: pose, wrench, gripper, mode, the loop's deadline accounting and the
//! recording in progress.

use axum::Json;
use axum::extract::State;
use serde::Serialize;

use super::state::AppState;
use crate::session::LoopStatus;

/// The live cell, as `/api/v1/status` reports it.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct Status {
    pub scene: String,
    pub time_secs: f64,
    /// `hold`, `track`, `guided` or `stopped`.
    #[schema(value_type = Option<String>)]
    pub mode: Option<robot_bridge::ControlMode>,
    /// Why the robot is stopped (a tagged object).
    #[schema(value_type = Option<Object>)]
    pub stop: Option<robot_bridge::StopReason>,
    pub stop_text: Option<String>,
    /// TCP position, base frame, m.
    pub ee_position_m: [f64; 3],
    /// TCP orientation as a quaternion [x y z w].
    pub ee_orientation_xyzw: [f64; 4],
    pub wrench_ee: [f64; 6],
    #[schema(value_type = Option<Object>)]
    pub gripper: Option<robot_bridge::GripperReading>,
    pub q: [f64; 7],
    #[serde(rename = "loop")]
    #[schema(value_type = Object)]
    pub loop_status: LoopStatus,
    pub recording: Option<String>,
    /// The task variant loaded in the cell.
    pub task: Option<crate::studio::LoadedInfo>,
    /// The robot job running (or finishing), if any.
    pub job: Option<crate::session::JobInfo>,
}

/// The live cell now.
#[utoipa::path(get, path = "/api/v1/status", tag = "cell",
    responses((status = 200, body = Status)))]
pub(super) async fn status(State(s): State<AppState>) -> Json<Status> {
    let latest = s.cell.latest();
    let st = latest.map(|x| x.state);
    let (p, q) = st
        .map(|x| {
            let t = x.base_from_ee.translation.vector;
            let r = x.base_from_ee.rotation.quaternion();
            ([t.x, t.y, t.z], [r.i, r.j, r.k, r.w])
        })
        .unwrap_or(([0.0; 3], [0.0, 0.0, 0.0, 1.0]));
    Json(Status {
        scene: s.cell.scene().display().to_string(),
        time_secs: st.map_or(0.0, |x| x.time_secs),
        mode: st.map(|x| x.mode),
        stop: st.and_then(|x| x.stop),
        stop_text: st.and_then(|x| x.stop).map(|r| r.to_string()),
        ee_position_m: p,
        ee_orientation_xyzw: q,
        wrench_ee: st.map_or([0.0; 6], |x| x.wrench_ee),
        gripper: st.map(|x| x.gripper),
        q: st.map_or([0.0; 7], |x| x.q),
        loop_status: s.cell.loop_status(),
        recording: s.cell.recording_path().map(|p| p.display().to_string()),
        task: s.studio.loaded().map(|l| l.info()),
        job: s
            .cell
            .jobs()
            .into_iter()
            .rev()
            .find(|j| !j.state.is_final()),
    })
}

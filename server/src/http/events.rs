//! `/api/events`: the cell's recent events (stops, mode changes, gripper commands), with ids
//! so a client asks only for what it has not seen, and each in words.

use axum::Json;
use axum::extract::{Query, State};
use serde::{Deserialize, Serialize};

use super::error::ApiError;
use super::state::AppState;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EventsQuery {
    #[serde(default)]
    since: u64,
}

#[derive(Debug, Serialize)]
pub(super) struct EventOut {
    id: u64,
    #[serde(flatten)]
    event: robot_bridge::CellEvent,
    /// The event in words, for people.
    text: String,
}

pub(super) async fn events(
    State(s): State<AppState>,
    q: Result<Query<EventsQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<Vec<EventOut>>, ApiError> {
    let Query(q) = q.map_err(|e| ApiError::BadRequest(format!("events: {}", e.body_text())))?;
    Ok(Json(
        s.cell
            .events_since(q.since)
            .into_iter()
            .map(|(id, event)| EventOut {
                id,
                text: event.kind.to_string(),
                event,
            })
            .collect(),
    ))
}

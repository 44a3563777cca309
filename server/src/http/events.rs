//! `/api/events`: the cell's recent events (stops, mode changes, gripper commands), with ids
//! so a client asks only for what it has not seen, and each in words.

use axum::Json;
use axum::extract::{Query, State};
use serde::{Deserialize, Serialize};

use super::error::{ApiError, ErrorBody};
use super::state::AppState;

#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
pub(super) struct EventsQuery {
    /// Only events with this id or later.
    #[serde(default)]
    since: u64,
}

#[derive(Debug, Serialize, utoipa::ToSchema)]
pub(super) struct EventOut {
    id: u64,
    /// `time_secs` (robot time) and `kind` (tagged by `event`: `stopped`, `recovered`, …).
    #[serde(flatten)]
    #[schema(value_type = Object)]
    event: robot_bridge::CellEvent,
    /// The event in words, for people.
    text: String,
}

/// The cell's recent events, oldest first, with ids (stops and recoveries are never dropped).
#[utoipa::path(get, path = "/api/v1/events", tag = "cell", params(EventsQuery),
    responses((status = 200, body = [EventOut]), (status = 400, body = ErrorBody)))]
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

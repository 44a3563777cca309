//! `/api/events`: the cell's recent events (stops, mode changes, gripper commands), with ids
//! so a client asks only for what it has not seen, and each in words.

use axum::Json;
use axum::extract::{Query, State};
use serde::{Deserialize, Serialize};

use super::state::AppState;

#[derive(Debug, Deserialize)]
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
    Query(q): Query<EventsQuery>,
) -> Json<Vec<EventOut>> {
    Json(
        s.cell
            .events_since(q.since)
            .into_iter()
            .map(|(id, event)| EventOut {
                id,
                text: event.kind.to_string(),
                event,
            })
            .collect(),
    )
}

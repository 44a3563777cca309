//! The one error type at the HTTP boundary: a status and a message a technician can act on.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

/// What every error answers: `{"error": message}`, the message naming what is wrong.
#[derive(Debug, serde::Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    pub error: String,
}

/// An error answered over HTTP as `{"error": message}`.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The request is malformed or asks for something invalid.
    #[error("{0}")]
    BadRequest(String),
    /// Another client holds control of the robot.
    #[error("{0}")]
    Forbidden(String),
    /// The thing asked for does not exist.
    #[error("{0}")]
    NotFound(String),
    /// The request conflicts with the current state (a recording already running…).
    #[error("{0}")]
    Conflict(String),
    /// The request is well formed but cannot be carried out (a segment edit that overlaps).
    #[error("{0}")]
    Unprocessable(String),
    /// The body is larger than the server reads.
    #[error("{0}")]
    TooLarge(String),
    /// The cell or the disk failed.
    #[error("{0}")]
    Internal(String),
}

impl From<crate::store::StoreError> for ApiError {
    fn from(e: crate::store::StoreError) -> Self {
        use crate::store::StoreError as S;
        match e {
            S::Exists { .. } | S::InUse(_) | S::Conflict(_) => ApiError::Conflict(e.to_string()),
            S::NotFound { .. } => ApiError::NotFound(e.to_string()),
            S::Invalid(_) => ApiError::BadRequest(e.to_string()),
            S::Io { .. } | S::Sqlite { .. } | S::NotAFolder(_) => ApiError::Internal(e.to_string()),
        }
    }
}

impl ApiError {
    /// A body that could not be read: too large (413) or unreadable (400).
    pub fn from_body(what: &str, e: &axum::extract::rejection::BytesRejection) -> Self {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::TooLarge(format!(
                "{what}: the body is larger than {} bytes",
                super::access::BODY_LIMIT_BYTES
            ))
        } else {
            ApiError::BadRequest(format!("{what}: {}", e.body_text()))
        }
    }
}

/// Reads a JSON body as `T`; a malformed one is a 400 that names the field by its path
/// (`command: g: invalid type: string "x", expected f64 at line 1 column 25`) and an oversize
/// one a 413.
pub fn parse_json<T: serde::de::DeserializeOwned>(
    what: &str,
    body: Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>,
) -> Result<T, ApiError> {
    let bytes = body.map_err(|e| ApiError::from_body(what, &e))?;
    let de = &mut serde_json::Deserializer::from_slice(&bytes);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if path.is_empty() || path == "." {
            ApiError::BadRequest(format!("{what}: {inner}"))
        } else {
            ApiError::BadRequest(format!("{what}: {path}: {inner}"))
        }
    })
}

impl From<robot_bridge::Error> for ApiError {
    fn from(e: robot_bridge::Error) -> Self {
        match e {
            robot_bridge::Error::InvalidCommand { .. }
            | robot_bridge::Error::InvalidParameter { .. }
            | robot_bridge::Error::Params(_) => ApiError::BadRequest(e.to_string()),
            robot_bridge::Error::QueueFull | robot_bridge::Error::LoopStopped => {
                ApiError::Internal(e.to_string())
            }
            other => ApiError::Internal(other.to_string()),
        }
    }
}

impl From<crate::recording::RecordingError> for ApiError {
    fn from(e: crate::recording::RecordingError) -> Self {
        use crate::recording::RecordingError as R;
        match e {
            R::Exists { .. } | R::AlreadyRunning { .. } => ApiError::Conflict(e.to_string()),
            other => ApiError::Internal(other.to_string()),
        }
    }
}

impl From<crate::session::JobError> for ApiError {
    fn from(e: crate::session::JobError) -> Self {
        use crate::session::JobError as J;
        match e {
            J::Busy(_) | J::NotRunning(_) => ApiError::Conflict(e.to_string()),
            J::NoSuchJob(_) => ApiError::NotFound(e.to_string()),
            J::LoopStopped => ApiError::Internal(e.to_string()),
        }
    }
}

impl From<crate::studio::StudioError> for ApiError {
    fn from(e: crate::studio::StudioError) -> Self {
        use crate::studio::StudioError as S;
        match e {
            S::Invalid(m) => ApiError::BadRequest(m),
            S::NoTask => ApiError::Conflict(e.to_string()),
            S::Conflict(m) => ApiError::Conflict(m),
            S::Edit(e) => ApiError::Unprocessable(e.to_string()),
            S::Correction(c) if c.is_conflict() => ApiError::Conflict(c.to_string()),
            S::Correction(c) => ApiError::Unprocessable(c.to_string()),
            S::Job(j) => j.into(),
            S::Store(s) => s.into(),
            S::Recording(r) => r.into(),
            S::Task(t) => match &t {
                crate::tasks::TaskError::NoSuchTask { .. } => ApiError::NotFound(t.to_string()),
                crate::tasks::TaskError::Field { field, .. }
                    if field == "variants" || field == "corrections" =>
                {
                    ApiError::NotFound(t.to_string())
                }
                // The request was fine; the task's files are not.
                _ => ApiError::Internal(t.to_string()),
            },
            S::Internal(m) => ApiError::Internal(m),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = match &self {
            ApiError::BadRequest(_) => StatusCode::BAD_REQUEST,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::Forbidden(_) => StatusCode::FORBIDDEN,
            ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::TooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::Unprocessable(_) => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        };
        if status.is_server_error() {
            tracing::error!("{self}");
        }
        (
            status,
            Json(serde_json::json!({ "error": self.to_string() })),
        )
            .into_response()
    }
}

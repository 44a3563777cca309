//! The live studio over HTTP: tasks, loading a variant into the cell, demonstrations run as
//! jobs, the jobs themselves.

use axum::Json;
use axum::extract::{Path, State};
use serde::Serialize;

use super::error::{ApiError, ErrorBody, parse_json};
use super::state::AppState;
use crate::session::JobInfo;
use crate::store::DemonstrationRow;
use crate::studio::{DemonstrationRequest, LoadRequest, LoadedInfo};

type Body = Result<axum::body::Bytes, axum::extract::rejection::BytesRejection>;

/// A task as `/api/v1/tasks` lists it.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub(super) struct TaskOut {
    name: String,
    description: String,
    profile: String,
    demo_variant: String,
    variants: Vec<VariantOut>,
}

#[derive(Debug, Serialize, utoipa::ToSchema)]
pub(super) struct VariantOut {
    name: String,
    description: String,
}

/// The tasks that load, and for each folder that does not, its loader's error.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub(super) struct TasksOut {
    tasks: Vec<TaskOut>,
    errors: Vec<String>,
}

#[utoipa::path(get, path = "/api/v1/tasks", tag = "tasks",
    responses((status = 200, body = TasksOut)))]
pub(super) async fn tasks(State(s): State<AppState>) -> Json<TasksOut> {
    let mut out = TasksOut {
        tasks: Vec::new(),
        errors: Vec::new(),
    };
    for t in s.studio.tasks() {
        match t {
            Ok(t) => out.tasks.push(TaskOut {
                name: t.file.name.clone(),
                description: t.file.description.clone(),
                profile: t.file.profile.clone(),
                demo_variant: t.file.demo.variant.clone(),
                variants: t
                    .file
                    .variants
                    .iter()
                    .map(|v| VariantOut {
                        name: v.name.clone(),
                        description: v.description.clone(),
                    })
                    .collect(),
            }),
            Err(e) => out.errors.push(e.to_string()),
        }
    }
    Json(out)
}

/// Work that stages a cell runs off the async runtime's threads.
async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| ApiError::Internal(format!("the request's work failed: {e}")))?
}

/// Loads a task variant into the live cell: its episode staged (409 while a job runs).
#[utoipa::path(post, path = "/api/v1/cell/load", tag = "cell", request_body = LoadRequest,
    responses((status = 200, body = LoadedInfo), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody), (status = 409, body = ErrorBody)))]
pub(super) async fn load(
    State(s): State<AppState>,
    body: Body,
) -> Result<Json<LoadedInfo>, ApiError> {
    let req: LoadRequest = parse_json("load", body)?;
    let studio = s.studio.clone();
    Ok(Json(blocking(move || Ok(studio.load(&req)?)).await?))
}

/// Stages the loaded task's start again (the part back in the hand).
#[utoipa::path(post, path = "/api/v1/cell/reset", tag = "cell",
    responses((status = 200, body = LoadedInfo), (status = 409, body = ErrorBody)))]
pub(super) async fn reset(State(s): State<AppState>) -> Result<Json<LoadedInfo>, ApiError> {
    let studio = s.studio.clone();
    Ok(Json(blocking(move || Ok(studio.reset()?)).await?))
}

#[utoipa::path(get, path = "/api/v1/demonstrations", tag = "demonstrations",
    responses((status = 200, body = [DemonstrationRow])))]
pub(super) async fn list_demonstrations(
    State(s): State<AppState>,
) -> Result<Json<Vec<DemonstrationRow>>, ApiError> {
    Ok(Json(s.data.catalogue().demonstrations()?))
}

/// Runs the loaded task's scripted demonstration as a job (202 with the job; its result,
/// once ended, is the demonstration and its recording).
#[utoipa::path(post, path = "/api/v1/demonstrations", tag = "demonstrations",
    request_body = DemonstrationRequest,
    responses((status = 202, body = JobInfo), (status = 400, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn start_demonstration(
    State(s): State<AppState>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<JobInfo>), ApiError> {
    let req: DemonstrationRequest = parse_json("demonstration", body)?;
    let studio = s.studio.clone();
    let job = blocking(move || Ok(studio.demonstrate(&req)?)).await?;
    Ok((axum::http::StatusCode::ACCEPTED, Json(job)))
}

#[utoipa::path(get, path = "/api/v1/jobs", tag = "jobs",
    responses((status = 200, body = [JobInfo])))]
pub(super) async fn jobs(State(s): State<AppState>) -> Json<Vec<JobInfo>> {
    Json(s.cell.jobs())
}

fn job_id(raw: &str) -> Result<u64, ApiError> {
    raw.parse()
        .map_err(|_| ApiError::BadRequest(format!("job id '{raw}' is not a number")))
}

#[utoipa::path(get, path = "/api/v1/jobs/{id}", tag = "jobs",
    params(("id" = u64, Path, description = "the job's id")),
    responses((status = 200, body = JobInfo), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody)))]
pub(super) async fn job(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobInfo>, ApiError> {
    let id = job_id(&id)?;
    s.cell
        .job(id)
        .map(Json)
        .ok_or_else(|| ApiError::NotFound(format!("no job {id}")))
}

/// Stops the running job: the robot holds, the job ends `cancelled`.
#[utoipa::path(post, path = "/api/v1/jobs/{id}/cancel", tag = "jobs",
    params(("id" = u64, Path, description = "the job's id")),
    responses((status = 200, body = JobInfo), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn cancel_job(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobInfo>, ApiError> {
    Ok(Json(s.cell.cancel_job(job_id(&id)?)?))
}

//! The live studio over HTTP: tasks, loading a variant into the cell, demonstrations run as
//! jobs, the jobs themselves.

use axum::Json;
use axum::extract::{Path, State};
use serde::Serialize;

use super::error::{ApiError, ErrorBody, parse_json};
use super::state::AppState;
use crate::session::JobInfo;
use crate::store::{CorrectionRow, DemonstrationRow, ExecutionRow, PolicyVersion};
use crate::studio::{
    AcceptRequest, Accepted, AugmentRequest, CorrectionRecordingRequest, DemonstrationRequest,
    EvaluationInfo, EvaluationRequest, ExecutionRequest, GuideRequest, GuidedRequest, LoadRequest,
    LoadedInfo, PerturbRequest, Perturbed, SegmentationView,
};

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

/// Moves the loaded task's fixtures: by `fixture_shift`, or drawn from the task's fixture
/// distribution by `seed` (409 while a job runs or with nothing loaded).
#[utoipa::path(post, path = "/api/v1/cell/perturb", tag = "cell", request_body = PerturbRequest,
    responses((status = 200, body = Perturbed), (status = 400, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn perturb(
    State(s): State<AppState>,
    body: Body,
) -> Result<Json<Perturbed>, ApiError> {
    let req: PerturbRequest = parse_json("perturb", body)?;
    let studio = s.studio.clone();
    Ok(Json(blocking(move || Ok(studio.perturb(&req)?)).await?))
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

#[utoipa::path(get, path = "/api/v1/jobs/{id}", tag = "jobs",
    params(("id" = u64, Path, description = "the job's id")),
    responses((status = 200, body = JobInfo), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody)))]
pub(super) async fn job(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobInfo>, ApiError> {
    let id: u64 = id_of("job", &id)?;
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
    Ok(Json(s.cell.cancel_job(id_of("job", &id)?)?))
}

/// A path's id, or a 400 naming what it should have been.
fn id_of<T: std::str::FromStr>(what: &str, raw: &str) -> Result<T, ApiError> {
    raw.parse()
        .map_err(|_| ApiError::BadRequest(format!("{what} id '{raw}' is not a number")))
}

/// Policy version `raw`'s row and the text of its file.
async fn policy_file(s: &AppState, raw: &str) -> Result<(PolicyVersion, String), ApiError> {
    let v = s
        .data
        .catalogue()
        .policy_version(id_of("policy version", raw)?)?;
    let path = s.data.root().join(&v.file);
    let text = tokio::fs::read_to_string(&path)
        .await
        .map_err(|e| ApiError::Internal(format!("reading {}: {e}", path.display())))?;
    Ok((v, text))
}

/// Which revision to show.
#[derive(Debug, serde::Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
pub(super) struct RevisionQuery {
    /// A revision number (default: the latest).
    revision: Option<i64>,
}

/// A demonstration's segmentation, with its plot data decimated for a browser.
#[utoipa::path(get, path = "/api/v1/demonstrations/{id}/segmentation", tag = "demonstrations",
    params(("id" = i64, Path, description = "the demonstration's id"), RevisionQuery),
    responses((status = 200, body = SegmentationView), (status = 404, body = ErrorBody)))]
pub(super) async fn segmentation(
    State(s): State<AppState>,
    Path(id): Path<String>,
    q: Result<axum::extract::Query<RevisionQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<SegmentationView>, ApiError> {
    let id = id_of("demonstration", &id)?;
    let axum::extract::Query(q) =
        q.map_err(|e| ApiError::BadRequest(format!("segmentation: {}", e.body_text())))?;
    let studio = s.studio.clone();
    Ok(Json(
        blocking(move || Ok(studio.segmentation(id, q.revision)?)).await?,
    ))
}

/// A segment edit as JSON tagged by `edit`: `{"edit":"merge","first":1}`,
/// `{"edit":"move_boundary","after":0,"to_secs":3.2}`, `{"edit":"split","segment":2,"at_secs":9.1}`,
/// `{"edit":"relabel","segment":3,"label":"free_space"}`.
#[derive(utoipa::ToSchema)]
#[schema(example = json!({"edit": "merge", "first": 1}))]
#[allow(dead_code)]
pub(super) struct SegmentEditDoc {
    /// `move_boundary`, `merge`, `split`, `relabel`.
    edit: String,
}

/// Applies an edit to the latest revision: a new revision (422 when it would overlap, invert
/// or leave the demonstration; nothing is stored then).
#[utoipa::path(post, path = "/api/v1/demonstrations/{id}/segmentation/edits", tag = "demonstrations",
    params(("id" = i64, Path, description = "the demonstration's id")),
    request_body = SegmentEditDoc,
    responses((status = 200, body = SegmentationView), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub(super) async fn edit_segmentation(
    State(s): State<AppState>,
    Path(id): Path<String>,
    body: Body,
) -> Result<Json<SegmentationView>, ApiError> {
    let id = id_of("demonstration", &id)?;
    let edit: lfd::segmentation::SegmentEdit = parse_json("segment edit", body)?;
    let studio = s.studio.clone();
    Ok(Json(
        blocking(move || Ok(studio.edit_segmentation(id, &edit, "technician")?)).await?,
    ))
}

/// Undoes the latest edit: a new revision with the segments before it.
#[utoipa::path(post, path = "/api/v1/demonstrations/{id}/segmentation/undo", tag = "demonstrations",
    params(("id" = i64, Path, description = "the demonstration's id")),
    responses((status = 200, body = SegmentationView), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn undo_segmentation(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<SegmentationView>, ApiError> {
    let id = id_of("demonstration", &id)?;
    let studio = s.studio.clone();
    Ok(Json(
        blocking(move || Ok(studio.undo_segmentation(id, "technician")?)).await?,
    ))
}

/// Approves the latest revision: augmentation builds on it.
#[utoipa::path(post, path = "/api/v1/demonstrations/{id}/segmentation/approve", tag = "demonstrations",
    params(("id" = i64, Path, description = "the demonstration's id")),
    responses((status = 200, body = SegmentationView), (status = 404, body = ErrorBody)))]
pub(super) async fn approve_segmentation(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<SegmentationView>, ApiError> {
    let id = id_of("demonstration", &id)?;
    let studio = s.studio.clone();
    Ok(Json(
        blocking(move || Ok(studio.approve_segmentation(id)?)).await?,
    ))
}

/// Lets the robot augment the policy from the demonstration's approved segmentation, as a job
/// (202); its result is the new policy version.
#[utoipa::path(post, path = "/api/v1/demonstrations/{id}/augment", tag = "demonstrations",
    params(("id" = i64, Path, description = "the demonstration's id")),
    request_body = AugmentRequest,
    responses((status = 202, body = JobInfo), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn augment(
    State(s): State<AppState>,
    Path(id): Path<String>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<JobInfo>), ApiError> {
    let id = id_of("demonstration", &id)?;
    let req: AugmentRequest = parse_json("augment", body)?;
    let studio = s.studio.clone();
    let job = blocking(move || Ok(studio.augment(id, &req)?)).await?;
    Ok((axum::http::StatusCode::ACCEPTED, Json(job)))
}

#[utoipa::path(get, path = "/api/v1/policies", tag = "policies",
    responses((status = 200, body = [PolicyVersion])))]
pub(super) async fn policies(
    State(s): State<AppState>,
) -> Result<Json<Vec<PolicyVersion>>, ApiError> {
    Ok(Json(s.data.catalogue().policy_versions(None)?))
}

/// A policy version's graph (the policy JSON, `studio policy schema` describes it).
#[utoipa::path(get, path = "/api/v1/policies/{id}", tag = "policies",
    params(("id" = i64, Path, description = "the policy version's id")),
    responses((status = 200, description = "the policy graph"), (status = 404, body = ErrorBody)))]
pub(super) async fn policy(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::response::Response, ApiError> {
    use axum::response::IntoResponse;
    let (_, text) = policy_file(&s, &id).await?;
    Ok((
        [(axum::http::header::CONTENT_TYPE, "application/json")],
        text,
    )
        .into_response())
}

/// Runs a policy version on the live cell as a job (202); its result is the execution and any
/// correction request it raised.
#[utoipa::path(post, path = "/api/v1/executions", tag = "executions",
    request_body = ExecutionRequest,
    responses((status = 202, body = JobInfo), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody), (status = 409, body = ErrorBody)))]
pub(super) async fn start_execution(
    State(s): State<AppState>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<JobInfo>), ApiError> {
    let req: ExecutionRequest = parse_json("execution", body)?;
    let studio = s.studio.clone();
    let job = blocking(move || Ok(studio.execute(&req)?)).await?;
    Ok((axum::http::StatusCode::ACCEPTED, Json(job)))
}

#[utoipa::path(get, path = "/api/v1/executions", tag = "executions",
    responses((status = 200, body = [ExecutionRow])))]
pub(super) async fn executions(
    State(s): State<AppState>,
) -> Result<Json<Vec<ExecutionRow>>, ApiError> {
    Ok(Json(s.data.catalogue().executions()?))
}

#[utoipa::path(get, path = "/api/v1/executions/{id}", tag = "executions",
    params(("id" = i64, Path, description = "the execution's id")),
    responses((status = 200, body = ExecutionRow), (status = 404, body = ErrorBody)))]
pub(super) async fn execution(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<ExecutionRow>, ApiError> {
    Ok(Json(
        s.data.catalogue().execution(id_of("execution", &id)?)?,
    ))
}

/// Correction requests: what an execution expected and what it observed instead.
#[utoipa::path(get, path = "/api/v1/corrections", tag = "executions",
    responses((status = 200, body = [CorrectionRow])))]
pub(super) async fn corrections(
    State(s): State<AppState>,
) -> Result<Json<Vec<CorrectionRow>>, ApiError> {
    Ok(Json(s.data.catalogue().correction_requests()?))
}

/// A policy to import: the graph (as `studio policy schema` describes it) and where it came
/// from.
#[derive(Debug, serde::Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub(super) struct ImportRequest {
    /// The policy's name (versions are numbered per name).
    name: String,
    /// The graph.
    #[schema(value_type = Object)]
    policy: serde_json::Value,
    /// Default `imported`.
    reason: Option<String>,
    /// Default `technician`.
    author: Option<String>,
    /// The version it derives from, if any.
    parent_id: Option<i64>,
}

/// The largest policy an import reads, bytes (a taught puzzle policy is about 360 KB).
pub const POLICY_UPLOAD_LIMIT_BYTES: usize = 8 * 1024 * 1024;

/// Imports a policy graph as a new version (checked as `studio policy check` does: a bad
/// field is named by its path, 400; over the upload limit, 413).
#[utoipa::path(post, path = "/api/v1/policies", tag = "policies", request_body = ImportRequest,
    responses((status = 200, body = PolicyVersion), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody), (status = 413, body = ErrorBody)))]
pub(super) async fn import_policy(
    State(s): State<AppState>,
    body: Body,
) -> Result<Json<PolicyVersion>, ApiError> {
    let req: ImportRequest = parse_json("policy import", body)?;
    let graph = lfd::policy::PolicyGraph::from_json(&req.policy.to_string())
        .map_err(|e| ApiError::BadRequest(format!("policy import: policy: {e}")))?;
    let data = s.data.clone();
    let version = blocking(move || {
        Ok(data.add_policy_version(crate::store::NewPolicyVersion {
            name: &req.name,
            parent_id: req.parent_id,
            reason: req.reason.as_deref().unwrap_or("imported"),
            author: req.author.as_deref().unwrap_or("technician"),
            policy: &graph,
        })?)
    })
    .await?;
    Ok(Json(version))
}

/// A policy version's graph as a file to save.
#[utoipa::path(get, path = "/api/v1/policies/{id}/export", tag = "policies",
    params(("id" = i64, Path, description = "the policy version's id")),
    responses((status = 200, description = "the policy graph, as an attachment"),
        (status = 404, body = ErrorBody)))]
pub(super) async fn export_policy(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::response::Response, ApiError> {
    use axum::response::IntoResponse;
    let (v, text) = policy_file(&s, &id).await?;
    Ok((
        [
            (
                axum::http::header::CONTENT_TYPE,
                "application/json".to_string(),
            ),
            (
                axum::http::header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{}-v{}.json\"", v.name, v.version),
            ),
        ],
        text,
    )
        .into_response())
}

/// How two policy versions differ: nodes by id (added, removed, and for each kept node the
/// fields that changed), edges added and removed.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub(super) struct PolicyDiff {
    from: i64,
    to: i64,
    nodes_added: Vec<String>,
    nodes_removed: Vec<String>,
    /// Node id → the names of its fields that differ.
    #[schema(value_type = Object)]
    nodes_changed: std::collections::BTreeMap<String, Vec<String>>,
    /// Edges as `from -on-> to`.
    edges_added: Vec<String>,
    edges_removed: Vec<String>,
    /// Whether the start node changed.
    start_changed: bool,
}

async fn policy_json(s: &AppState, raw: &str) -> Result<(i64, serde_json::Value), ApiError> {
    let (v, text) = policy_file(s, raw).await?;
    let json =
        serde_json::from_str(&text).map_err(|e| ApiError::Internal(format!("{}: {e}", v.file)))?;
    Ok((v.id, json))
}

fn diff(a: &serde_json::Value, b: &serde_json::Value, from: i64, to: i64) -> PolicyDiff {
    use std::collections::BTreeMap;
    let nodes = |g: &serde_json::Value| -> BTreeMap<String, serde_json::Value> {
        g["nodes"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|n| Some((n["id"].as_str()?.to_string(), n.clone())))
            .collect()
    };
    let edges = |g: &serde_json::Value| -> std::collections::BTreeSet<String> {
        g["edges"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|e| {
                format!(
                    "{} -{}-> {}",
                    e["from"].as_str().unwrap_or("?"),
                    e["on"].as_str().unwrap_or("?"),
                    e["to"].as_str().unwrap_or("?")
                )
            })
            .collect()
    };
    let (na, nb) = (nodes(a), nodes(b));
    let (ea, eb) = (edges(a), edges(b));
    let mut changed = BTreeMap::new();
    for (id, x) in &na {
        if let Some(y) = nb.get(id) {
            // Every field either side has (a correction adds `corrected_by`).
            let keys: std::collections::BTreeSet<&String> = x
                .as_object()
                .into_iter()
                .chain(y.as_object())
                .flat_map(|o| o.keys())
                .collect();
            let fields: Vec<String> = keys
                .into_iter()
                .filter(|k| x.get(k.as_str()) != y.get(k.as_str()))
                .cloned()
                .collect();
            if !fields.is_empty() {
                changed.insert(id.clone(), fields);
            }
        }
    }
    PolicyDiff {
        from,
        to,
        nodes_added: nb
            .keys()
            .filter(|k| !na.contains_key(*k))
            .cloned()
            .collect(),
        nodes_removed: na
            .keys()
            .filter(|k| !nb.contains_key(*k))
            .cloned()
            .collect(),
        nodes_changed: changed,
        edges_added: eb.difference(&ea).cloned().collect(),
        edges_removed: ea.difference(&eb).cloned().collect(),
        start_changed: a["start"] != b["start"],
    }
}

/// How version `id` differs from version `other`.
#[utoipa::path(get, path = "/api/v1/policies/{id}/diff/{other}", tag = "policies",
    params(("id" = i64, Path, description = "the version diffed from"),
        ("other" = i64, Path, description = "the version diffed to")),
    responses((status = 200, body = PolicyDiff), (status = 404, body = ErrorBody)))]
pub(super) async fn diff_policies(
    State(s): State<AppState>,
    Path((id, other)): Path<(String, String)>,
) -> Result<Json<PolicyDiff>, ApiError> {
    let (from, a) = policy_json(&s, &id).await?;
    let (to, b) = policy_json(&s, &other).await?;
    Ok(Json(diff(&a, &b, from, to)))
}

/// Starts recording a demonstration given by guiding the arm (202): send the teaching hand's
/// pose as `{"type":"guide","base_from_hand":…}` commands while it records, then finish it.
#[utoipa::path(post, path = "/api/v1/demonstrations/guided", tag = "demonstrations",
    request_body = GuidedRequest,
    responses((status = 202, body = JobInfo), (status = 400, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn start_guided(
    State(s): State<AppState>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<JobInfo>), ApiError> {
    let req: GuidedRequest = parse_json("guided demonstration", body)?;
    let studio = s.studio.clone();
    let job = blocking(move || Ok(studio.start_guided(&req)?)).await?;
    Ok((axum::http::StatusCode::ACCEPTED, Json(job)))
}

/// Finishes the guided demonstration recording now: its job ends with the demonstration
/// listed (409 when none records).
#[utoipa::path(post, path = "/api/v1/demonstrations/guided/finish", tag = "demonstrations",
    responses((status = 200, body = JobInfo), (status = 409, body = ErrorBody)))]
pub(super) async fn finish_guided(State(s): State<AppState>) -> Result<Json<JobInfo>, ApiError> {
    Ok(Json(s.studio.finish_guided()?))
}

/// Moves the teaching hand by a velocity (held 0.3 s: re-send it to keep moving) or towards a
/// pose, or lets go (`stop`). With no job running it starts a `guiding` job (202); during a
/// guided demonstration or guiding it steers that job (200). 409 while another job drives the
/// robot; 400 naming the field of a velocity over the limit or a pose out of reach.
#[utoipa::path(post, path = "/api/v1/cell/guide", tag = "cell",
    request_body = GuideRequest,
    responses((status = 200, body = JobInfo), (status = 202, body = JobInfo),
        (status = 400, body = ErrorBody), (status = 409, body = ErrorBody)))]
pub(super) async fn guide(
    State(s): State<AppState>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<JobInfo>), ApiError> {
    let req: GuideRequest = parse_json("guide", body)?;
    let (job, started) = s.studio.guide(&req)?;
    let code = if started {
        axum::http::StatusCode::ACCEPTED
    } else {
        axum::http::StatusCode::OK
    };
    Ok((code, Json(job)))
}

/// Evaluations of policy versions on headless cells, oldest first (with progress while one
/// runs).
#[utoipa::path(get, path = "/api/v1/evaluations", tag = "evaluations",
    responses((status = 200, body = [EvaluationInfo])))]
pub(super) async fn evaluations(
    State(s): State<AppState>,
) -> Result<Json<Vec<EvaluationInfo>>, ApiError> {
    Ok(Json(s.studio.evaluations()?))
}

/// Starts evaluating a policy version on headless cells beside the live one (202): variants ×
/// seeds from 1000, the report stored when it ends. 409 while another evaluation runs; 400
/// naming the field of a bad plan; 404 for an unknown policy.
#[utoipa::path(post, path = "/api/v1/evaluations", tag = "evaluations",
    request_body = EvaluationRequest,
    responses((status = 202, body = EvaluationInfo), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody), (status = 409, body = ErrorBody)))]
pub(super) async fn start_evaluation(
    State(s): State<AppState>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<EvaluationInfo>), ApiError> {
    let req: EvaluationRequest = parse_json("evaluation", body)?;
    let studio = s.studio.clone();
    let info = blocking(move || Ok(studio.evaluate(&req)?)).await?;
    Ok((axum::http::StatusCode::ACCEPTED, Json(info)))
}

#[utoipa::path(get, path = "/api/v1/evaluations/{id}", tag = "evaluations",
    params(("id" = i64, Path, description = "the evaluation's id")),
    responses((status = 200, body = EvaluationInfo), (status = 400, body = ErrorBody),
        (status = 404, body = ErrorBody)))]
pub(super) async fn evaluation(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<EvaluationInfo>, ApiError> {
    Ok(Json(s.studio.evaluation(id_of("evaluation", &id)?)?))
}

/// Stops an evaluation before its next trial (the trials running finish); it ends
/// `cancelled`. 409 when it is not running.
#[utoipa::path(post, path = "/api/v1/evaluations/{id}/cancel", tag = "evaluations",
    params(("id" = i64, Path, description = "the evaluation's id")),
    responses((status = 200, body = EvaluationInfo), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn cancel_evaluation(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<EvaluationInfo>, ApiError> {
    Ok(Json(s.studio.cancel_evaluation(id_of("evaluation", &id)?)?))
}

/// Starts recording the technician's correction for an open (or recorded) request (202): a
/// guided recording from the failed state, where the robot holds — move the hand with `POST
/// /api/v1/cell/guide`, then finish — or, with `{"script": name}`, the loaded task's scripted
/// correction played from there, ending by itself. A request already recorded takes the new
/// recording. 409 when the request is accepted or dismissed, the robot is no longer at the
/// failed state (beyond 1 cm / 5°) or stopped, or a job runs; 404 for an unknown request or
/// script. The body may be empty.
#[utoipa::path(post, path = "/api/v1/corrections/{id}/recording", tag = "executions",
    params(("id" = i64, Path, description = "the correction request's id")),
    request_body(content = CorrectionRecordingRequest, description = "optional"),
    responses((status = 202, body = JobInfo), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn record_correction(
    State(s): State<AppState>,
    Path(id): Path<String>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<JobInfo>), ApiError> {
    let id = id_of("correction request", &id)?;
    let req: CorrectionRecordingRequest = optional_json("correction recording", body)?;
    let studio = s.studio.clone();
    let job = blocking(move || Ok(studio.record_correction(id, &req)?)).await?;
    Ok((axum::http::StatusCode::ACCEPTED, Json(job)))
}

/// Accepts a recorded correction into the policy (201): a new version of the policy the
/// execution ran — a free-space node's trajectory and reference replaced, or a new node of the
/// failed one's EC type taken on the event it observed — with the request it answers as its
/// reason and the version it was made from as its parent; the request is `accepted`. 409 when
/// the request is not recorded, for a node that did not fail, or when the version the
/// execution ran has been superseded; 422 when the recording does not answer the request
/// (empty, not from the failed state, without the contact the EC needs). A refusal changes
/// nothing. The body may be empty.
#[utoipa::path(post, path = "/api/v1/corrections/{id}/accept", tag = "executions",
    params(("id" = i64, Path, description = "the correction request's id")),
    request_body(content = AcceptRequest, description = "optional"),
    responses((status = 201, body = Accepted), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub(super) async fn accept_correction(
    State(s): State<AppState>,
    Path(id): Path<String>,
    body: Body,
) -> Result<(axum::http::StatusCode, Json<Accepted>), ApiError> {
    let id = id_of("correction request", &id)?;
    let req: AcceptRequest = optional_json("accept", body)?;
    let studio = s.studio.clone();
    let accepted = blocking(move || Ok(studio.accept_correction(id, &req)?)).await?;
    Ok((axum::http::StatusCode::CREATED, Json(accepted)))
}

/// A JSON body that may be left out (empty: the defaults).
fn optional_json<T: serde::de::DeserializeOwned + Default>(
    what: &str,
    body: Body,
) -> Result<T, ApiError> {
    match &body {
        Ok(b) if b.iter().all(|c| c.is_ascii_whitespace()) => Ok(T::default()),
        _ => parse_json(what, body),
    }
}

/// Finishes the correction recording: its job ends with the recording listed and the request
/// `recorded` (409 when none records for it).
#[utoipa::path(post, path = "/api/v1/corrections/{id}/recording/finish", tag = "executions",
    params(("id" = i64, Path, description = "the correction request's id")),
    responses((status = 200, body = JobInfo), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody)))]
pub(super) async fn finish_correction(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobInfo>, ApiError> {
    Ok(Json(
        s.studio
            .finish_correction(id_of("correction request", &id)?)?,
    ))
}

/// What picture to take.
#[derive(Debug, serde::Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
pub(super) struct SnapshotQuery {
    /// `scene` (default: a free camera in front of the table), `wrist` (the wrist RGB-D
    /// camera), or a camera the model names.
    camera: Option<String>,
    /// `default` or `extra` (the appendix's extra light from the side).
    light: Option<String>,
    /// `color` (default: an RGB PNG) or `depth` (a 16-bit greyscale PNG, millimetres; 0 = none).
    image: Option<String>,
    /// Width, px (default 640; 16–1920).
    width: Option<u32>,
    /// Height, px (default 480; 16–1080).
    height: Option<u32>,
}

/// A picture of the live cell as it is now, drawn beside the 1 kHz loop (which it never
/// pauses): PNG bytes, the robot time it shows in `X-Robot-Time`.
#[utoipa::path(get, path = "/api/v1/cell/snapshot", tag = "cell", params(SnapshotQuery),
    responses((status = 200, content_type = "image/png", body = Vec<u8>),
        (status = 400, body = ErrorBody)))]
pub(super) async fn snapshot(
    State(s): State<AppState>,
    q: Result<axum::extract::Query<SnapshotQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<axum::response::Response, ApiError> {
    let axum::extract::Query(q) =
        q.map_err(|e| ApiError::BadRequest(format!("snapshot: {}", e.body_text())))?;
    let (w, h) = (q.width.unwrap_or(640), q.height.unwrap_or(480));
    if !(16..=1920).contains(&w) || !(16..=1080).contains(&h) {
        return Err(ApiError::BadRequest(format!(
            "snapshot: {w}×{h} px is outside 16–1920 × 16–1080"
        )));
    }
    let extra = match q.light.as_deref().unwrap_or("default") {
        "default" => false,
        "extra" => true,
        other => {
            return Err(ApiError::BadRequest(format!(
                "snapshot: light '{other}' is not one of default, extra"
            )));
        }
    };
    let depth = match q.image.as_deref().unwrap_or("color") {
        "color" => false,
        "depth" => true,
        other => {
            return Err(ApiError::BadRequest(format!(
                "snapshot: image '{other}' is not one of color, depth"
            )));
        }
    };
    let camera = q.camera.unwrap_or_else(|| "scene".into());
    let studio = s.studio.clone();
    let (png, time) = blocking(move || {
        let (frame, time) = studio.snapshot(&camera, (w, h), extra)?;
        let png = if depth {
            crate::snapshot::depth_png(&frame)
        } else {
            crate::snapshot::color_png(&frame)
        }
        .map_err(|e| ApiError::Internal(format!("snapshot: {e}")))?;
        Ok((png, time))
    })
    .await?;
    Ok(axum::response::IntoResponse::into_response((
        [
            (axum::http::header::CONTENT_TYPE, "image/png".to_string()),
            (
                axum::http::header::HeaderName::from_static("x-robot-time"),
                format!("{time:.3}"),
            ),
        ],
        png,
    )))
}

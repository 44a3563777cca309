//! The OpenAPI 3.1 document of `/api/v1`, at `/api/openapi.json`: generated from the handlers'
//! `#[utoipa::path]` annotations and the types' schemas, so it cannot drift from the code. A
//! test checks that it lists every route of the router, and walks it without the token.

use axum::Json;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi};

use super::{cell, control, error, events, recordings, status, stream, studio};

/// The API's document.
#[derive(Debug, OpenApi)]
#[openapi(
    info(
        title = "EC Studio",
        description = "Teach a robot contact-rich skills from one demonstration. Every route \
            wants the token printed at start (`Authorization: Bearer …`, or the cookie the \
            printed URL sets); state-changing requests need `Content-Type: application/json` \
            and this server's `Origin`. Errors answer `{\"error\": \"…\"}` naming what is wrong."
    ),
    paths(
        status::status,
        events::events,
        control::state,
        control::take,
        control::release,
        control::request,
        control::hand_over,
        control::decline,
        cell::command,
        cell::estop,
        cell::recover,
        studio::load,
        studio::reset,
        studio::perturb,
        studio::guide,
        studio::snapshot,
        studio::tasks,
        recordings::list_recordings,
        recordings::start_recording,
        recordings::stop_recording,
        recordings::recording,
        recordings::download,
        studio::list_demonstrations,
        studio::start_demonstration,
        studio::start_guided,
        studio::finish_guided,
        studio::segmentation,
        studio::edit_segmentation,
        studio::undo_segmentation,
        studio::approve_segmentation,
        studio::augment,
        studio::policies,
        studio::policy,
        studio::import_policy,
        studio::export_policy,
        studio::diff_policies,
        studio::start_execution,
        studio::evaluations,
        studio::start_evaluation,
        studio::evaluation,
        studio::cancel_evaluation,
        studio::executions,
        studio::execution,
        studio::corrections,
        studio::record_correction,
        studio::finish_correction,
        studio::accept_correction,
        stream::stream,
        studio::jobs,
        studio::job,
        studio::cancel_job,
        health,
        document,
    ),
    components(schemas(error::ErrorBody)),
    modifiers(&BearerToken),
    security(("token" = [])),
)]
pub struct ApiDoc;

struct BearerToken;

impl Modify for BearerToken {
    fn modify(&self, api: &mut utoipa::openapi::OpenApi) {
        let components = api.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "token",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some("the token `studio serve` prints at start"))
                    .build(),
            ),
        );
    }
}

/// Whether the server answers.
#[utoipa::path(get, path = "/api/v1/health", tag = "cell",
    responses((status = 200, body = String, example = "ok")))]
pub(super) async fn health() -> &'static str {
    "ok"
}

/// This document.
#[utoipa::path(get, path = "/api/openapi.json", tag = "api",
    responses((status = 200, description = "the OpenAPI 3.1 document")))]
pub(super) async fn document() -> Json<utoipa::openapi::OpenApi> {
    Json(ApiDoc::openapi())
}

//! The HTTP app: `router(state)` builds it (tests drive it without a socket), `serve` runs it.
//!
//! `/` is the studio's browser app (`web`, built by Vite into `web/dist`); everything it
//! shows and does is JSON under `/api` and the stream. A file per resource; `state` is what the handlers share, `error` the one error type
//! at the boundary, `access` who may call it (the token, the host, the origin).

mod access;
mod cell;
mod control;
mod error;
mod events;
mod openapi;
mod recordings;
mod router;
mod state;
mod status;
mod stream;
mod studio;
mod web;

pub use access::{Access, BODY_LIMIT_BYTES, TOKEN_COOKIE};
pub use control::{CONTROL_HEADER, ControlState, Granted};
pub use error::{ApiError, ErrorBody};
pub use openapi::ApiDoc;
pub use router::{ROUTES, StartWith, router, serve, start_cell, start_cell_paced};
pub use state::AppState;
pub use status::Status;

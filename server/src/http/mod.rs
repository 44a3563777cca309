//! The HTTP app: `router(state)` builds it (tests drive it without a socket), `serve` runs it.
//!
//! `/` is a status page of the live cell; everything it shows and does is also JSON under
//! `/api`. A file per resource; `state` is what the handlers share, `error` the one error type
//! at the boundary, `access` who may call it (the token, the host, the origin).

mod access;
mod cell;
mod error;
mod events;
mod recordings;
mod router;
mod state;
mod status;

pub use access::{Access, BODY_LIMIT_BYTES, TOKEN_COOKIE};
pub use error::ApiError;
pub use router::{ROUTES, router, serve, start_cell};
pub use state::AppState;
pub use status::Status;

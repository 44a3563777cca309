//! What every handler shares: the live cell, where recordings go, and who may call.

use std::path::PathBuf;
use std::sync::Arc;

use super::access::Access;
use crate::session::{Live, Session};

/// Everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The live cell.
    pub cell: Arc<Session<Live>>,
    /// Where recordings started over HTTP are written.
    pub recordings_dir: PathBuf,
    /// The token and the host names this server answers to.
    pub access: Arc<Access>,
}

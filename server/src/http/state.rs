//! What every handler shares: the live cell and where recordings go.

use std::path::PathBuf;
use std::sync::Arc;

use crate::session::{Live, Session};

/// Everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The live cell.
    pub cell: Arc<Session<Live>>,
    /// Where recordings started over HTTP are written.
    pub recordings_dir: PathBuf,
}

//! What every handler shares: the live cell, the data folder, and who may call.

use std::sync::Arc;

use super::access::Access;
use crate::session::{Live, Session};
use crate::store::DataDir;

/// Everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The live cell.
    pub cell: Arc<Session<Live>>,
    /// The data folder: the catalogue and the files it lists.
    pub data: Arc<DataDir>,
    /// The token and the host names this server answers to.
    pub access: Arc<Access>,
}

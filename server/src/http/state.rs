//! What every handler shares: the live cell, the data folder, and who may call.

use std::sync::Arc;

use super::access::Access;
use crate::session::{Live, Session};
use crate::store::DataDir;
use crate::studio::Studio;

/// Everything the handlers share.
#[derive(Debug, Clone)]
pub struct AppState {
    /// The live side: the session with its loaded task, the data folder, the jobs.
    pub studio: Arc<Studio>,
    /// The live cell.
    pub cell: Arc<Session<Live>>,
    /// The data folder: the catalogue and the files it lists.
    pub data: Arc<DataDir>,
    /// The token and the host names this server answers to.
    pub access: Arc<Access>,
    /// The stream's hub (`/api/v1/stream`).
    pub hub: Arc<crate::stream::Hub>,
    /// Who holds control of the robot.
    pub control: Arc<super::control::Control>,
}

impl AppState {
    /// The state of a server on `studio`, answering to `access` (start the stream's feeders
    /// with [`AppState::start_stream`] inside the runtime).
    pub fn new(studio: Arc<Studio>, access: Arc<Access>) -> Self {
        AppState {
            cell: Arc::clone(&studio.session),
            data: Arc::clone(&studio.data),
            studio,
            access,
            hub: Arc::new(crate::stream::Hub::default()),
            control: Arc::default(),
        }
    }
}

impl AppState {
    /// Starts the tasks that feed the stream (on the current tokio runtime).
    pub fn start_stream(&self) {
        crate::stream::spawn_feeders(Arc::clone(&self.hub), Arc::clone(&self.cell));
        crate::stream::spawn_evaluation_feeder(Arc::clone(&self.hub), Arc::clone(&self.studio));
    }
}

//! The studio's data folder: a SQLite catalogue beside the files it lists.
//!
//! ```text
//! DATA/
//!   catalogue.sqlite3   what there is: recordings, demonstrations, policy versions (WAL,
//!                       synchronous=FULL)
//!   lock                held (flock) by the one studio that uses the folder
//!   recordings/*.mcap   written by the session while they run (see recording::tail)
//!   policies/*.json     written once, atomically, never replaced
//! ```
//!
//! **Consistency.** The catalogue never lists a file that was not written whole, and every
//! file is listed: a policy's file is written atomically (temporary file, fsync, rename, fsync
//! of the folder) before its row is committed; a recording's row is committed in the same
//! transaction that creates its file, and after a crash ([`DataDir::open`]) a row still marked
//! `recording` is marked `interrupted` with what its file reads back to (the last flush), and a
//! file with no row (killed between creating it and committing) is listed as `interrupted`.
//! A request that is refused rolls its transaction back: nothing stored changes.
//!
//! **One studio per folder.** Opening takes an exclusive lock on `DATA/lock`, so a second
//! server cannot mark the first one's running recording interrupted.

mod catalogue;
mod files;

pub use catalogue::{
    Catalogue, CorrectionRow, DemonstrationRow, EvaluationRow, ExecutionRow, NewDemonstration,
    NewPolicyVersion, PolicyVersion, Recording, RecordingKind, RecordingStatus,
    SegmentationRevision,
};
pub use files::{check_name, write_atomically};

use std::fs::File;
use std::path::{Path, PathBuf};

/// What went wrong with the data folder or its catalogue.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A file or folder could not be created, read or written.
    #[error("data folder: {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// The path given as the data folder is a file.
    #[error("--data-dir: {0} is a file, not a folder")]
    NotAFolder(String),
    /// Another studio holds the folder.
    #[error(
        "--data-dir: {0} is in use by another studio (its lock file is held); stop it or choose another folder"
    )]
    InUse(String),
    /// The catalogue could not be opened, migrated or written.
    #[error("catalogue {path}: {reason}")]
    Sqlite { path: String, reason: String },
    /// A name is taken (recordings and policy versions are never replaced).
    #[error("{what} '{name}' exists; choose another name")]
    Exists { what: &'static str, name: String },
    /// No such row.
    #[error("no {what} '{name}' in the catalogue")]
    NotFound { what: &'static str, name: String },
    /// The request names something invalid (kept apart from I/O faults: a 4xx, not a 5xx).
    #[error("{0}")]
    Invalid(String),
    /// The row is not in the state the request needs (a correction already recorded).
    #[error("{0}")]
    Conflict(String),
}

pub type Result<T, E = StoreError> = std::result::Result<T, E>;

pub(crate) fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// What opening the folder found and mended after an unclean stop.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Recovered {
    /// Recordings that were running when the studio stopped: now `interrupted`.
    pub interrupted: Vec<String>,
    /// Recording files that had no catalogue row: now listed, `interrupted`.
    pub adopted: Vec<String>,
    /// Executions that were running: now `interrupted`.
    pub executions: Vec<i64>,
    /// Evaluations that were running: now `interrupted`.
    pub evaluations: Vec<i64>,
}

/// An open data folder: its layout, its lock and its catalogue.
#[derive(Debug)]
pub struct DataDir {
    root: PathBuf,
    /// Held for as long as the folder is open (the lock is the open file description).
    _lock: File,
    catalogue: Catalogue,
}

impl DataDir {
    /// The default folder: `ec-studio` in the platform's user data directory
    /// (`$XDG_DATA_HOME` or `~/.local/share` on Linux), else `./ec-studio-data`.
    pub fn default_root() -> PathBuf {
        dirs::data_dir()
            .map(|d| d.join("ec-studio"))
            .unwrap_or_else(|| PathBuf::from("ec-studio-data"))
    }

    /// Opens (creating it if needed) the folder at `root`: takes its lock, migrates the
    /// catalogue to this version's schema and recovers what an unclean stop left.
    pub fn open(root: &Path) -> Result<(DataDir, Recovered)> {
        if root.exists() && !root.is_dir() {
            return Err(StoreError::NotAFolder(root.display().to_string()));
        }
        for dir in [
            root.to_path_buf(),
            root.join("recordings"),
            root.join("policies"),
        ] {
            std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
        }
        let lock = files::lock_exclusive(&root.join("lock"))?;
        let catalogue = Catalogue::open(&root.join("catalogue.sqlite3"))?;
        let dir = DataDir {
            root: root.to_path_buf(),
            _lock: lock,
            catalogue,
        };
        let recovered = dir.recover()?;
        Ok((dir, recovered))
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Where recordings go.
    pub fn recordings(&self) -> PathBuf {
        self.root.join("recordings")
    }

    /// Where policy versions go.
    pub fn policies(&self) -> PathBuf {
        self.root.join("policies")
    }

    /// The catalogue.
    pub fn catalogue(&self) -> &Catalogue {
        &self.catalogue
    }

    /// Stores a new policy version: its JSON written atomically under `policies/`, then its
    /// row. The version number is the next for the name; the parent must exist.
    pub fn add_policy_version(&self, new: NewPolicyVersion<'_>) -> Result<PolicyVersion> {
        files::check_name("policy", new.name)?;
        self.catalogue.add_policy_version(&self.root, new)
    }

    /// Accepts request `id`'s recorded correction as the policy version `new` (see
    /// [`Catalogue::accept_correction`]).
    pub fn accept_correction(
        &self,
        id: i64,
        new: NewPolicyVersion<'_>,
    ) -> Result<(PolicyVersion, CorrectionRow)> {
        files::check_name("policy", new.name)?;
        self.catalogue.accept_correction(&self.root, id, new)
    }

    /// Marks the recording written at `path` (under `recordings/`) complete with what it
    /// holds; returns its row.
    pub fn finish_recording(&self, path: &Path, samples: u64, events: u64) -> Result<Recording> {
        let file = path
            .strip_prefix(&self.root)
            .unwrap_or(path)
            .to_string_lossy()
            .into_owned();
        self.catalogue.finish_recording(&file, samples, events)?;
        let name = file
            .trim_start_matches("recordings/")
            .trim_end_matches(".mcap");
        self.catalogue.recording(name)
    }

    fn recover(&self) -> Result<Recovered> {
        let mut recovered = Recovered::default();
        for rec in self.catalogue.recordings()? {
            if rec.status == RecordingStatus::Recording {
                let (samples, events, note) = read_back(&self.root.join(&rec.file));
                self.catalogue
                    .mark_interrupted(rec.id, samples, events, &note)?;
                recovered.interrupted.push(rec.name);
            }
        }
        let listed: std::collections::BTreeSet<String> = self
            .catalogue
            .recordings()?
            .into_iter()
            .map(|r| r.file)
            .collect();
        let dir = self.recordings();
        let mut found: Vec<String> = std::fs::read_dir(&dir)
            .map_err(io_error(&dir))?
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| n.ends_with(".mcap"))
            .collect();
        found.sort();
        for file_name in found {
            let file = format!("recordings/{file_name}");
            if listed.contains(&file) {
                continue;
            }
            let name = file_name.trim_end_matches(".mcap").to_string();
            let (samples, events, note) = read_back(&self.root.join(&file));
            self.catalogue.adopt_recording(
                &name,
                &file,
                samples,
                events,
                &format!("found without a catalogue entry; {note}"),
            )?;
            recovered.adopted.push(name);
        }
        recovered.executions = self.catalogue.interrupt_running_executions()?;
        recovered.evaluations = self.catalogue.interrupt_running_evaluations()?;
        if !recovered.interrupted.is_empty()
            || !recovered.adopted.is_empty()
            || !recovered.executions.is_empty()
            || !recovered.evaluations.is_empty()
        {
            tracing::warn!(
                interrupted = ?recovered.interrupted,
                adopted = ?recovered.adopted,
                executions = ?recovered.executions,
                evaluations = ?recovered.evaluations,
                "the last stop was not clean: recordings marked interrupted"
            );
        }
        Ok(recovered)
    }
}

/// What a recording's file reads back to: (samples, events, a note for the catalogue).
fn read_back(path: &Path) -> (u64, u64, String) {
    match crate::recording::read_recording(path) {
        Ok(r) => {
            let count = |t: &str| r.messages_per_topic.get(t).copied().unwrap_or(0) as u64;
            let samples = count(crate::recording::schemas::topic::EE_POSE);
            let events = count(crate::recording::schemas::topic::EVENTS);
            let note = match r.truncated {
                Some(why) => format!("reads back to its last flush ({samples} samples): {why}"),
                None => format!("reads back whole ({samples} samples)"),
            };
            (samples, events, note)
        }
        Err(e) => (0, 0, format!("does not read back: {e}")),
    }
}

#[cfg(test)]
mod tests;

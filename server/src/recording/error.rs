//! Errors of recording and reading back: each names the file and what is wrong with it.

/// Errors of recording and reading back.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be created, written or read.
    #[error("recording {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// A new recording was asked not to replace a file, and the file exists.
    #[error("recording {path} exists; choose another name")]
    Exists { path: String },
    /// A recording is already running in this session (one at a time).
    #[error("a recording is already running: {path}")]
    AlreadyRunning { path: String },
    /// The MCAP library refused (malformed file, writer misuse).
    #[error("recording {path}: not a readable MCAP file: {reason}")]
    Mcap { path: String, reason: String },
    /// The file is MCAP but lacks a channel the demonstration model needs.
    #[error("recording {path}: has no '{topic}' channel (the end-effector pose is required)")]
    MissingChannel { path: String, topic: &'static str },
    /// A message did not decode.
    #[error("recording {path}: message {index} on '{topic}' does not decode: {reason}")]
    BadMessage {
        path: String,
        topic: String,
        index: usize,
        reason: String,
    },
}

//! Errors of the teaching core.

/// Everything that can go wrong in `lfd`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A demonstration that cannot be used as given.
    #[error("demonstration: {0}")]
    InvalidDemonstration(String),
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

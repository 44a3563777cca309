//! Errors of parameter validation: each names the parameter and what is wrong with it.

/// A parameter that is out of its range, or a profile name that is not known.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A gain or limit is out of its valid range.
    #[error("parameter {name} = {value}: {reason}")]
    InvalidParameter {
        name: String,
        value: String,
        reason: &'static str,
    },
    /// A parameter profile name that is not known.
    #[error("unknown parameter profile '{name}'; known profiles: {known}")]
    UnknownProfile { name: String, known: String },
}

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

//! Typed errors of the library. The CLI adds context with `anyhow`.

use std::path::PathBuf;
use thiserror::Error;

/// Everything the library can refuse or fail at.
#[derive(Debug, Error)]
pub enum Error {
    /// A parameter outside its valid range. `range` is written for a human, e.g. "(0, 0.5]".
    #[error("invalid parameter `{name}` = {value}: must be in {range}")]
    InvalidParameter {
        name: &'static str,
        value: String,
        range: String,
    },
    /// A file that exists but is not what it claims to be.
    #[error("{path}: {reason}")]
    Format { path: PathBuf, reason: String },
    /// A packing that breaks a rule of the format; `origin` is its file (or
    /// "the sampled packing"). `defect` is the rule's own error (a
    /// `shs::PackingDefect`, reachable by downcasting): boxed, so this
    /// module names no module above it.
    #[error("{origin}: invalid packing: {defect}")]
    InvalidPacking {
        origin: String,
        defect: Box<dyn std::error::Error + Send + Sync>,
    },
    /// I/O with the path it concerned. The OS error is part of the message,
    /// not a separate `source`, so a report that prints the whole chain
    /// (anyhow's `{:#}`) gives it once.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A simulation that stopped because a stability check fired.
    #[error("simulation unstable at step {step}: {check}. {advice}")]
    Unstable {
        step: u64,
        check: String,
        advice: String,
    },
    /// Anything else with a message (kept rare).
    #[error("{0}")]
    Other(String),
}

/// Result alias of the library.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(name: &'static str, value: impl ToString, range: impl Into<String>) -> Self {
        Error::InvalidParameter {
            name,
            value: value.to_string(),
            range: range.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            error,
        }
    }
}

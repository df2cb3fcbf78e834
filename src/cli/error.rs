//! A failure of a command, with the exit status it maps to.

use mca::scenario::ScenarioError;
use mca_codegen::TuningError;
use std::path::PathBuf;

/// A failure, with the exit status it maps to.
#[derive(Debug, thiserror::Error)]
pub(crate) enum Error {
    #[error(transparent)]
    Tuning(#[from] TuningError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{0}")]
    Usage(String),
    #[error("{path}: {source}")]
    Output {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl Error {
    pub(crate) fn exit_code(&self) -> u8 {
        match self {
            Error::Output { .. } => 1,
            _ => 2,
        }
    }
}

//! The error type of the worlds, their data files and datasets: every variant names the file or value at fault.

use std::path::PathBuf;

/// Everything that can go wrong while loading a world, planning, or reading and writing a dataset.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// A data file (layout, task list, dataset) could not be read.
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    /// An output file could not be written whole.
    #[error(transparent)]
    Output(#[from] sisl_core::atomic_file::WriteError),
    /// A data file was read but its content is malformed.
    #[error("{path}: {message}")]
    Malformed { path: PathBuf, message: String },
    /// A configuration value is out of its allowed range.
    #[error("invalid setting {key}: {message}")]
    InvalidSetting { key: String, message: String },
    /// A task index outside the task set.
    #[error("task {index} is out of range: the {set} set has {len} tasks")]
    TaskOutOfRange { set: &'static str, index: usize, len: usize },
    /// An observation handed to a world has the wrong length or a non-finite value.
    #[error("observation: {0}")]
    BadObservation(String),
    /// The planner found no path on the grid.
    #[error("goal cell ({goal_row}, {goal_col}) cannot be reached from cell ({start_row}, {start_col})")]
    Unreachable { start_row: i64, start_col: i64, goal_row: i64, goal_col: i64 },
}

impl EnvError {
    /// Shorthand for [`EnvError::Malformed`].
    pub fn malformed(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        EnvError::Malformed { path: path.into(), message: message.into() }
    }

    /// Shorthand for [`EnvError::InvalidSetting`].
    pub fn setting(key: impl Into<String>, message: impl Into<String>) -> Self {
        EnvError::InvalidSetting { key: key.into(), message: message.into() }
    }
}

/// Checks an observation handed back to a world: `dim` finite values.
pub fn check_observation(obs: &[f32], dim: usize) -> Result<(), EnvError> {
    if obs.len() != dim {
        return Err(EnvError::BadObservation(format!("{} values, the world's observation has {dim}", obs.len())));
    }
    match obs.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(EnvError::BadObservation(format!("entry {i} is not finite"))),
        None => Ok(()),
    }
}

/// A world setting that must be a finite number > 0.
pub fn positive(key: &str, v: f64) -> Result<(), EnvError> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err(EnvError::setting(key, format!("must be a finite number > 0, got {v}"))) }
}

/// A world setting that must be a finite number >= 0.
pub fn non_negative(key: &str, v: f64) -> Result<(), EnvError> {
    if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(EnvError::setting(key, format!("must be a finite number >= 0, got {v}"))) }
}

//! Checkpoints of the skill-trainer: model and optimizer records plus a small JSON state, each replaced atomically.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sisl_envs::atomic_file::write_atomic;

/// What a checkpoint says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointState {
    /// Updates done when it was written.
    pub step: usize,
    /// Held-out reconstruction MSE at that point (NaN when not measured).
    pub holdout_mse: f64,
}

/// Writes `model.bpk`, `optim.bpk` and `state.json` into `dir` (created if needed).
pub fn save(dir: &Path, model: &[u8], optim: &[u8], state: &CheckpointState) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_atomic(&dir.join("model.bpk"), model)?;
    write_atomic(&dir.join("optim.bpk"), optim)?;
    let json = serde_json::to_vec_pretty(state).map_err(std::io::Error::other)?;
    write_atomic(&dir.join("state.json"), &json)
}

/// Reads the model bytes and state of the checkpoint in `dir`.
pub fn load(dir: &Path) -> Result<(Vec<u8>, CheckpointState), String> {
    let model = std::fs::read(dir.join("model.bpk")).map_err(|e| format!("cannot read {}: {e}", dir.join("model.bpk").display()))?;
    let text =
        std::fs::read_to_string(dir.join("state.json")).map_err(|e| format!("cannot read {}: {e}", dir.join("state.json").display()))?;
    let state = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", dir.join("state.json").display()))?;
    Ok((model, state))
}

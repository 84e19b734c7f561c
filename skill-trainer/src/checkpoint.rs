//! Checkpoints of the skill-trainer: model and optimizer records plus a small JSON state, each replaced atomically.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sisl_core::atomic_file::write_atomic;

/// What a checkpoint says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointState {
    /// Updates done when it was written.
    pub step: usize,
    /// Held-out reconstruction MSE at that point (NaN when not measured: written as null).
    #[serde(deserialize_with = "nan_if_null")]
    pub holdout_mse: f64,
}

fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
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
pub fn load(dir: &Path) -> anyhow::Result<(Vec<u8>, CheckpointState)> {
    let model =
        std::fs::read(dir.join("model.bpk")).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", dir.join("model.bpk").display()))?;
    let text = std::fs::read_to_string(dir.join("state.json"))
        .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", dir.join("state.json").display()))?;
    let state = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", dir.join("state.json").display()))?;
    Ok((model, state))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unmeasured_error_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        save(dir.path(), b"m", b"o", &CheckpointState { step: 7, holdout_mse: f64::NAN }).unwrap();
        let (model, state) = load(dir.path()).unwrap();
        assert_eq!((model.as_slice(), state.step), (&b"m"[..], 7));
        assert!(state.holdout_mse.is_nan());
    }
}

//! Learner checkpoints: π_h, Q_h, Q̄_h and q_e records plus a JSON state (iteration, λ, β, versions), each file replaced atomically, state last.

use std::path::Path;

use serde::{Deserialize, Serialize};
use sisl_envs::atomic_file::write_atomic;
use sisl_nets::KlCoefficient;

/// What a checkpoint says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    /// Meta-training iterations completed.
    pub iteration: usize,
    pub alpha: KlCoefficient,
    pub beta: KlCoefficient,
    pub policy_version: u64,
    pub skill_version: u64,
    pub episodes: u64,
    pub updates: u64,
}

/// The networks' record bytes.
pub struct LearnerWeights {
    pub policy: Vec<u8>,
    pub critic: Vec<u8>,
    pub target: Vec<u8>,
    pub encoder: Vec<u8>,
}

const FILES: [&str; 4] = ["policy.bpk", "critic.bpk", "target.bpk", "encoder.bpk"];

pub fn save(dir: &Path, w: &LearnerWeights, state: &LearnerState) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (name, bytes) in FILES.iter().zip([&w.policy, &w.critic, &w.target, &w.encoder]) {
        write_atomic(&dir.join(name), bytes)?;
    }
    write_atomic(&dir.join("state.json"), &serde_json::to_vec_pretty(state).map_err(std::io::Error::other)?)
}

pub fn load(dir: &Path) -> Result<(LearnerWeights, LearnerState), String> {
    let read = |name: &str| std::fs::read(dir.join(name)).map_err(|e| format!("cannot read {}: {e}", dir.join(name).display()));
    let state_path = dir.join("state.json");
    let text = std::fs::read_to_string(&state_path).map_err(|e| format!("cannot read {}: {e}", state_path.display()))?;
    let state = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", state_path.display()))?;
    let w = LearnerWeights { policy: read(FILES[0])?, critic: read(FILES[1])?, target: read(FILES[2])?, encoder: read(FILES[3])? };
    Ok((w, state))
}

//! Learner checkpoints: π_h, Q_h, Q̄_h and q_e records, the per-task buffers, plus a JSON state (iteration, λ, β, versions), each file replaced atomically, state last; SISL's part is in `improvement`.

use std::path::Path;

use anyhow::anyhow;
use serde::{Deserialize, Serialize};
use sisl_core::atomic_file::write_atomic;
use sisl_core::frames::{read_frames, write_frames};
use sisl_nets::KlCoefficient;

use crate::buffer::{RowLayout, TransitionRing};

/// What a checkpoint says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerState {
    /// Meta-training iterations completed.
    pub iteration: usize,
    pub alpha: KlCoefficient,
    /// β_e, one or one per training task (a single coefficient in older checkpoints).
    pub beta: crate::encoder_kl::EncoderKl,
    pub policy_version: u64,
    pub skill_version: u64,
    pub episodes: u64,
    pub updates: u64,
    /// SISL: π_imp's entropy coefficient (absent in other runs' checkpoints).
    #[serde(default)]
    pub imp_alpha: Option<KlCoefficient>,
    /// SISL: the run stopped while waiting for the refresh after `iteration`, which a resumed run
    /// does first.
    #[serde(default)]
    pub refresh_due: bool,
    /// SISL: R̂ updates taken (a resumed run does not pre-train R̂ again); absent in older checkpoints.
    #[serde(default)]
    pub reward_steps: Option<u64>,
    /// SISL: the refinement steps the next iteration's work order carries (`sisl.budget`).
    #[serde(default)]
    pub refine_steps: Option<u32>,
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

pub fn load(dir: &Path) -> anyhow::Result<(LearnerWeights, LearnerState)> {
    let read = |name: &str| std::fs::read(dir.join(name)).map_err(|e| anyhow!("cannot read {}: {e}", dir.join(name).display()));
    let state_path = dir.join("state.json");
    let text = std::fs::read_to_string(&state_path).map_err(|e| anyhow!("cannot read {}: {e}", state_path.display()))?;
    let state = serde_json::from_str(&text).map_err(|e| anyhow!("{}: {e}", state_path.display()))?;
    let w = LearnerWeights { policy: read(FILES[0])?, critic: read(FILES[1])?, target: read(FILES[2])?, encoder: read(FILES[3])? };
    Ok((w, state))
}

const BUFFERS: &str = "buffers.bin";
const BUFFERS_MAGIC: &[u8; 8] = b"SISLBUF1";

/// Writes the per-task buffers (RL buffers, then encoder buffers) beside the weights, so that
/// `sisl run --resume` continues with what the learner had collected.
pub fn save_buffers(dir: &Path, buffers: &[&TransitionRing]) -> std::io::Result<()> {
    save_buffer_file(&dir.join(BUFFERS), buffers)
}

/// Reads `count` buffers of `layout` and `capacity` written by [`save_buffers`].
pub fn load_buffers(dir: &Path, layout: RowLayout, capacity: usize, count: usize) -> anyhow::Result<Vec<TransitionRing>> {
    load_buffer_file(&dir.join(BUFFERS), layout, capacity, count)
}

/// Writes `buffers` to the file `path`.
pub fn save_buffer_file(path: &Path, buffers: &[&TransitionRing]) -> std::io::Result<()> {
    write_frames(path, BUFFERS_MAGIC, &buffers.iter().map(|b| b.to_bytes()).collect::<Vec<_>>())
}

/// Reads the `count` buffers of [`save_buffer_file`].
pub fn load_buffer_file(path: &Path, layout: RowLayout, capacity: usize, count: usize) -> anyhow::Result<Vec<TransitionRing>> {
    let frames = read_frames(path, BUFFERS_MAGIC, "sisl buffer", count)?;
    frames.iter().map(|f| TransitionRing::from_bytes(layout, capacity, f).map_err(|e| anyhow!("{}: {e}", path.display()))).collect()
}

/// Keeps the header and the `train` rows of iterations up to `iteration` of a run's CSV
/// (`metrics.csv`, `returns.csv`: phase, then iteration), dropping what a resumed run redoes.
pub fn keep_train_rows_up_to(path: &Path, iteration: usize) -> anyhow::Result<()> {
    sisl_config::metrics_csv::keep_rows(path, |cells| {
        cells.first() == Some(&"train") && cells.get(1).and_then(|c| c.parse::<f64>().ok()).is_some_and(|i| i <= iteration as f64)
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_come_back_as_written_and_a_damaged_file_is_an_error() {
        let dir = std::env::temp_dir().join(format!("sisl-buffers-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let layout = RowLayout { state: 1, z: 2 };
        let mut a = TransitionRing::new(layout, 4);
        let b = TransitionRing::new(layout, 4);
        for k in 0..3 {
            a.push(&[k as f32; 6]);
        }
        save_buffers(&dir, &[&a, &b]).unwrap();
        let back = load_buffers(&dir, layout, 4, 2).unwrap();
        assert_eq!(back[0].newest(4), a.newest(4));
        assert!(back[1].is_empty());
        assert!(load_buffers(&dir, layout, 4, 3).unwrap_err().to_string().contains("holds 2 buffers, this run has 3"));
        let bytes = std::fs::read(dir.join(BUFFERS)).unwrap();
        std::fs::write(dir.join(BUFFERS), &bytes[..bytes.len() - 5]).unwrap();
        assert!(load_buffers(&dir, layout, 4, 2).unwrap_err().to_string().contains("truncated"));
        std::fs::write(dir.join(BUFFERS), b"garbage!").unwrap();
        assert!(load_buffers(&dir, layout, 4, 2).unwrap_err().to_string().contains("not a sisl buffer file"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_resumed_csv_keeps_the_train_rows_up_to_the_checkpoint() {
        let path = std::env::temp_dir().join(format!("sisl-keep-{}.csv", std::process::id()));
        std::fs::write(&path, "phase,iteration,x\ntrain,1,0.5\ntrain,2,0.1\ntrain,3,0.2\ncontext,0,1\ntest,1,0\n").unwrap();
        keep_train_rows_up_to(&path, 2).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "phase,iteration,x\ntrain,1,0.5\ntrain,2,0.1\n");
        std::fs::remove_file(&path).unwrap();
    }
}

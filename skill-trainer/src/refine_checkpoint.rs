//! Checkpoints of SISL's skill refinement, one directory per learner iteration (the newest two kept): the refining model, its step count, the relabelled returns Ĝ and their cursor; and choosing the one a resumed run starts from.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sisl_config::run_dir::refinement_checkpoints;
use sisl_core::atomic_file::write_atomic;
use sisl_core::frames::{Reader, read_frames, write_frames};

use crate::checkpoint::{self, CheckpointState};

/// Refinement checkpoints kept: the skill-trainer may be one checkpoint ahead of the learner's.
const KEEP: usize = 2;
const PRIORITIES_MAGIC: &[u8; 8] = b"SISLPRI1";

/// What a refinement checkpoint says about itself; written last, so a directory without it is
/// incomplete and ignored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RefinementState {
    /// Learner iterations whose refinement steps are all done.
    pub iteration: u32,
    /// Refinement steps done.
    pub steps: usize,
    /// Where the round-robin relabelling goes on from.
    pub cursor: usize,
}

/// A refinement checkpoint read back.
pub struct Refinement {
    pub state: RefinementState,
    pub model: Vec<u8>,
    pub g_hat: Vec<f64>,
}

fn iteration_dir(run_dir: &Path, iteration: u32) -> PathBuf {
    refinement_checkpoints(run_dir).join(format!("iter-{iteration:06}"))
}

/// The complete checkpoints of `run_dir`, oldest first.
fn complete(run_dir: &Path) -> Vec<(u32, PathBuf)> {
    let Ok(entries) = std::fs::read_dir(refinement_checkpoints(run_dir)) else { return Vec::new() };
    let mut found: Vec<(u32, PathBuf)> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let n = e.file_name().to_str()?.strip_prefix("iter-")?.parse().ok()?;
            e.path().join("refinement.json").exists().then(|| (n, e.path()))
        })
        .collect();
    found.sort();
    found
}

/// Writes the checkpoint of `state` and drops all but the newest `KEEP`.
pub fn save(run_dir: &Path, state: RefinementState, model: &[u8], optim: &[u8], g_hat: &[f64]) -> std::io::Result<()> {
    let dir = iteration_dir(run_dir, state.iteration);
    let st = CheckpointState { step: state.steps, holdout_mse: f64::NAN };
    checkpoint::save(&dir, model, optim, &st)?;
    write_frames(&dir.join("priorities.bin"), PRIORITIES_MAGIC, &[g_hat.iter().flat_map(|g| g.to_le_bytes()).collect()])?;
    write_atomic(&dir.join("refinement.json"), &serde_json::to_vec_pretty(&state).map_err(std::io::Error::other)?)?;
    let all = complete(run_dir);
    for (_, old) in &all[..all.len().saturating_sub(KEEP)] {
        std::fs::remove_dir_all(old)?;
    }
    Ok(())
}

/// The newest complete checkpoint of an iteration up to `at_most` (the learner checkpoint's), after
/// removing those beyond it — they belong to the dead run's future, which the resumed run redoes.
pub fn load_latest(run_dir: &Path, at_most: u32) -> anyhow::Result<Option<Refinement>> {
    let mut chosen = None;
    for (n, dir) in complete(run_dir) {
        if n > at_most {
            std::fs::remove_dir_all(&dir).map_err(|e| anyhow::anyhow!("cannot remove {}: {e}", dir.display()))?;
        } else {
            chosen = Some(dir);
        }
    }
    let Some(dir) = chosen else { return Ok(None) };
    let path = dir.join("refinement.json");
    let text = std::fs::read_to_string(&path).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
    let state: RefinementState = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let (model, _) = checkpoint::load(&dir)?;
    let frames = read_frames(&dir.join("priorities.bin"), PRIORITIES_MAGIC, "sisl priorities", 1)?;
    let mut r = Reader::new(&frames[0]);
    let g_hat = (0..frames[0].len() / 8).map(|_| r.f64()).collect::<Result<Vec<f64>, _>>()?;
    Ok(Some(Refinement { state, model, g_hat }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(iteration: u32) -> RefinementState {
        RefinementState { iteration, steps: 10 * iteration as usize, cursor: 1 }
    }

    #[test]
    fn the_newest_two_are_kept_and_a_resume_takes_the_newest_not_beyond_the_learner() {
        let dir = tempfile::tempdir().unwrap();
        for k in [2, 4, 6] {
            save(dir.path(), state(k), &[k as u8], b"o", &[0.5, k as f64]).unwrap();
        }
        let kept: Vec<u32> = complete(dir.path()).iter().map(|(n, _)| *n).collect();
        assert_eq!(kept, vec![4, 6]);
        // An incomplete directory (no refinement.json) is not a checkpoint.
        std::fs::create_dir_all(iteration_dir(dir.path(), 5)).unwrap();
        let got = load_latest(dir.path(), 5).unwrap().expect("iteration 4's");
        assert_eq!((got.state, got.model, got.g_hat), (state(4), vec![4], vec![0.5, 4.0]));
        // Iteration 6's is gone: beyond the learner, it is redone.
        assert_eq!(complete(dir.path()).iter().map(|(n, _)| *n).collect::<Vec<_>>(), vec![4]);
        assert!(load_latest(dir.path(), 3).unwrap().is_none());
    }
}

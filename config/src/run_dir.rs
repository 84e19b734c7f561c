//! What a run directory holds that more than one role reads: the learner checkpoint's place and the files of it a resumed skill-trainer starts from.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// The learner checkpoint of a run directory.
pub fn learner_checkpoint(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoints/learner")
}

/// The skill-trainer's refinement checkpoints (SISL), one directory per iteration.
pub fn refinement_checkpoints(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoints/skill-trainer")
}

/// In a SISL learner checkpoint: the acting skills' weights.
pub const ACTING_SKILLS: &str = "skills.bpk";
/// In a SISL learner checkpoint: `B_on^i` of every training task.
pub const ONLINE_BUFFERS: &str = "online.bin";

/// How far the learner checkpoint of a run got.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub struct LearnerProgress {
    /// Meta-training iterations completed.
    pub iteration: usize,
    /// The version of the acting skills.
    pub skill_version: u64,
}

/// Reads the iteration and skill version of the learner checkpoint in `run_dir`.
pub fn learner_progress(run_dir: &Path) -> Result<LearnerProgress, String> {
    let path = learner_checkpoint(run_dir).join("state.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_is_read_from_the_state_file_and_a_bad_one_is_named() {
        let dir = tempfile::tempdir().unwrap();
        assert!(learner_progress(dir.path()).unwrap_err().contains("cannot read"));
        std::fs::create_dir_all(learner_checkpoint(dir.path())).unwrap();
        let state = learner_checkpoint(dir.path()).join("state.json");
        std::fs::write(&state, r#"{"iteration": 4, "skill_version": 3, "updates": 9}"#).unwrap();
        assert_eq!(learner_progress(dir.path()).unwrap(), LearnerProgress { iteration: 4, skill_version: 3 });
        std::fs::write(&state, r#"{"iteration": "four"}"#).unwrap();
        assert!(learner_progress(dir.path()).unwrap_err().contains("state.json"));
    }
}

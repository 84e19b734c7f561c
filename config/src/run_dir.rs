//! A `sisl run` directory's layout, spelled in one place: [`RunDir`] names every file that more than one role or command reads, and the learner checkpoint's files a resumed skill-trainer starts from.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Which pass of a run wrote a file: the run itself, or a `sisl meta-test` rerun of its meta-test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    Run,
    MetaTest,
}

impl Pass {
    fn name(self, stem: &str, ext: &str) -> String {
        match self {
            Pass::Run => format!("{stem}.{ext}"),
            Pass::MetaTest => format!("{stem}-meta-test.{ext}"),
        }
    }
}

/// A run directory (`runs/{world}__{algo}__{seed}__{time}/` or `--out`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir(PathBuf);

impl RunDir {
    pub fn new(path: impl Into<PathBuf>) -> Self {
        RunDir(path.into())
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    /// `config.toml`: the resolved config every role reads.
    pub fn config(&self) -> PathBuf {
        self.0.join("config.toml")
    }

    /// `episodes/{phase}.npz` (or `{phase}-meta-test.npz`): the episodes an evaluation pass recorded.
    pub fn recorded_episodes(&self, pass: Pass, phase: &str) -> PathBuf {
        self.0.join("episodes").join(pass.name(phase, "npz"))
    }

    /// The recorded final evaluation of a pass: at the mean skill where the run scored it, else sampled;
    /// `None` before the final evaluation (or with `meta_test.eval_episodes = 0`).
    pub fn final_episodes(&self, pass: Pass) -> Option<PathBuf> {
        ["eval_mean", "eval"].map(|phase| self.recorded_episodes(pass, phase)).into_iter().find(|f| f.exists())
    }

    /// `run.json`: how the run was launched (`RunInfo`).
    pub fn info(&self) -> PathBuf {
        self.0.join("run.json")
    }

    /// `summary.json` (or `summary-meta-test.json`): the final numbers; present once a pass is complete.
    pub fn summary(&self, pass: Pass) -> PathBuf {
        self.0.join(pass.name("summary", "json"))
    }

    /// `resources.csv`: one row per launch of the roles (`run`, `resume`, `meta-test`): its wall
    /// seconds and the CPU seconds of all its role processes (learner, actors, skill-trainer).
    pub fn resources(&self) -> PathBuf {
        self.0.join("resources.csv")
    }

    /// `metrics.csv` (or `metrics-meta-test.csv`): one row per iteration and phase.
    pub fn metrics(&self, pass: Pass) -> PathBuf {
        self.0.join(pass.name("metrics", "csv"))
    }

    /// `returns.csv` (or `returns-meta-test.csv`): every episode.
    pub fn returns(&self, pass: Pass) -> PathBuf {
        self.0.join(pass.name("returns", "csv"))
    }

    /// The learner checkpoint's directory.
    pub fn learner_checkpoint(&self) -> PathBuf {
        learner_checkpoint(&self.0)
    }

    /// The learner checkpoint's `state.json`, written last: a checkpoint exists once it does.
    pub fn learner_state(&self) -> PathBuf {
        self.learner_checkpoint().join("state.json")
    }

    /// SISL: the skill-trainer's refined skills (a skill run directory), the newest published version.
    pub fn refined_skills(&self) -> PathBuf {
        self.0.join("skills")
    }

    /// SISL: every version of the skills the skill-trainer published, `v{version:04}.bpk` (version 1 the
    /// pre-trained skills), for `sisl skills-evolution` and `sisl tsne`.
    pub fn skill_versions(&self) -> PathBuf {
        self.refined_skills().join("versions")
    }

    /// The published skill versions kept in the run, `(version, file)` in version order.
    pub fn skill_version_files(&self) -> Vec<(u64, PathBuf)> {
        let Ok(entries) = std::fs::read_dir(self.skill_versions()) else { return Vec::new() };
        let mut found: Vec<(u64, PathBuf)> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                let name = e.file_name();
                let v = name.to_str()?.strip_prefix('v')?.strip_suffix(".bpk")?.parse().ok()?;
                Some((v, e.path()))
            })
            .collect();
        found.sort();
        found
    }

    /// SISL: the episode ids of one role's `B_on` copies at the end of meta-training.
    pub fn online_digest(&self, role: &str) -> PathBuf {
        self.0.join(format!("online-{role}.json"))
    }

    /// SISL: the skill-trainer's refinement rows (β, Ḡ_on, Ḡ_off, losses, skill version).
    pub fn skills_online(&self) -> PathBuf {
        self.0.join("skills-online.csv")
    }
}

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
pub fn learner_progress(run_dir: &Path) -> Result<LearnerProgress, crate::ConfigError> {
    let path = learner_checkpoint(run_dir).join("state.json");
    let text = std::fs::read_to_string(&path).map_err(|e| crate::ConfigError(format!("cannot read {}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| crate::ConfigError(format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_spelled_once() {
        let d = RunDir::new("r");
        assert_eq!(d.metrics(Pass::Run), Path::new("r/metrics.csv"));
        assert_eq!(d.summary(Pass::MetaTest), Path::new("r/summary-meta-test.json"));
        assert_eq!(d.learner_state(), Path::new("r/checkpoints/learner/state.json"));
        assert_eq!(d.online_digest("learner"), Path::new("r/online-learner.json"));
    }

    #[test]
    fn progress_is_read_from_the_state_file_and_a_bad_one_is_named() {
        let dir = tempfile::tempdir().unwrap();
        assert!(learner_progress(dir.path()).unwrap_err().0.contains("cannot read"));
        std::fs::create_dir_all(learner_checkpoint(dir.path())).unwrap();
        let state = learner_checkpoint(dir.path()).join("state.json");
        std::fs::write(&state, r#"{"iteration": 4, "skill_version": 3, "updates": 9}"#).unwrap();
        assert_eq!(learner_progress(dir.path()).unwrap(), LearnerProgress { iteration: 4, skill_version: 3 });
        std::fs::write(&state, r#"{"iteration": "four"}"#).unwrap();
        assert!(learner_progress(dir.path()).unwrap_err().0.contains("state.json"));
    }
}

//! A run's recorded episodes (`RUN_DIR/episodes/{pass}.npz`): the observations of one episode per task of an evaluation pass, with its task, return and outcome, for `sisl episode --run` to draw.

use std::io::Cursor;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::npz::{NpzReader, NpzWriter};
use crate::EnvError;

/// What is known of one recorded episode besides its observations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeInfo {
    /// Index in the pass's task set.
    pub task: usize,
    pub ret: f32,
    /// Ended by reaching the task's goal (not by the time limit).
    pub success: bool,
    /// Env steps (the observations are one more).
    pub steps: usize,
}

/// One pass's recorded episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedEpisodes {
    /// The world's name (a file is drawn only by a config of the same world).
    pub world: String,
    /// The pass, e.g. `eval` or `eval_mean`; the task set, e.g. `test`.
    pub pass: String,
    pub task_set: String,
    /// Who acted, e.g. `simpl`, and its meta-test iteration.
    pub algo: String,
    pub iteration: usize,
    pub obs_dim: usize,
    pub episodes: Vec<(EpisodeInfo, Vec<f32>)>,
}

#[derive(Serialize, Deserialize)]
struct Metadata {
    world: String,
    pass: String,
    task_set: String,
    algo: String,
    iteration: usize,
    obs_dim: usize,
    episodes: Vec<EpisodeInfo>,
}

impl RecordedEpisodes {
    /// The archive's bytes: `metadata` (JSON) and `episode{i}` (steps + 1, obs_dim) per episode.
    pub fn to_bytes(&self, path: &Path) -> Result<Vec<u8>, EnvError> {
        let mut w = NpzWriter::new(Cursor::new(Vec::new()), path);
        for (i, (info, obs)) in self.episodes.iter().enumerate() {
            if obs.len() != (info.steps + 1) * self.obs_dim {
                return Err(EnvError::malformed(
                    path,
                    format!("episode {i} holds {} values, not {} steps + 1 of {}", obs.len(), info.steps, self.obs_dim),
                ));
            }
            w.add_f32(&format!("episode{i}"), &[info.steps + 1, self.obs_dim], obs)?;
        }
        let meta = Metadata {
            world: self.world.clone(),
            pass: self.pass.clone(),
            task_set: self.task_set.clone(),
            algo: self.algo.clone(),
            iteration: self.iteration,
            obs_dim: self.obs_dim,
            episodes: self.episodes.iter().map(|(info, _)| info.clone()).collect(),
        };
        let text = serde_json::to_string(&meta).map_err(|e| EnvError::malformed(path, e.to_string()))?;
        w.add_str("metadata", &text)?;
        Ok(w.finish()?.into_inner())
    }

    /// Reads and checks a file written by [`RecordedEpisodes::to_bytes`].
    pub fn read(path: &Path) -> Result<Self, EnvError> {
        let mut r = NpzReader::open(path)?;
        let text = r.string("metadata")?;
        let meta: Metadata =
            serde_json::from_str(&text).map_err(|e| EnvError::malformed(path, format!("'metadata' is not a recorded pass ({e})")))?;
        let mut episodes = Vec::with_capacity(meta.episodes.len());
        for (i, info) in meta.episodes.into_iter().enumerate() {
            let (shape, obs) = r.f32(&format!("episode{i}"))?;
            if shape != [info.steps + 1, meta.obs_dim] {
                return Err(EnvError::malformed(
                    path,
                    format!("episode{i} has shape {shape:?}, its metadata says ({}, {})", info.steps + 1, meta.obs_dim),
                ));
            }
            episodes.push((info, obs));
        }
        Ok(RecordedEpisodes {
            world: meta.world,
            pass: meta.pass,
            task_set: meta.task_set,
            algo: meta.algo,
            iteration: meta.iteration,
            obs_dim: meta.obs_dim,
            episodes,
        })
    }

    /// The recorded episode of `task`, if the pass holds one.
    pub fn of_task(&self, task: usize) -> Option<&(EpisodeInfo, Vec<f32>)> {
        self.episodes.iter().find(|(info, _)| info.task == task)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pass() -> RecordedEpisodes {
        let info = |task, steps| EpisodeInfo { task, ret: 1.0, success: true, steps };
        RecordedEpisodes {
            world: "antmaze".into(),
            pass: "eval_mean".into(),
            task_set: "test".into(),
            algo: "simpl".into(),
            iteration: 20,
            obs_dim: 2,
            episodes: vec![(info(0, 1), vec![0.0, 1.0, 2.0, 3.0]), (info(3, 0), vec![5.0, 6.0])],
        }
    }

    #[test]
    fn a_pass_round_trips_and_finds_its_tasks() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("eval_mean.npz");
        let p = pass();
        std::fs::write(&path, p.to_bytes(&path).unwrap()).unwrap();
        let back = RecordedEpisodes::read(&path).unwrap();
        assert_eq!(back, p);
        assert_eq!(back.of_task(3).unwrap().1, vec![5.0, 6.0]);
        assert!(back.of_task(1).is_none());
    }

    #[test]
    fn observations_that_disagree_with_the_steps_are_refused() {
        let mut p = pass();
        p.episodes[1].0.steps = 4;
        let err = p.to_bytes(Path::new("x.npz")).unwrap_err().to_string();
        assert!(err.contains("episode 1 holds 2 values"), "{err}");
    }
}

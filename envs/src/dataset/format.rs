//! The offline dataset in memory and on disk: N-row arrays of a reward-free `.npz` file, written atomically and read back validated.

use std::io::{BufWriter, Write};
use std::ops::Range;
use std::path::Path;

use super::npz::{NpzReader, NpzWriter};
use crate::EnvError;
use sisl_core::atomic_file::AtomicFile;

/// Reward-free transitions, row-major, episodes stored contiguously.
///
/// An episode ends at a row whose `terminals` (goal reached) or `timeouts` (time limit, or the
/// end of a pair's budget) flag is set; the last row always ends one. No rewards are stored.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineDataset {
    pub obs_dim: usize,
    pub act_dim: usize,
    /// `[N, obs_dim]`
    pub observations: Vec<f32>,
    /// `[N, act_dim]`, the executed (noisy, clipped) actions.
    pub actions: Vec<f32>,
    /// `[N, obs_dim]`
    pub next_observations: Vec<f32>,
    /// `[N]`
    pub terminals: Vec<bool>,
    /// `[N]`
    pub timeouts: Vec<bool>,
    /// World, noise model, seed, sizes, oracle statistics, version.
    pub metadata: serde_json::Value,
    /// The simulator's true state at each row's observation, for worlds whose observation is not
    /// it (the kitchen: D4RL's `infos/qpos`, `infos/qvel`).
    pub states: Option<SimulatorStates>,
}

/// `[N, nq]` positions and `[N, nv]` velocities in MuJoCo's layout, float64.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimulatorStates {
    pub nq: usize,
    pub nv: usize,
    pub qpos: Vec<f64>,
    pub qvel: Vec<f64>,
}

/// The member names of the `.npz` file.
pub const ARRAYS: [&str; 6] = ["observations", "actions", "next_observations", "terminals", "timeouts", "metadata"];

impl OfflineDataset {
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.terminals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.terminals.is_empty()
    }

    /// Row ranges of the episodes, in order.
    pub fn episodes(&self) -> Vec<Range<usize>> {
        let mut out = Vec::new();
        let mut start = 0;
        for i in 0..self.len() {
            if self.terminals[i] || self.timeouts[i] {
                out.push(start..i + 1);
                start = i + 1;
            }
        }
        out
    }

    /// Checks shapes, finiteness and episode structure; `path` names the file in errors.
    pub fn validate(&self, path: &Path) -> Result<(), EnvError> {
        let bad = |m: String| Err(EnvError::malformed(path, m));
        let n = self.len();
        if n == 0 {
            return bad("the dataset holds no transitions".into());
        }
        if self.obs_dim == 0 || self.act_dim == 0 {
            return bad("observation and action dimensions must be at least 1".into());
        }
        for (name, len, dim) in [
            ("observations", self.observations.len(), self.obs_dim),
            ("actions", self.actions.len(), self.act_dim),
            ("next_observations", self.next_observations.len(), self.obs_dim),
            ("timeouts", self.timeouts.len(), 1),
        ] {
            if len != n * dim {
                return bad(format!("'{name}' has {} rows, 'terminals' has {n}", len / dim));
            }
        }
        for (name, data) in
            [("observations", &self.observations), ("actions", &self.actions), ("next_observations", &self.next_observations)]
        {
            if let Some(i) = data.iter().position(|x| !x.is_finite()) {
                return bad(format!(
                    "'{name}' row {} holds a non-finite value",
                    i / if name == "actions" { self.act_dim } else { self.obs_dim }
                ));
            }
        }
        if let Some(i) = (0..n).find(|&i| self.terminals[i] && self.timeouts[i]) {
            return bad(format!("row {i} is both terminal and timeout"));
        }
        if !(self.terminals[n - 1] || self.timeouts[n - 1]) {
            return bad("the last row does not end an episode".into());
        }
        let d = self.obs_dim;
        for i in 0..n - 1 {
            let ends = self.terminals[i] || self.timeouts[i];
            if !ends && self.next_observations[i * d..(i + 1) * d] != self.observations[(i + 1) * d..(i + 2) * d] {
                return bad(format!("row {i}: next_observations differs from the next row's observations inside an episode"));
            }
        }
        if !self.metadata.is_object() {
            return bad("'metadata' is not a JSON object".into());
        }
        Ok(())
    }

    /// Writes the `.npz` file atomically: nothing appears at `path` unless the whole file was written.
    pub fn write_npz(&self, path: &Path) -> Result<(), EnvError> {
        self.write_into(AtomicFile::create(path)?, path)
    }

    /// Writes into an output prepared earlier (so an unwritable path fails before the work), then commits it.
    pub fn write_into(&self, mut out: AtomicFile, path: &Path) -> Result<(), EnvError> {
        let n = self.len();
        {
            let mut w = NpzWriter::new(BufWriter::new(out.file()), path);
            w.add_f32("observations", &[n, self.obs_dim], &self.observations)?;
            w.add_f32("actions", &[n, self.act_dim], &self.actions)?;
            w.add_f32("next_observations", &[n, self.obs_dim], &self.next_observations)?;
            w.add_bool("terminals", &self.terminals)?;
            w.add_bool("timeouts", &self.timeouts)?;
            w.add_str("metadata", &self.metadata.to_string())?;
            if let Some(st) = &self.states {
                w.add_f64("infos/qpos", &[n, st.nq], &st.qpos)?;
                w.add_f64("infos/qvel", &[n, st.nv], &st.qvel)?;
            }
            w.finish()?.flush().map_err(|source| EnvError::Write { path: path.into(), source })?;
        }
        Ok(out.commit()?)
    }

    /// Reads and validates a dataset written by [`OfflineDataset::write_npz`] (or by numpy with the same arrays).
    pub fn read_npz(path: &Path) -> Result<Self, EnvError> {
        let mut r = NpzReader::open(path)?;
        let (obs_shape, observations) = r.f32("observations")?;
        let (act_shape, actions) = r.f32("actions")?;
        let (next_shape, next_observations) = r.f32("next_observations")?;
        let terminals = r.bools("terminals")?;
        let timeouts = r.bools("timeouts")?;
        let text = r.string("metadata")?;
        let metadata = serde_json::from_str(&text).map_err(|e| EnvError::malformed(path, format!("'metadata' is not JSON ({e})")))?;
        for (name, shape) in [("observations", &obs_shape), ("actions", &act_shape), ("next_observations", &next_shape)] {
            if shape.len() != 2 {
                return Err(EnvError::malformed(path, format!("'{name}' must be 2-D, has shape {shape:?}")));
            }
        }
        if next_shape != obs_shape {
            return Err(EnvError::malformed(path, format!("'next_observations' has shape {next_shape:?}, 'observations' {obs_shape:?}")));
        }
        let states = if r.names().iter().any(|n| n == "infos/qpos") {
            let (qs, qpos) = r.f64("infos/qpos")?;
            let (vs, qvel) = r.f64("infos/qvel")?;
            if qs.len() != 2 || vs.len() != 2 || qs[0] != terminals.len() || vs[0] != terminals.len() {
                let rows = terminals.len();
                return Err(EnvError::malformed(path, format!("'infos/qpos' {qs:?} and 'infos/qvel' {vs:?} must have {rows} rows")));
            }
            Some(SimulatorStates { nq: qs[1], nv: vs[1], qpos, qvel })
        } else {
            None
        };
        let dataset = OfflineDataset {
            states,
            obs_dim: obs_shape[1],
            act_dim: act_shape[1],
            observations,
            actions,
            next_observations,
            terminals,
            timeouts,
            metadata,
        };
        dataset.validate(path)?;
        Ok(dataset)
    }
}

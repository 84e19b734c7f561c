//! The `Expert` trait: a scripted controller that produces a world's offline data.

use crate::{EnvError, TaskSet};
use sisl_core::rng::SislRng;

/// A scripted expert for one world.
///
/// Call protocol: after each `Env::reset`, `begin(set, task, obs, rng)` plans the episode;
/// then `act(obs, out)` once per step with the observation the env reports (after `observe_state`
/// where the world reports its true state).
pub trait Expert {
    /// Plans an episode of `task` of `set` from observation `obs`; `rng` drives any plan noise.
    fn begin(&mut self, set: TaskSet, task: usize, obs: &[f32], rng: &mut SislRng) -> Result<(), EnvError>;
    /// The simulator's true state before the next `act`, for an expert that plans on it (called
    /// only for worlds whose env reports one, see `Env::simulator_state`).
    fn observe_state(&mut self, _qpos: &[f64], _qvel: &[f64]) {}
    /// Writes the action for `obs` into `out` (within the action bounds).
    fn act(&mut self, obs: &[f32], out: &mut [f32]);
    /// After `act`: the episode so far is to be thrown away and collected again (the office's script ran
    /// out of sub-policies before the env ended the episode, which SISL's `rollout_office` re-collects).
    fn discard_episode(&self) -> bool {
        false
    }
}

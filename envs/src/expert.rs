//! The `Expert` trait: a scripted controller that produces a world's offline data.

use crate::{EnvError, TaskSet};
use sisl_core::rng::SislRng;

/// A scripted expert for one world.
///
/// Call protocol: after each `Env::reset`, `begin(set, task, obs, rng)` plans the episode;
/// then `act(obs, out)` once per step with the observation the env reports.
pub trait Expert {
    /// Plans an episode of `task` of `set` from observation `obs`; `rng` drives any plan noise.
    fn begin(&mut self, set: TaskSet, task: usize, obs: &[f32], rng: &mut SislRng) -> Result<(), EnvError>;
    /// Writes the action for `obs` into `out` (within the action bounds).
    fn act(&mut self, obs: &[f32], out: &mut [f32]);
}

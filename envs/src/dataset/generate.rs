//! Collecting an offline dataset: the world's expert under a noise model, the budget split evenly over the offline pairs, pairs run in parallel.

use std::sync::atomic::{AtomicUsize, Ordering};

use rand::Rng;
use serde::Serialize;

use super::OfflineDataset;
use super::format::SimulatorStates;
use crate::world::LoadedWorld;
use crate::{EnvError, NoiseModel, TaskSet};
use sisl_core::rng::seeded;

/// What to collect.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerateOptions {
    pub noise: NoiseModel,
    /// Total transitions, split evenly over the offline pairs (the first `N mod pairs` get one more).
    pub transitions: usize,
    pub seed: u64,
    /// Worker threads; the bytes produced do not depend on it.
    pub threads: usize,
}

/// How the expert did, over the episodes that ended by success or time limit (episodes cut by
/// the budget are counted apart).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CollectionStats {
    pub episodes: usize,
    pub successes: usize,
    pub timeouts: usize,
    pub budget_cut: usize,
    /// Episodes thrown away and collected again because the expert's script ran out before the env
    /// ended them (the office's rule; see `Expert::discard_episode`).
    pub discarded: usize,
    /// Mean length of the episodes that ended by success or time limit.
    pub mean_episode_length: f64,
    /// successes / (successes + timeouts)
    pub success_rate: f64,
    /// Mean return of the episodes that ended by success or time limit (the env's reward, which the
    /// dataset does not store: a summary of its quality, as the appendix's "medium" is described).
    pub mean_return: f64,
}

#[derive(Default)]
struct PairRows {
    observations: Vec<f32>,
    actions: Vec<f32>,
    next_observations: Vec<f32>,
    terminals: Vec<bool>,
    timeouts: Vec<bool>,
    stats: CollectionStats,
    complete_steps: usize,
    complete_return: f64,
    /// The true state at each row's observation, where the env reports it.
    states: Option<SimulatorStates>,
}

/// Discarded episodes in a row on one offline task that make the collection give up.
const MAX_DISCARDS_IN_A_ROW: usize = 200;

impl PairRows {
    /// Drops every row from `start` on (an episode thrown away).
    fn truncate(&mut self, start: usize, od: usize, ad: usize) {
        self.observations.truncate(start * od);
        self.actions.truncate(start * ad);
        self.next_observations.truncate(start * od);
        self.terminals.truncate(start);
        self.timeouts.truncate(start);
        if let Some(st) = &mut self.states {
            st.qpos.truncate(start * st.nq);
            st.qvel.truncate(start * st.nv);
        }
    }
}

fn collect_pair(
    world: &LoadedWorld,
    pair: usize,
    budget: usize,
    opts: &GenerateOptions,
    progress: &AtomicUsize,
) -> Result<PairRows, EnvError> {
    let spec = world.spec().clone();
    let (od, ad) = (spec.obs_dim, spec.act_dim);
    let mut env = world.make_env();
    let mut expert = world.make_expert();
    let mut rng = seeded(opts.seed, pair as u64);
    let mut rows = PairRows {
        observations: Vec::with_capacity(budget * od),
        actions: Vec::with_capacity(budget * ad),
        next_observations: Vec::with_capacity(budget * od),
        terminals: Vec::with_capacity(budget),
        timeouts: Vec::with_capacity(budget),
        ..PairRows::default()
    };
    let mut action = vec![0.0f32; ad];
    let mut discarded_in_a_row = 0;
    while rows.terminals.len() < budget {
        env.reset(TaskSet::Offline, pair, rng.next_u64())?;
        expert.begin(TaskSet::Offline, pair, env.observation(), &mut rng)?;
        let mut noise = opts.noise.episode(spec.max_steps, &mut rng);
        let (start, mut episode_return) = (rows.terminals.len(), 0.0);
        loop {
            let obs = env.observation();
            rows.observations.extend_from_slice(obs);
            if let Some((qpos, qvel)) = env.simulator_state() {
                expert.observe_state(&qpos, &qvel);
                let st = rows.states.get_or_insert_with(|| SimulatorStates { nq: qpos.len(), nv: qvel.len(), ..Default::default() });
                st.qpos.extend_from_slice(&qpos);
                st.qvel.extend_from_slice(&qvel);
            }
            expert.act(obs, &mut action);
            if expert.discard_episode() {
                rows.truncate(start, od, ad);
                rows.stats.discarded += 1;
                discarded_in_a_row += 1;
                if discarded_in_a_row == MAX_DISCARDS_IN_A_ROW {
                    return Err(EnvError::setting(
                        "expert",
                        format!(
                            "the expert ran out of its script before the env ended {MAX_DISCARDS_IN_A_ROW} episodes in a row on offline task {pair}"
                        ),
                    ));
                }
                break;
            }
            noise.apply(&mut action, &spec.act_low, &spec.act_high, &mut rng);
            let step = env.step(&action);
            episode_return += f64::from(step.reward);
            rows.actions.extend_from_slice(&action);
            rows.next_observations.extend_from_slice(env.observation());
            let cut = !step.done() && rows.terminals.len() + 1 == budget;
            rows.terminals.push(step.terminated);
            rows.timeouts.push(step.truncated || cut);
            if step.done() || cut {
                let s = &mut rows.stats;
                s.episodes += 1;
                if step.done() {
                    s.successes += usize::from(step.terminated);
                    s.timeouts += usize::from(step.truncated);
                    rows.complete_steps += env.elapsed_steps();
                    rows.complete_return += episode_return;
                } else {
                    s.budget_cut += 1;
                }
                discarded_in_a_row = 0;
                break;
            }
        }
        progress.fetch_add(rows.terminals.len() - start, Ordering::Relaxed);
    }
    Ok(rows)
}

/// Collects `opts.transitions` transitions on the world's offline pairs. `progress` counts the
/// transitions done so far (updated once per episode), for a progress bar.
pub fn generate(
    world: &LoadedWorld,
    opts: &GenerateOptions,
    progress: &AtomicUsize,
) -> Result<(OfflineDataset, CollectionStats), EnvError> {
    let pairs = world.num_tasks(TaskSet::Offline);
    if pairs == 0 {
        return Err(EnvError::setting("offline pairs", "the world has no offline pairs"));
    }
    if opts.transitions == 0 {
        return Err(EnvError::setting("transitions", "must be at least 1"));
    }
    let budget = |p: usize| opts.transitions / pairs + usize::from(p < opts.transitions % pairs);
    let threads = opts.threads.clamp(1, pairs);
    let results: Vec<Result<PairRows, EnvError>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    (t..pairs)
                        .step_by(threads)
                        .filter(|&p| budget(p) > 0)
                        .map(|p| (p, collect_pair(world, p, budget(p), opts, progress)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut by_pair: Vec<(usize, Result<PairRows, EnvError>)> =
            workers.into_iter().flat_map(|w| w.join().expect("a collection thread panicked")).collect();
        by_pair.sort_by_key(|(p, _)| *p);
        by_pair.into_iter().map(|(_, r)| r).collect()
    });
    let spec = world.spec();
    let mut ds = OfflineDataset {
        obs_dim: spec.obs_dim,
        act_dim: spec.act_dim,
        observations: Vec::with_capacity(opts.transitions * spec.obs_dim),
        actions: Vec::with_capacity(opts.transitions * spec.act_dim),
        next_observations: Vec::with_capacity(opts.transitions * spec.obs_dim),
        terminals: Vec::with_capacity(opts.transitions),
        timeouts: Vec::with_capacity(opts.transitions),
        metadata: serde_json::Value::Null,
        states: None,
    };
    let mut stats = CollectionStats::default();
    let (mut complete_steps, mut complete_return) = (0, 0.0);
    for r in results {
        let r = r?;
        ds.observations.extend(r.observations);
        ds.actions.extend(r.actions);
        ds.next_observations.extend(r.next_observations);
        ds.terminals.extend(r.terminals);
        ds.timeouts.extend(r.timeouts);
        if let Some(st) = r.states {
            let all = ds.states.get_or_insert_with(|| SimulatorStates { nq: st.nq, nv: st.nv, ..Default::default() });
            all.qpos.extend(st.qpos);
            all.qvel.extend(st.qvel);
        }
        stats.episodes += r.stats.episodes;
        stats.successes += r.stats.successes;
        stats.timeouts += r.stats.timeouts;
        stats.budget_cut += r.stats.budget_cut;
        stats.discarded += r.stats.discarded;
        complete_steps += r.complete_steps;
        complete_return += r.complete_return;
    }
    let complete = stats.successes + stats.timeouts;
    if complete > 0 {
        stats.mean_episode_length = complete_steps as f64 / complete as f64;
        stats.success_rate = stats.successes as f64 / complete as f64;
        stats.mean_return = complete_return / complete as f64;
    }
    ds.metadata = serde_json::json!({
        "format": "sisl-offline-dataset/1",
        "world": world.name(),
        "noise": opts.noise,
        "seed": opts.seed,
        "transitions": ds.len(),
        "episodes": stats.episodes,
        "offline_pairs": pairs,
        "oracle": stats,
        "obs_dim": spec.obs_dim,
        "act_dim": spec.act_dim,
        "world_config": world.config_json(),
        "sisl_version": env!("CARGO_PKG_VERSION"),
    });
    Ok((ds, stats))
}

//! After the last fine-tuning iteration: `meta_test.eval_episodes` more episodes per test task under each task's final policy, with no updates, logged as `phase = eval`.
//!
//! The fine-tuning iterations run one episode per task, so with binary successes on 10 test goals
//! the last iteration's return moves in steps of 0.1; these episodes measure the same final
//! policies (sampled as in fine-tuning) from `eval_episodes` times as many episodes.

use anyhow::Context;
use sisl_config::run_dir::RunDir;
use sisl_core::atomic_file::write_atomic;
use sisl_envs::dataset::{EpisodeInfo, RecordedEpisodes};

use crate::clock::{Clock, IterationLog};
use crate::report::UpdateMetrics;
use crate::test_agents::{PolicyService, publish_task_policies, test_order, work_order};

/// What the evaluation measured: the mean return over all its episodes and how many there were.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FinalEval {
    pub mean_return: f64,
    pub episodes: usize,
}

/// What meta-test measured: the last fine-tuning iteration's mean return (one episode per task)
/// and the final evaluation, sampled and at each skill's mean, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestOutcome {
    pub final_return: f64,
    pub eval: Option<FinalEval>,
    pub eval_mean: Option<FinalEval>,
}

/// How an evaluation pass runs: episodes per task, sampled or at the policy's mean, and the
/// `metrics.csv` row it is logged as.
#[derive(Debug, Clone, Copy)]
pub struct EvalPass<'a> {
    pub per_task: usize,
    pub stochastic: bool,
    pub phase: &'a str,
    pub iteration: usize,
    /// The work order's iteration number (the final evaluation's own, so actors do not take its
    /// episodes for the last fine-tuning order's).
    pub order_iteration: u32,
    /// Draw the episodes' seeds from this stream of the run's seed, not the clock's: a pass in the
    /// middle of meta-test then leaves every later draw as it would be without it.
    pub own_stream: Option<u64>,
    /// Keep the first episode of each task in `RUN_DIR/episodes/{phase}.npz` (for `sisl episode --run`).
    pub record: bool,
}

/// The random stream of the mean-skill pass after fine-tuning iteration i is this plus i.
pub const MEAN_SKILL_STREAM: u64 = 0x7e57_0000;

/// Publishes `weights[task]` on slot `1 + task`, runs `pass.per_task` episodes per task with
/// latent `latents[task]`, logs them as one row and returns their mean; `beta` is the encoder's
/// β, for the metrics row.
pub fn evaluate(
    l: &mut Clock,
    service: PolicyService,
    (weights, latents): (&[Vec<u8>], &[Vec<f32>]),
    pass: EvalPass,
    beta: f64,
) -> anyhow::Result<FinalEval> {
    let _span = tracing::info_span!("evaluate", phase = pass.phase, episodes = pass.per_task * weights.len()).entered();
    let version = publish_task_policies(l, service, weights)?;
    let mut episodes = Vec::with_capacity(pass.per_task * weights.len());
    // The orders draw their seeds from the clock's stream: lend it the pass's own for them.
    let clock_rng = pass.own_stream.map(|stream| std::mem::replace(&mut l.rng, sisl_core::rng::seeded(l.config.run.seed, stream)));
    for (task, latent) in latents.iter().enumerate().take(weights.len()) {
        for _ in 0..pass.per_task {
            episodes.push(test_order(l, service, task, latent.clone(), pass.stochastic));
        }
    }
    if let Some(rng) = clock_rng {
        l.rng = rng;
    }
    l.record_observations = pass.record;
    let collected = l.collect_in_order(work_order(l, service, pass.order_iteration, version, episodes));
    l.record_observations = false;
    let (collected, mut arrived) = collected?;
    if pass.record {
        record(l, &pass, &mut arrived)?;
    }
    let results: Vec<_> = arrived.into_iter().map(|a| a.result).collect();
    let log = IterationLog { updates: 0, collected, update_s: 0.0, beta };
    l.log(pass.phase, pass.iteration, &results, &UpdateMetrics::default(), log)?;
    let mean_return = results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len().max(1) as f64;
    Ok(FinalEval { mean_return, episodes: results.len() })
}

/// Writes the first arrived episode of each task of `pass` to `RUN_DIR/episodes/{phase}.npz`.
fn record(l: &Clock, pass: &EvalPass, arrived: &mut [crate::clock::Arrived]) -> anyhow::Result<()> {
    let obs_dim = l.dims.state;
    let mut episodes: Vec<(EpisodeInfo, Vec<f32>)> = Vec::new();
    for a in arrived {
        let task = a.result.task as usize;
        if a.observations.is_empty() || episodes.iter().any(|(info, _)| info.task == task) {
            continue;
        }
        let steps = a.observations.len() / obs_dim - 1;
        episodes.push((EpisodeInfo { task, ret: a.result.ret, success: a.result.success, steps }, std::mem::take(&mut a.observations)));
    }
    let recorded = RecordedEpisodes {
        world: l.config.world.name().into(),
        pass: pass.phase.into(),
        task_set: "test".into(),
        algo: l.config.run.algo.name().into(),
        iteration: pass.iteration,
        obs_dim,
        episodes,
    };
    let path = RunDir::new(&l.run_dir).recorded_episodes(l.pass, pass.phase);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let bytes = recorded.to_bytes(&path)?;
    write_atomic(&path, &bytes).with_context(|| format!("writing {}", path.display()))
}

/// After the last of `iteration` fine-tuning iterations: `eval_episodes` episodes per task under
/// each final policy, sampled (`phase = eval`) and, with `deterministic_eval`, at each skill's
/// mean (`phase = eval_mean`); `None` where `eval_episodes` is 0.
pub fn final_eval(
    l: &mut Clock,
    service: PolicyService,
    policies: (&[Vec<u8>], &[Vec<f32>]),
    iteration: usize,
    beta: f64,
) -> anyhow::Result<(Option<FinalEval>, Option<FinalEval>)> {
    let mt = &l.config.meta_test;
    let (per_task, deterministic) = (mt.eval_episodes, mt.deterministic_eval);
    if per_task == 0 || policies.0.is_empty() {
        return Ok((None, None));
    }
    let order_iteration = iteration as u32 + 1;
    let pass = EvalPass { per_task, stochastic: true, phase: "eval", iteration, order_iteration, own_stream: None, record: true };
    let sampled = evaluate(l, service, policies, pass, beta)?;
    let mean = if deterministic {
        let pass = EvalPass { stochastic: false, phase: "eval_mean", order_iteration: order_iteration + 1, ..pass };
        Some(evaluate(l, service, policies, pass, beta)?)
    } else {
        None
    };
    Ok((Some(sampled), mean))
}

//! After the last fine-tuning iteration: `meta_test.eval_episodes` more episodes per test task under each task's final policy, with no updates, logged as `phase = eval`.
//!
//! The fine-tuning iterations run one episode per task, so with binary successes on 10 test goals
//! the last iteration's return moves in steps of 0.1; these episodes measure the same final
//! policies (sampled as in fine-tuning) from `eval_episodes` times as many episodes.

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
/// and the final evaluation, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestOutcome {
    pub final_return: f64,
    pub eval: Option<FinalEval>,
}

/// Publishes `weights[task]` on slot `1 + task`, runs `eval_episodes` episodes per task with
/// latent `latents[task]`, logs them as one `eval` row at `iteration` and returns their mean
/// (`None` when `eval_episodes` is 0); `beta` is the encoder's β, for the metrics row.
pub fn final_eval(
    l: &mut Clock,
    service: PolicyService,
    weights: &[Vec<u8>],
    latents: &[Vec<f32>],
    iteration: usize,
    beta: f64,
) -> anyhow::Result<Option<FinalEval>> {
    let per_task = l.config.meta_test.eval_episodes;
    if per_task == 0 || weights.is_empty() {
        return Ok(None);
    }
    let _span = tracing::info_span!("final_eval", episodes = per_task * weights.len()).entered();
    let version = publish_task_policies(l, service, weights)?;
    let mut episodes = Vec::with_capacity(per_task * weights.len());
    for (task, latent) in latents.iter().enumerate().take(weights.len()) {
        for _ in 0..per_task {
            episodes.push(test_order(l, service, task, latent.clone()));
        }
    }
    // Its own iteration number, so actors do not take its episodes for the last fine-tuning order's.
    let (collected, arrived) = l.collect_in_order(work_order(l, service, iteration as u32 + 1, version, episodes))?;
    let results: Vec<_> = arrived.into_iter().map(|a| a.result).collect();
    l.log("eval", iteration, &results, &UpdateMetrics::default(), IterationLog { updates: 0, collected, update_s: 0.0, beta })?;
    let mean_return = results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len().max(1) as f64;
    Ok(Some(FinalEval { mean_return, episodes: results.len() }))
}

//! After the last fine-tuning iteration: `meta_test.eval_episodes` more episodes per test task under each task's final policy, with no updates, logged as `phase = eval`.
//!
//! The fine-tuning iterations run one episode per task, so with binary successes on 10 test goals
//! the last iteration's return moves in steps of 0.1; these episodes measure the same final
//! policies (sampled as in fine-tuning) from `eval_episodes` times as many episodes.

use sisl_protocol::{PolicyKind, WorkOrder};

use crate::learner::Learner;
use crate::report::UpdateMetrics;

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

/// Which policy service the final policies go out on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyService {
    /// π_h over skills (SPiRL, SiMPL, SISL).
    High,
    /// Flat π(a | s[, e]) on the π_imp service (SAC, PEARL).
    Flat,
}

/// Publishes each test task's policy `weights[task]` on slot `1 + task` of `service`; returns the
/// version of the last one (what a work order waits for).
pub fn publish_task_policies(l: &mut Learner, service: PolicyService, weights: &[Vec<u8>]) -> anyhow::Result<u64> {
    let mut version = 0;
    for (task, bytes) in weights.iter().enumerate() {
        let slot = 1 + task as u32;
        version = match service {
            PolicyService::High => l.io.publish_policy(l.updates, slot, bytes)?,
            PolicyService::Flat => l.io.publish_improvement(l.updates, slot, bytes)?,
        };
    }
    Ok(version)
}

/// Publishes `weights[task]` on slot `1 + task`, runs `eval_episodes` episodes per task with
/// latent `latents[task]`, logs them as one `eval` row at `iteration` and returns their mean
/// (`None` when `eval_episodes` is 0).
pub fn final_eval(
    l: &mut Learner,
    service: PolicyService,
    weights: &[Vec<u8>],
    latents: &[Vec<f32>],
    iteration: usize,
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
            let mut o = l.order(1, task, latent.clone(), true, 1 + task as u32);
            if service == PolicyService::Flat {
                o.policy = PolicyKind::Improvement as u32;
            }
            episodes.push(o);
        }
    }
    let (policy_version, improvement_version) = match service {
        PolicyService::High => (version, 0),
        PolicyService::Flat => (l.io.policy_version, version),
    };
    // Its own iteration number, so actors do not take its episodes for the last fine-tuning order's.
    let order =
        WorkOrder { iteration: iteration as u32 + 1, policy_version, skill_version: l.skill_version, improvement_version, episodes };
    let (collected, arrived) = l.collect_in_order(order)?;
    let results: Vec<_> = arrived.into_iter().map(|a| a.result).collect();
    l.log("eval", iteration, &results, &UpdateMetrics::default(), 0, collected.env_steps, collected.seconds, 0.0, collected.policy_lag)?;
    let mean_return = results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len().max(1) as f64;
    Ok(Some(FinalEval { mean_return, episodes: results.len() }))
}

//! Meta-test (Algorithm 2) on the unseen tasks: one loop over per-task agents ([`TaskAgents`]) — publish, one episode per task, fine-tune, log — then the final evaluation.
//!
//! Which agents a run gets is [`agents_for`]'s one `match`: SiMPL and SISL fine-tune a copy of the
//! meta-trained π_h per task with e fixed at the posterior mean of context episodes under e ~ N(0, I);
//! SPiRL trains a fresh π_h per task; PEARL fine-tunes its meta-trained flat π(a | s, e) the same
//! way; SAC trains a fresh flat SAC per task.

use std::time::Instant;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use sisl_config::Algo;
use sisl_protocol::EpisodeOrder;

use crate::final_eval::{TestOutcome, final_eval};
use crate::learner::Learner;
use crate::report::UpdateMetrics;
use crate::test_agents::flat::FlatAgents;
use crate::test_agents::high::HighAgents;
use crate::test_agents::{PolicyService, TaskAgents, publish_task_policies, test_order, work_order};

/// Runs meta-test on the configured test tasks and logs `phase = test` rows, then the final
/// evaluation (`phase = eval`).
pub fn meta_test(l: &mut Learner, test_tasks: usize) -> anyhow::Result<TestOutcome> {
    let mt = l.config.meta_test.clone();
    let n_tasks = if mt.tasks == 0 { test_tasks } else { mt.tasks.min(test_tasks) };
    let (latents, mut agents) = agents_for(l, n_tasks)?;
    let service = agents.service();
    let mut final_return = 0.0;
    for it in 1..=mt.iterations {
        let _span = tracing::info_span!("meta_test_iteration", n = it).entered();
        let version = publish_task_policies(l, service, &agents.weights())?;
        let episodes = (0..n_tasks).map(|task| test_order(l, service, task, latents[task].clone())).collect();
        let (collected, arrived) = l.collect_in_order(work_order(l, service, it as u32, version, episodes))?;
        let mut results = Vec::new();
        let mut new_rows = vec![0usize; n_tasks];
        for a in arrived {
            let task = a.result.task as usize;
            new_rows[task] += agents.observe(task, &a);
            results.push(a.result);
        }
        let started = Instant::now();
        let _fine_tune = tracing::info_span!("fine_tune").entered();
        let (m, n_updates) = agents.fine_tune(l, &new_rows)?;
        let update_s = started.elapsed().as_secs_f64();
        final_return = results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len().max(1) as f64;
        l.log("test", it, &results, &m, n_updates, collected.env_steps, collected.seconds, update_s, collected.policy_lag)?;
    }
    let eval = final_eval(l, service, &agents.weights(), &latents, mt.iterations)?;
    Ok(TestOutcome { final_return, eval })
}

/// The run's test agents and each task's latent: the one place meta-test asks which algorithm runs.
fn agents_for(l: &mut Learner, n_tasks: usize) -> anyhow::Result<(Vec<Vec<f32>>, Box<dyn TaskAgents>)> {
    let algo = l.config.run.algo;
    Ok(match algo {
        Algo::Simpl | Algo::Sisl => {
            let policy = sisl_nets::weights::to_bytes(&l.sac.policy);
            let latents = posterior_means(l, n_tasks, PolicyService::High, &policy)?;
            let agents = HighAgents::from_meta_trained(l, latents);
            (agents.latents().to_vec(), Box::new(agents))
        }
        Algo::Spirl => {
            let agents = HighAgents::from_scratch(l, n_tasks);
            (agents.latents().to_vec(), Box::new(agents))
        }
        Algo::Pearl | Algo::PearlRnd => {
            let meta = l.flat.take().expect("a PEARL learner holds its flat policy");
            let policy = sisl_nets::weights::to_bytes(&meta.policy);
            let latents = posterior_means(l, n_tasks, PolicyService::Flat, &policy)?;
            let agents = FlatAgents::from_meta_trained(l, &meta, latents);
            l.flat = Some(meta);
            (agents.latents().to_vec(), Box::new(agents))
        }
        Algo::Sac | Algo::SacRnd => {
            let agents = FlatAgents::from_scratch(l, n_tasks, algo.flat_rnd());
            (agents.latents().to_vec(), Box::new(agents))
        }
    })
}

/// Context episodes with e ~ N(0, I) under the meta-trained policy `policy` (slot 0 of `service`),
/// logged as `phase = context`; e_i = the posterior mean of each task's newest `context_size`
/// transitions (high-level ones under π_h, low-level ones under PEARL's flat π(a | s, e)).
fn posterior_means(l: &mut Learner, n_tasks: usize, service: PolicyService, policy: &[u8]) -> anyhow::Result<Vec<Vec<f32>>> {
    let context_episodes = l.config.meta_test.context_episodes;
    let mut contexts: Vec<Vec<f32>> = vec![Vec::new(); n_tasks];
    let mut episodes = Vec::new();
    for task in 0..n_tasks {
        for _ in 0..context_episodes {
            let latent = l.prior_latent();
            let o = l.order(1, task, latent, true, 0);
            episodes.push(EpisodeOrder { policy: service.kind() as u32, ..o });
        }
    }
    let version = match service {
        PolicyService::High => l.io.publish_policy(l.updates, 0, policy)?,
        PolicyService::Flat => l.io.publish_improvement(l.updates, 0, policy)?,
    };
    let (collected, arrived) = l.collect_in_order(work_order(l, service, 0, version, episodes))?;
    let mut results = Vec::new();
    for a in arrived {
        let rows = match service {
            PolicyService::High => a.rows,
            PolicyService::Flat => a.low.map(|(low, _)| low).unwrap_or_default(),
        };
        contexts[a.result.task as usize].extend(rows);
        results.push(a.result);
    }
    l.log("context", 0, &results, &UpdateMetrics::default(), 0, collected.env_steps, collected.seconds, 1.0, collected.policy_lag)?;

    let encoder = l.encoder.valid();
    let infer = l.device.clone().without_autodiff();
    let w = l.layout.width();
    let max_ctx = l.config.high_level.context_size;
    Ok(contexts
        .iter()
        .map(|rows| {
            let keep = (rows.len() / w).min(max_ctx);
            let rows = rows[rows.len() - keep * w..].to_vec();
            let q = encoder.forward(Tensor::<3>::from_data(TensorData::new(rows, [1, keep, w]), &infer));
            q.mean.into_data().try_into_vec::<f32>().expect("the encoder's mean is f32")
        })
        .collect())
}

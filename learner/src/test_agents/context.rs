//! Meta-test's context episodes: e ~ N(0, I) under the meta-trained policy, then each test task's latent fixed at the posterior mean of their transitions.

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use sisl_nets::TaskEncoder;
use sisl_protocol::EpisodeSet;

use super::{PolicyService, publish_on, work_order};
use crate::clock::{Clock, IterationLog};
use crate::report::UpdateMetrics;

/// Runs `context_episodes` per test task with e ~ N(0, I) under the meta-trained policy `policy`
/// (slot 0 of `service`), logged as `phase = context`; returns e_i = the mean of q_e over each
/// task's newest `context_size` transitions (high-level ones under π_h, low-level ones under
/// PEARL's flat π(a | s, e)). `beta` is the encoder's β, for the metrics row.
pub fn posterior_means(
    c: &mut Clock,
    encoder: &TaskEncoder,
    beta: f64,
    n_tasks: usize,
    service: PolicyService,
    policy: &[u8],
) -> anyhow::Result<Vec<Vec<f32>>> {
    let context_episodes = c.config.meta_test.context_episodes;
    let mut contexts: Vec<Vec<f32>> = vec![Vec::new(); n_tasks];
    let mut episodes = Vec::new();
    for task in 0..n_tasks {
        for _ in 0..context_episodes {
            let latent = c.prior_latent();
            episodes.push(c.order(service.kind(), EpisodeSet::Test, task, latent, true, 0));
        }
    }
    let version = publish_on(c, service, 0, policy)?;
    let (collected, arrived) = c.collect_in_order(work_order(c, service, 0, version, episodes))?;
    let mut results = Vec::new();
    for mut a in arrived {
        let rows = match service {
            PolicyService::High => std::mem::take(&mut a.rows),
            PolicyService::Flat => a.take_low_rows(),
        };
        contexts[a.result.task as usize].extend(rows);
        results.push(a.result);
    }
    let log = IterationLog { updates: 0, collected, update_s: 1.0, beta };
    c.log("context", 0, &results, &UpdateMetrics::default(), log)?;

    let encoder = encoder.valid();
    let infer = c.device.clone().without_autodiff();
    let w = c.layout.width();
    let max_ctx = c.config.high_level.context_size;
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

//! Meta-test (Algorithm 2) on the unseen tasks: context episodes with e ~ N(0, I), e fixed to the posterior mean, then per-task fine-tuning of π_h and Q_h only, one episode per task and iteration; SPiRL trains a fresh π_h per task instead.

use std::time::Instant;

use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use sisl_nets::KlCoefficient;
use sisl_protocol::{PolicyKind, WorkOrder};

use crate::buffer::HlBuffer;
use crate::final_eval::{PolicyService, TestOutcome, final_eval, publish_task_policies};
use crate::learner::{Learner, fresh_sac};
use crate::report::UpdateMetrics;
use crate::sac::{SacBatch, SacSettings};

/// Runs meta-test on the configured test tasks and logs `phase = test` rows, then the final
/// evaluation (`phase = eval`).
pub fn meta_test(l: &mut Learner, test_tasks: usize) -> anyhow::Result<TestOutcome> {
    let mt = l.config.meta_test.clone();
    let n_tasks = if mt.tasks == 0 { test_tasks } else { mt.tasks.min(test_tasks) };
    if !l.config.run.algo.uses_skills() {
        return crate::flat_test::meta_test_flat(l, n_tasks);
    }
    let layout = l.layout;
    let w = layout.width();

    let hl = l.config.high_level.clone();
    let settings = SacSettings { gamma: hl.gamma, tau: hl.tau, lr: hl.lr, kl_clip: mt.kl_clip };
    let (latents, mut learners) = if l.config.run.algo.meta_trains() {
        // A copy of the meta-trained π_h, Q_h per task, λ starting from the meta-trained value.
        let latents = posterior_means(l, n_tasks)?;
        let alpha = || KlCoefficient::new(l.sac.alpha.value(), mt.target_kl, hl.coefficient_lr);
        (latents, (0..n_tasks).map(|_| l.sac.fork(alpha(), settings)).collect::<Vec<_>>())
    } else {
        // SPiRL: a freshly initialised π_h, Q_h, λ per task; e is fixed at 0, so π_h(z | s) in effect.
        let zeros = vec![vec![0.0; hl.net.e_dim]; n_tasks];
        let alpha = || KlCoefficient::new(hl.policy_kl_init, mt.target_kl, hl.coefficient_lr);
        (zeros, (0..n_tasks).map(|_| fresh_sac(&l.config, l.dims, &l.device).fork(alpha(), settings)).collect())
    };
    let mut buffers: Vec<HlBuffer> = (0..n_tasks).map(|_| HlBuffer::new(layout, mt.buffer_size)).collect();
    let e_dim = hl.net.e_dim;
    let mut final_return = 0.0;
    for it in 1..=mt.iterations {
        let _span = tracing::info_span!("meta_test_iteration", n = it).entered();
        let weights: Vec<Vec<u8>> = learners.iter().map(|s| sisl_nets::weights::to_bytes(&s.policy)).collect();
        let version = publish_task_policies(l, PolicyService::High, &weights)?;
        let episodes = (0..n_tasks).map(|task| l.order(1, task, latents[task].clone(), true, 1 + task as u32)).collect();
        let order =
            WorkOrder { iteration: it as u32, policy_version: version, skill_version: l.skill_version, improvement_version: 0, episodes };
        let (collected, arrived) = l.collect_in_order(order)?;
        let mut results = Vec::new();
        let mut new_rows = vec![0usize; n_tasks];
        for a in arrived {
            let task = a.result.task as usize;
            for r in a.rows.chunks(w) {
                buffers[task].push(r);
                new_rows[task] += 1;
            }
            results.push(a.result);
        }
        let started = Instant::now();
        let _fine_tune = tracing::info_span!("fine_tune").entered();
        let mut m = UpdateMetrics::default();
        let mut n_updates = 0;
        for task in 0..n_tasks {
            let k = (mt.updates_per_transition * new_rows[task] as f64).ceil() as usize;
            let e_rows: Vec<f32> = latents[task].iter().copied().cycle().take(mt.batch_size * e_dim).collect();
            let e = Tensor::<2>::from_data(TensorData::new(e_rows, [mt.batch_size, e_dim]), &l.device);
            for _ in 0..k {
                if sisl_protocol::shutdown::requested() {
                    return Err(crate::io::Interrupted.into());
                }
                let mut rows = Vec::new();
                buffers[task].sample_into(mt.batch_size, &mut l.rng, &mut rows);
                let b = SacBatch::from_rows(rows, layout.state, layout.z, &l.device);
                m.add((learners[task].update_fixed(&b, e.clone(), &l.skills), 0.0));
                n_updates += 1;
            }
        }
        m.finish(n_updates);
        let update_s = started.elapsed().as_secs_f64();
        final_return = results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len().max(1) as f64;
        l.log("test", it, &results, &m, n_updates, collected.env_steps, collected.seconds, update_s, collected.policy_lag)?;
    }
    let weights: Vec<Vec<u8>> = learners.iter().map(|s| sisl_nets::weights::to_bytes(&s.policy)).collect();
    let eval = final_eval(l, PolicyService::High, &weights, &latents, mt.iterations)?;
    Ok(TestOutcome { final_return, eval })
}

/// Context episodes with e ~ N(0, I) under the meta-trained π_h (slot 0), logged as `phase =
/// context`; e_i = the posterior mean of each task's newest `context_size` transitions.
/// PEARL's context episodes run its flat π(a | s, e) and give low-level transitions.
pub(crate) fn posterior_means(l: &mut Learner, n_tasks: usize) -> anyhow::Result<Vec<Vec<f32>>> {
    let context_episodes = l.config.meta_test.context_episodes;
    let mut contexts: Vec<Vec<f32>> = vec![Vec::new(); n_tasks];
    let mut episodes = Vec::new();
    let flat_kind = l.flat.is_some().then_some(PolicyKind::Improvement as u32);
    for task in 0..n_tasks {
        for _ in 0..context_episodes {
            let latent = l.prior_latent();
            let mut o = l.order(1, task, latent, true, 0);
            o.policy = flat_kind.unwrap_or(o.policy);
            episodes.push(o);
        }
    }
    let (policy_version, improvement_version) = match &l.flat {
        Some(f) => (l.io.policy_version, l.io.publish_improvement(l.updates, 0, &sisl_nets::weights::to_bytes(&f.policy))?),
        None => (l.io.publish_policy(l.updates, 0, &sisl_nets::weights::to_bytes(&l.sac.policy))?, 0),
    };
    let order = WorkOrder { iteration: 0, policy_version, skill_version: l.skill_version, improvement_version, episodes };
    let (collected, arrived) = l.collect_in_order(order)?;
    let mut results = Vec::new();
    for a in arrived {
        let rows = if flat_kind.is_some() { a.low.map(|(low, _)| low).unwrap_or_default() } else { a.rows };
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
            q.mean.into_data().try_into_vec::<f32>().unwrap_or_default()
        })
        .collect())
}

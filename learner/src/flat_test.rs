//! The test tasks under flat policies: SAC and SAC+RND train a fresh flat SAC per test task from scratch; PEARL and PEARL+RND fine-tune a copy of the meta-trained π(a | s, e) per task with e fixed at the task's posterior mean; one episode per task and iteration.

use std::time::Instant;

use burn::tensor::{Tensor, TensorData};
use sisl_protocol::{PolicyKind, WorkOrder};

use crate::buffer::{HlBuffer, HlLayout};
use crate::final_eval::{PolicyService, TestOutcome, final_eval, publish_task_policies};
use crate::imp_sac::{ImpBatch, ImpMetrics, ImpSac, ImpShape};
use crate::improvement::{ImprovementMetrics, add, flat_sac};
use crate::learner::Learner;
use crate::meta_test::posterior_means;
use crate::report::UpdateMetrics;

/// Gradient updates per task for `new_rows` low-level transitions: `updates_per_transition` per
/// H_s steps, the same number of updates per episode as the skill methods' π_h gets (one
/// high-level transition per H_s steps).
pub fn updates_for(updates_per_transition: f64, new_rows: usize, horizon: usize) -> usize {
    (updates_per_transition * new_rows as f64 / horizon.max(1) as f64).ceil() as usize
}

/// Runs the test tasks under SAC or PEARL (with or without RND) and logs `phase = test` rows,
/// then the final evaluation (`phase = eval`).
pub fn meta_test_flat(l: &mut Learner, n_tasks: usize) -> anyhow::Result<TestOutcome> {
    let mt = l.config.meta_test.clone();
    let imp = l.config.sisl.imp.clone();
    // SAC+RND takes π_imp's δ_ext and δ_int; SAC the same δ_ext without the bonus.
    let intrinsic = if l.config.run.algo.flat_rnd() { imp.intrinsic } else { 0.0 };
    // PEARL: the meta-trained policy per test task, conditioned on the task's posterior mean;
    // SAC: a fresh one-task policy.
    let (latents, mut agents): (Vec<Vec<f32>>, Vec<ImpSac>) = if l.flat.is_some() {
        let latents = posterior_means(l, n_tasks)?;
        let meta = l.flat.as_ref().expect("a PEARL learner");
        (latents, (0..n_tasks).map(|_| meta.fork()).collect())
    } else {
        (vec![Vec::new(); n_tasks], (0..n_tasks).map(|_| flat_sac(&l.config, l.dims, 1, intrinsic, 0.0, &l.device)).collect())
    };
    let shape = ImpShape { state: l.dims.state, action: l.dims.action, tasks: 1 };
    let layout = HlLayout { state: shape.state, z: shape.action };
    let mut buffers: Vec<HlBuffer> = (0..n_tasks).map(|_| HlBuffer::new(layout, imp.buffer_size)).collect();
    let mut final_return = 0.0;
    for it in 1..=mt.iterations {
        let _span = tracing::info_span!("meta_test_iteration", n = it).entered();
        let weights: Vec<Vec<u8>> = agents.iter().map(|a| sisl_nets::weights::to_bytes(&a.policy)).collect();
        let version = publish_task_policies(l, PolicyService::Flat, &weights)?;
        let episodes = (0..n_tasks)
            .map(|task| {
                let mut o = l.order(1, task, latents[task].clone(), true, 1 + task as u32);
                o.policy = PolicyKind::Improvement as u32;
                o
            })
            .collect();
        let order = WorkOrder {
            iteration: it as u32,
            policy_version: l.io.policy_version,
            skill_version: l.skill_version,
            improvement_version: version,
            episodes,
        };
        let (collected, arrived) = l.collect_in_order(order)?;
        let mut results = Vec::new();
        let mut new_rows = vec![0usize; n_tasks];
        for a in arrived {
            let task = a.result.task as usize;
            if let Some((rows, _)) = &a.low {
                for r in rows.chunks_exact(layout.width()) {
                    buffers[task].push(r);
                    new_rows[task] += 1;
                }
            }
            results.push(a.result);
        }
        let started = Instant::now();
        let _fine_tune = tracing::info_span!("fine_tune").entered();
        let mut sum = ImpMetrics::default();
        let mut n_updates = 0;
        for task in 0..n_tasks {
            for _ in 0..updates_for(mt.updates_per_transition, new_rows[task], l.dims.horizon) {
                if sisl_protocol::shutdown::requested() {
                    return Err(crate::io::Interrupted.into());
                }
                let mut rows = Vec::new();
                buffers[task].sample_into(mt.batch_size, &mut l.rng, &mut rows);
                let n = rows.len() / layout.width();
                let batch = if latents[task].is_empty() {
                    ImpBatch::from_rows(&rows, &vec![0; n], shape, &l.device)
                } else {
                    let e: Vec<f32> = latents[task].iter().copied().cycle().take(n * latents[task].len()).collect();
                    let e = Tensor::<2>::from_data(TensorData::new(e, [n, latents[task].len()]), &l.device);
                    ImpBatch::with_latent(&rows, e, shape.state, shape.action, &l.device)
                };
                let _span = tracing::info_span!("sac_update").entered();
                add(&mut sum, &agents[task].update(&batch, None), 1.0);
                n_updates += 1;
                l.updates += 1;
            }
        }
        let update_s = started.elapsed().as_secs_f64();
        let m = metrics(sum, n_updates);
        final_return = results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len().max(1) as f64;
        l.log("test", it, &results, &m, n_updates, collected.env_steps, collected.seconds, update_s, collected.policy_lag)?;
    }
    let weights: Vec<Vec<u8>> = agents.iter().map(|a| sisl_nets::weights::to_bytes(&a.policy)).collect();
    let eval = final_eval(l, PolicyService::Flat, &weights, &latents, mt.iterations)?;
    Ok(TestOutcome { final_return, eval })
}

/// The iteration's averages in the metrics columns: the SAC columns hold the flat SAC's critic
/// and policy losses, Q and α (`kl` is NaN: there is no prior), the π_imp columns the same plus
/// log π and RND's numbers.
fn metrics(sum: ImpMetrics, n: usize) -> UpdateMetrics {
    let improvement = flat_metrics(sum, n);
    let mean = improvement.imp;
    let mut m = UpdateMetrics::default();
    m.sac.critic_loss = mean.critic_loss;
    m.sac.policy_loss = mean.policy_loss;
    m.sac.q_mean = mean.q_mean;
    m.sac.kl = f64::NAN;
    m.sac.alpha = mean.alpha;
    m.improvement = Some(improvement);
    m
}

/// Means of `n` flat-SAC updates summed in `sum`, for the π_imp columns (no R̂, no `B_on`).
pub(crate) fn flat_metrics(sum: ImpMetrics, n: usize) -> ImprovementMetrics {
    let mut mean = ImpMetrics::default();
    add(&mut mean, &sum, 1.0 / n.max(1) as f64);
    ImprovementMetrics { imp: mean, imp_updates: n, reward_mse: f64::NAN, online_return: f64::NAN, online_size: f64::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_update_per_horizon_of_new_steps_times_the_rate() {
        assert_eq!(updates_for(1.0, 2000, 10), 200);
        assert_eq!(updates_for(0.25, 2000, 10), 50);
        assert_eq!(updates_for(0.25, 15, 10), 1);
        assert_eq!(updates_for(0.25, 0, 10), 0);
    }
}

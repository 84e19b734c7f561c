//! SiMPL's and SISL's meta-training update: a batch of tasks' contexts through the task encoder, then the KL-regularised SAC of π_h over skills, with the encoder trained through the critic, in gradient shards by task.

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::Tensor;
use sisl_nets::shards::{split_off, sum_parts};
use sisl_nets::{GradShards, HighPolicy, SkillModel, TaskEncoder, TwinQ};

use crate::clock::Clock;
use crate::sac::{HighLevelSac, SacMetrics};
use crate::task_batch::TaskBatch;
use crate::task_contexts::TaskContexts;

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

/// One update of critic + encoder, policy, λ and β on a batch of tasks (SiMPL, SISL); the SAC
/// numbers and the encoder's KL. The tasks are cut into `run.threads` gradient shards
/// ([`GradShards`]): each shard encodes its own tasks' contexts and differentiates its rows, on a
/// thread of its own.
pub(crate) fn high_level_update(c: &mut Clock, ctx: &mut TaskContexts, sac: &mut HighLevelSac, shards: &GradShards) -> (SacMetrics, f64) {
    let b = ctx.task_batch(c);
    let skills = c.skills.valid();
    let critic_span = tracing::info_span!("critic_and_encoder").entered();
    let (mut params, parts) = critic_grads(shards, sac, &ctx.encoder, &skills, &b);
    let critic_params = split_off(&mut params, &sac.critic);
    sac.step_critic(critic_params);
    let kl: f64 = parts.iter().map(|p| p.kl).sum();
    let kls: Vec<(usize, f64)> = parts.iter().flat_map(|p| p.tuning_kls.iter().copied()).collect();
    ctx.step_encoder(c.config.high_level.lr, params, &kls);
    drop(critic_span);
    let _span = tracing::info_span!("policy").entered();
    let e = Tensor::cat(parts.iter().map(|p| p.e.clone()).collect(), 0);
    let (params, [policy_loss, policy_kl]) = policy_grads(shards, sac, &skills, &b, &e);
    sac.step_policy(params, policy_kl);
    c.updates += 1;
    let critic_loss = parts.iter().map(|p| p.critic_loss).sum();
    let q_mean = parts.iter().map(|p| p.q_mean).sum();
    (SacMetrics { critic_loss, policy_loss, q_mean, kl: policy_kl, alpha: sac.alpha.value() }, kl)
}

/// The gradient of the critic's TD loss plus the mean over tasks of β_e·KL of the encoder (each
/// task's own β_e) over Q_h's and the encoder's parameters, in `shards` shards of the tasks (each
/// encodes its own tasks' contexts); each shard's metrics, weighted, and its rows' e. `skills`
/// is a plain copy.
fn critic_grads(
    shards: &GradShards,
    sac: &HighLevelSac,
    encoder: &TaskEncoder,
    skills: &SkillModel,
    b: &TaskBatch,
) -> (GradientsParams, Vec<ShardParts>) {
    let t_all = b.tasks();
    let plain = sac.plain_nets();
    let nets = (encoder.clone(), sac.critic.clone());
    shards.grads(&nets, t_all, |(encoder, critic): &(TaskEncoder, TwinQ), shard| {
        let tasks = shard.rows(t_all);
        let part = b.rows.narrow(tasks.start * b.per_task, tasks.len() * b.per_task);
        let enc = b.encode(encoder, tasks.clone());
        let (critic_loss, q_mean) = sac.critic_loss(critic, &plain, &part.batch, enc.e.clone(), skills, part.noise2.clone());
        // Every task has `per_task` rows: the shard's share of the rows is its share of the tasks.
        let w = tasks.len() as f64 / t_all as f64;
        let loss = critic_loss.clone().mul_scalar(w) + enc.weighted_kl.div_scalar(t_all as f64);
        let parts = ShardParts {
            critic_loss: scalar(critic_loss.detach()) * w,
            q_mean: q_mean * w,
            kl: enc.kl_value / t_all as f64,
            tuning_kls: enc.tuning_kls,
            e: enc.e.detach().inner(),
        };
        (loss, parts)
    })
}

/// The gradient of π_h's loss on the rows with their e (detached, in task order), in `shards`
/// shards of the tasks; the loss and the mean KL to the prior.
fn policy_grads(shards: &GradShards, sac: &HighLevelSac, skills: &SkillModel, b: &TaskBatch, e: &Tensor<2>) -> (GradientsParams, [f64; 2]) {
    let t_all = b.tasks();
    let plain = sac.plain_nets();
    let (params, parts) = shards.grads(&sac.policy, t_all, |policy: &HighPolicy, shard| {
        let tasks = shard.rows(t_all);
        let (start, len) = (tasks.start * b.per_task, tasks.len() * b.per_task);
        let part = b.rows.narrow(start, len);
        let (loss, kl) = sac.policy_loss(policy, &plain, part.batch.s, e.clone().narrow(0, start, len), skills, part.noise);
        let w = tasks.len() as f64 / t_all as f64;
        let loss_value = scalar(loss.clone().detach()) * w;
        (loss.mul_scalar(w), [loss_value, kl * w])
    });
    (params, sum_parts(&parts))
}

/// What a critic shard hands back: its weighted metrics and its rows' e, detached and plain.
struct ShardParts {
    critic_loss: f64,
    q_mean: f64,
    kl: f64,
    /// The `(training task, KL)` pairs that tune β_e.
    tuning_kls: Vec<(usize, f64)>,
    e: Tensor<2>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sac::{SacBatch, SacSettings};
    use crate::task_batch::{TaskGroup, TaskRows};
    use burn::module::{ModuleVisitor, Param};
    use burn::tensor::Device;
    use burn::tensor::Distribution;
    use sisl_nets::{HighLevelNetConfig, KlCoefficient, SkillModelConfig, TaskEncoderConfig};

    const STATE: usize = 4;
    const Z: usize = 10;
    const E: usize = 2;
    const WIDTH: usize = 2 * STATE + Z + 2;
    const PER_TASK: usize = 5;

    /// Every gradient of `module`'s parameters in `grads`, flattened in visiting order.
    fn flat<M: Module>(module: &M, grads: &GradientsParams) -> Vec<f32> {
        struct Flat<'a>(&'a GradientsParams, Vec<f32>);
        impl ModuleVisitor for Flat<'_> {
            fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
                let g = self.0.get::<D>(p.id).expect("a gradient for every parameter");
                self.1.extend(g.into_data().try_to_vec::<f32>().unwrap());
            }
        }
        let mut f = Flat(grads, Vec::new());
        module.visit(&mut f);
        f.1
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-4 * x.abs().max(1e-2), "{what}: {x} vs {y}");
        }
    }

    #[test]
    fn the_sharded_meta_training_gradients_are_the_whole_batch_gradients() {
        // Three tasks — one prior-group task (context 4), two posterior ones (context 8) — so two
        // shards split them unevenly (1 + 2) across the groups.
        let device = Device::flex().autodiff();
        device.seed(11);
        let net = HighLevelNetConfig { hidden: vec![16], e_dim: E, ..HighLevelNetConfig::default() };
        let input = STATE + E + Z;
        let settings = SacSettings { gamma: 0.9, tau: 0.5, lr: 1e-2, kl_clip: 5.0 };
        let sac = HighLevelSac::new(
            net.init_policy(STATE, Z, &device),
            TwinQ::new(input, &[16], net.activation, &device),
            TwinQ::new(input, &[16], net.activation, &device),
            KlCoefficient::new(0.1, 1.0, 3e-4),
            settings,
        );
        let encoder = TaskEncoderConfig { hidden: 8, inducing_points: 4, heads: 2, ..TaskEncoderConfig::default() }.init(WIDTH, E, &device);
        let skills = SkillModelConfig { decoder_hidden: vec![8], prior_hidden: vec![8], encoder_hidden: 8, ..Default::default() }
            .for_dims(STATE, 2)
            .init(&device)
            .no_grad()
            .valid();
        let normal = |dims: [usize; 2]| Tensor::<2>::random(dims, Distribution::Normal(0.0, 1.0), &device);
        let sets = |tasks: usize, context: usize| Tensor::<3>::random([tasks, context, WIDTH], Distribution::Normal(0.0, 1.0), &device);
        let n = 3 * PER_TASK;
        let rows: Vec<f32> = normal([n, WIDTH]).into_data().try_to_vec().unwrap();
        let b = TaskBatch {
            groups: vec![
                TaskGroup { offset: 0, count: 1, sets: sets(1, 4), posterior: false },
                TaskGroup { offset: 1, count: 2, sets: sets(2, 8), posterior: true },
            ],
            rows: TaskRows {
                batch: SacBatch::from_rows(rows, STATE, Z, &device),
                eps_e: normal([n, E]),
                noise2: normal([n, Z]),
                noise: normal([n, Z]),
            },
            raw_rows: Vec::new(),
            per_task: PER_TASK,
            // Per-task β_e: task 7 appears twice (in both groups) with the same β.
            task_ids: vec![7, 7, 2],
            betas: vec![0.3, 0.3, 0.05],
        };
        let nets = (encoder.clone(), sac.critic.clone());
        let run = |count: usize| {
            let shards = GradShards::new(count);
            let (grads, parts) = critic_grads(&shards, &sac, &encoder, &skills, &b);
            let e = Tensor::cat(parts.iter().map(|p| p.e.clone()).collect(), 0);
            let (policy, [loss, kl]) = policy_grads(&shards, &sac, &skills, &b, &e);
            let sums = [
                parts.iter().map(|p| p.critic_loss).sum::<f64>(),
                parts.iter().map(|p| p.kl).sum(),
                parts.iter().flat_map(|p| p.tuning_kls.iter().map(|(_, k)| k)).sum(),
                loss,
                kl,
            ];
            (flat(&nets, &grads), flat(&sac.policy, &policy), e.into_data().try_to_vec::<f32>().unwrap(), sums)
        };
        let (whole, split) = (run(1), run(2));
        close(&whole.0, &split.0, "critic and encoder gradients");
        close(&whole.1, &split.1, "policy gradients");
        close(&whole.2, &split.2, "e per row");
        let (w, s) = (whole.3.map(|v| v as f32), split.3.map(|v| v as f32));
        close(&w, &s, "critic loss, KL, posterior KL, policy loss, policy KL");
    }
}

//! One meta-training update: a batch of tasks' contexts through the task encoder (PEARL-style, prior and posterior groups), then the KL-regularised SAC of π_h over skills (SiMPL, SISL) or the flat SAC of π(a | s, e) (PEARL), with the encoder trained through the critic.

use std::ops::Range;

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::tensor::{Distribution, Tensor, TensorData};
use rand::RngExt;
use sisl_nets::shards::{split_off, sum_parts};
use sisl_nets::{DiagGaussian, GradShards, HighPolicy, SkillModel, TaskEncoder, TwinQ};

use crate::imp_sac::{ImpBatch, ImpMetrics};
use crate::learner::Learner;
use crate::sac::{HighLevelSac, SacBatch, SacMetrics};

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

impl Learner {
    /// Rows of `n` transitions from each of `tasks`' RL buffers, and their contexts.
    fn sample_group(&mut self, tasks: &[usize], context: usize, batch: usize) -> (Vec<f32>, Vec<f32>) {
        let mut ctx = Vec::new();
        let mut rows = Vec::new();
        for &t in tasks {
            self.enc[t].sample_into(context, &mut self.rng, &mut ctx);
            self.rl[t].sample_into(batch, &mut self.rng, &mut rows);
        }
        (ctx, rows)
    }

    /// The tasks of one update: the prior group's (short contexts) and the posterior group's.
    fn pick_tasks(&mut self) -> [Vec<usize>; 2] {
        let hl = &self.config.high_level;
        let ready: Vec<usize> = (0..self.rl.len()).filter(|&t| !self.rl[t].is_empty() && !self.enc[t].is_empty()).collect();
        let mut pick = |k: usize| -> Vec<usize> { (0..k).map(|_| ready[self.rng.random_range(0..ready.len())]).collect() };
        [pick(hl.prior_tasks), pick(hl.posterior_tasks)]
    }

    /// Draws the tasks, their contexts and rows (also kept as the buffers' rows, for PEARL), and
    /// every noise the update needs.
    fn task_batch(&mut self) -> TaskBatch {
        let hl = self.config.high_level.clone();
        let tasks = self.pick_tasks();
        let w = self.layout.width();
        let mut groups = Vec::new();
        let mut rows_all = Vec::new();
        let mut offset = 0;
        for (tasks, context, posterior) in [(&tasks[0], hl.prior_context_size, false), (&tasks[1], hl.context_size, true)] {
            if tasks.is_empty() {
                continue;
            }
            let (ctx, rows) = self.sample_group(tasks, context, hl.batch_size);
            let sets = Tensor::<3>::from_data(TensorData::new(ctx, [tasks.len(), context, w]), &self.device);
            groups.push(TaskGroup { offset, count: tasks.len(), sets, posterior });
            offset += tasks.len();
            rows_all.extend(rows);
        }
        let batch = SacBatch::from_rows(rows_all.clone(), self.layout.state, self.layout.z, &self.device);
        let n = batch.s.dims()[0];
        let normal = |cols: usize| Tensor::<2>::random([n, cols], Distribution::Normal(0.0, 1.0), &self.device);
        let rows = TaskRows { eps_e: normal(hl.net.e_dim), noise2: normal(self.layout.z), noise: normal(self.layout.z), batch };
        TaskBatch { groups, rows, raw_rows: rows_all, per_task: hl.batch_size }
    }

    /// The encoder's step from its gradients, and β's.
    fn step_encoder(&mut self, params: GradientsParams, posterior_kl: f64) {
        self.encoder = self.encoder_optim.step(self.config.high_level.lr, self.encoder.clone(), params);
        self.beta.update(posterior_kl);
    }

    /// One update of critic + encoder, policy, λ (or α) and β on a batch of tasks; the SAC
    /// numbers, the encoder's KL, and PEARL's flat-SAC numbers (RND's included). SiMPL's and
    /// SISL's update cuts the tasks into `run.threads` gradient shards ([`GradShards`]): each
    /// shard encodes its own tasks' contexts and differentiates its rows, on a thread of its own.
    pub(crate) fn update(&mut self) -> (SacMetrics, f64, Option<ImpMetrics>) {
        if self.flat.is_some() {
            let (sac, kl, flat) = self.flat_update();
            return (sac, kl, Some(flat));
        }
        let b = self.task_batch();
        let skills = self.skills.valid();
        let critic_span = tracing::info_span!("critic_and_encoder").entered();
        let (mut params, parts) = critic_grads(&self.shards, &self.sac, &self.encoder, &skills, &b, self.beta.value());
        let critic_params = split_off(&mut params, &self.sac.critic);
        self.sac.step_critic(critic_params);
        let kl: f64 = parts.iter().map(|p| p.kl).sum();
        let posterior_kl = if b.posterior_tasks() > 0 { parts.iter().map(|p| p.posterior_kl).sum() } else { kl };
        self.step_encoder(params, posterior_kl);
        drop(critic_span);
        let _span = tracing::info_span!("policy").entered();
        let e = Tensor::cat(parts.iter().map(|p| p.e.clone()).collect(), 0);
        let (params, [policy_loss, policy_kl]) = policy_grads(&self.shards, &self.sac, &skills, &b, &e);
        self.sac.step_policy(params, policy_kl);
        self.updates += 1;
        let critic_loss = parts.iter().map(|p| p.critic_loss).sum();
        let q_mean = parts.iter().map(|p| p.q_mean).sum();
        let m = SacMetrics { critic_loss, policy_loss, q_mean, kl: policy_kl, alpha: self.sac.alpha.value() };
        (m, kl, None)
    }

    /// PEARL: the flat SAC on rows conditioned on e, the encoder's KL term in the critic's loss.
    /// `kl` is NaN (there is no prior to be close to); `alpha` is the entropy temperature.
    fn flat_update(&mut self) -> (SacMetrics, f64, ImpMetrics) {
        let b = self.task_batch();
        let (t_all, t_post) = (b.tasks(), b.posterior_tasks());
        let enc = b.encode(&self.encoder, 0..t_all);
        let kl = enc.kl_sum.div_scalar(t_all as f64);
        let posterior_kl = if t_post > 0 { enc.posterior_kl_value / t_post as f64 } else { enc.kl_value / t_all as f64 };
        let batch = ImpBatch::with_latent(&b.raw_rows, enc.e, self.layout.state, self.layout.z, &self.device);
        let extra = kl.clone().mul_scalar(self.beta.value());
        let flat = self.flat.as_mut().expect("a PEARL learner");
        let _span = tracing::info_span!("flat_sac_and_encoder").entered();
        let (m, mut grads) = flat.update_with(&batch, None, Some(extra));
        let params = GradientsParams::from_module(&mut grads, &self.encoder);
        self.step_encoder(params, posterior_kl);
        self.updates += 1;
        let sac = SacMetrics { critic_loss: m.critic_loss, policy_loss: m.policy_loss, q_mean: m.q_mean, kl: f64::NAN, alpha: m.alpha };
        (sac, scalar(kl.detach()), m)
    }
}

/// The gradient of the critic's TD loss plus β·(mean KL of the encoder) over Q_h's and the
/// encoder's parameters, in `shards` shards of the tasks (each encodes its own tasks' contexts);
/// each shard's metrics, weighted, and its rows' e. `skills` is a plain copy.
fn critic_grads(
    shards: &GradShards,
    sac: &HighLevelSac,
    encoder: &TaskEncoder,
    skills: &SkillModel,
    b: &TaskBatch,
    beta: f64,
) -> (GradientsParams, Vec<ShardParts>) {
    let (t_all, t_post) = (b.tasks(), b.posterior_tasks());
    let plain = sac.plain_nets();
    let nets = (encoder.clone(), sac.critic.clone());
    shards.grads(&nets, t_all, |(encoder, critic): &(TaskEncoder, TwinQ), shard| {
        let tasks = shard.rows(t_all);
        let part = b.rows.narrow(tasks.start * b.per_task, tasks.len() * b.per_task);
        let enc = b.encode(encoder, tasks.clone());
        let (critic_loss, q_mean) = sac.critic_loss(critic, &plain, &part.batch, enc.e.clone(), skills, part.noise2.clone());
        // Every task has `per_task` rows: the shard's share of the rows is its share of the tasks.
        let w = tasks.len() as f64 / t_all as f64;
        let loss = critic_loss.clone().mul_scalar(w) + enc.kl_sum.mul_scalar(beta / t_all as f64);
        let parts = ShardParts {
            critic_loss: scalar(critic_loss.detach()) * w,
            q_mean: q_mean * w,
            kl: enc.kl_value / t_all as f64,
            posterior_kl: enc.posterior_kl_value / t_post.max(1) as f64,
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

/// e per row: each task's posterior sampled independently for each of its `batch` rows, with
/// standard-normal `eps` (`[tasks · batch, e]`).
fn per_row_sample(q: &DiagGaussian, batch: usize, eps: Tensor<2>) -> Tensor<2> {
    let [t, e] = q.mean.dims();
    let rep = |x: Tensor<2>| x.unsqueeze_dim::<3>(1).repeat_dim(1, batch).reshape([t * batch, e]);
    rep(q.mean.clone()) + rep(q.std()) * eps
}

/// One group of an update's tasks: where it starts in the update's task list, and its contexts.
struct TaskGroup {
    offset: usize,
    count: usize,
    /// `[count, context, width]`
    sets: Tensor<3>,
    /// The posterior group (full contexts), whose KL tunes β.
    posterior: bool,
}

/// The rows of an update's tasks, `per_task` per task in task order, and their noise.
struct TaskRows {
    batch: SacBatch,
    /// For e per row, `[rows, e]`.
    eps_e: Tensor<2>,
    /// For the TD target's next skill and for the policy step's skill, `[rows, z]`.
    noise2: Tensor<2>,
    noise: Tensor<2>,
}

impl TaskRows {
    /// Rows `start..start + len`.
    fn narrow(&self, start: usize, len: usize) -> TaskRows {
        let n = |t: &Tensor<2>| t.clone().narrow(0, start, len);
        let b = &self.batch;
        TaskRows {
            batch: SacBatch { s: n(&b.s), z: n(&b.z), r: n(&b.r), done: n(&b.done), s2: n(&b.s2) },
            eps_e: n(&self.eps_e),
            noise2: n(&self.noise2),
            noise: n(&self.noise),
        }
    }
}

/// An update's tasks: the groups' contexts and all rows.
struct TaskBatch {
    groups: Vec<TaskGroup>,
    rows: TaskRows,
    /// The same rows in the buffers' layout (PEARL's flat batch is made from them).
    raw_rows: Vec<f32>,
    per_task: usize,
}

/// A shard's tasks encoded: e per row (with the encoder's graph), the sum of their KLs (graph
/// too) and its value, and the posterior group's share of that value.
struct Encoded {
    e: Tensor<2>,
    kl_sum: Tensor<1>,
    kl_value: f64,
    posterior_kl_value: f64,
}

/// What a critic shard hands back: its weighted metrics and its rows' e, detached and plain.
struct ShardParts {
    critic_loss: f64,
    q_mean: f64,
    kl: f64,
    posterior_kl: f64,
    e: Tensor<2>,
}

impl TaskBatch {
    fn tasks(&self) -> usize {
        self.groups.iter().map(|g| g.count).sum()
    }

    fn posterior_tasks(&self) -> usize {
        self.groups.iter().filter(|g| g.posterior).map(|g| g.count).sum()
    }

    /// The tasks `tasks` (of the update's task list) through `encoder`.
    fn encode(&self, encoder: &TaskEncoder, tasks: Range<usize>) -> Encoded {
        let mut es = Vec::new();
        let mut kl_sum: Option<Tensor<1>> = None;
        let (mut kl_value, mut posterior_kl_value) = (0.0, 0.0);
        for g in &self.groups {
            let (lo, hi) = (tasks.start.max(g.offset), tasks.end.min(g.offset + g.count));
            if lo >= hi {
                continue;
            }
            let q = encoder.forward(g.sets.clone().narrow(0, lo - g.offset, hi - lo));
            let kl = q.kl_standard().sum();
            let value = scalar(kl.clone().detach());
            kl_value += value;
            if g.posterior {
                posterior_kl_value += value;
            }
            kl_sum = Some(match kl_sum {
                Some(acc) => acc + kl,
                None => kl,
            });
            let eps = self.rows.eps_e.clone().narrow(0, lo * self.per_task, (hi - lo) * self.per_task);
            es.push(per_row_sample(&q, self.per_task, eps));
        }
        Encoded { e: Tensor::cat(es, 0), kl_sum: kl_sum.expect("a shard has at least one task"), kl_value, posterior_kl_value }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sac::SacSettings;
    use burn::module::{ModuleVisitor, Param};
    use burn::tensor::Device;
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
        let net = HighLevelNetConfig { hidden: vec![16], e_dim: E };
        let input = STATE + E + Z;
        let settings = SacSettings { gamma: 0.9, tau: 0.5, lr: 1e-2, kl_clip: 5.0 };
        let sac = HighLevelSac::new(
            net.init_policy(STATE, Z, &device),
            TwinQ::new(input, &[16], &device),
            TwinQ::new(input, &[16], &device),
            KlCoefficient::new(0.1, 1.0, 3e-4),
            settings,
        );
        let encoder = TaskEncoderConfig { hidden: 8, inducing_points: 4, heads: 2 }.init(WIDTH, E, &device);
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
        };
        let nets = (encoder.clone(), sac.critic.clone());
        let run = |count: usize| {
            let shards = GradShards::new(count);
            let (grads, parts) = critic_grads(&shards, &sac, &encoder, &skills, &b, 0.3);
            let e = Tensor::cat(parts.iter().map(|p| p.e.clone()).collect(), 0);
            let (policy, [loss, kl]) = policy_grads(&shards, &sac, &skills, &b, &e);
            let sums = [
                parts.iter().map(|p| p.critic_loss).sum::<f64>(),
                parts.iter().map(|p| p.kl).sum(),
                parts.iter().map(|p| p.posterior_kl).sum(),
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

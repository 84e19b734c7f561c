//! SAC for the skill-improvement policy π_imp (SISL, SPEC §1 and Eq. B.3): twin Q_imp with Polyak targets, auto entropy, reward δ_ext·r + δ_int·r_RND, and the behaviour-cloning pull toward the best online trajectories.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Gradients, Tensor, TensorData};
use sisl_core::rng::{SislRng, seeded};
use sisl_nets::gaussian::standard_normal;
use sisl_nets::imp_policy::with_task_one_hot;
use sisl_nets::shards::sum_parts;
use sisl_nets::{GradShards, ImpPolicy, KlCoefficient, Rnd, RowGroup, Shard, TwinQ, polyak, row_groups};

/// Hyper-parameters of π_imp's SAC (SPEC §2 per world).
#[derive(Debug, Clone, Copy)]
pub struct FlatSettings {
    pub gamma: f64,
    pub tau: f64,
    pub lr: f64,
    /// δ_ext, δ_int: weights of the task reward and the RND bonus.
    pub extrinsic: f64,
    pub intrinsic: f64,
    /// λ_kld_imp: weight of −log π_imp(a|s,i) on `(s, a)` from `B_on^i`.
    pub bc: f64,
    /// The BC term's likelihood is the pre-tanh Gaussian's of the raw action (the release) rather
    /// than the tanh-Gaussian's exact one (the paper's formula).
    pub bc_pre_tanh: bool,
    /// Shards of each update's gradients ([`GradShards`]; 1: the whole batch at once).
    pub grad_shards: usize,
    /// Seed of the reparameterisation noise.
    pub noise_seed: u64,
}

/// The stream of [`sisl_core::rng::seeded`] the SAC noise draws from.
const NOISE_STREAM: u64 = 0x5AC;

/// A batch of low-level transitions of several tasks, the task one-hot already appended to the
/// states.
///
/// # Shapes
/// `x`, `x2`: `[n, state + tasks]`; `s2`: `[n, state]`; `a`: `[n, action]`; `r`, `done`: `[n, 1]`
pub struct FlatBatch {
    pub x: Tensor<2>,
    pub a: Tensor<2>,
    pub r: Tensor<2>,
    pub done: Tensor<2>,
    pub s2: Tensor<2>,
    pub x2: Tensor<2>,
    /// The rows of each task, in order (what RND normalises per task).
    pub groups: Vec<RowGroup>,
}

/// Row geometry of `[s, a, r, done, s']` transitions.
#[derive(Debug, Clone, Copy)]
pub struct FlatShape {
    pub state: usize,
    pub action: usize,
    pub tasks: usize,
}

/// The columns of rows `[s, a, r, done, s']`: s, a, r, done, s'.
fn columns(rows: &[f32], state: usize, action: usize) -> [Vec<f32>; 5] {
    let (mut s, mut a, mut r, mut d, mut s2) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for row in rows.chunks_exact(2 * state + action + 2) {
        s.extend_from_slice(&row[..state]);
        a.extend_from_slice(&row[state..state + action]);
        r.push(row[state + action]);
        d.push(row[state + action + 1]);
        s2.extend_from_slice(&row[state + action + 2..]);
    }
    [s, a, r, d, s2]
}

impl FlatBatch {
    /// From rows `[s, a, r, done, s']` and the training-task index of each row.
    pub fn from_rows(rows: &[f32], tasks: &[usize], shape: FlatShape, device: &Device) -> Self {
        let (sd, ad) = (shape.state, shape.action);
        let n = rows.len() / (2 * sd + ad + 2);
        assert_eq!(n, tasks.len(), "one task index per row");
        let [s, a, r, d, s2] = columns(rows, sd, ad);
        let tensor = |v: Vec<f32>, cols: usize| Tensor::<2>::from_data(TensorData::new(v, [n, cols]), device);
        let x = with_task_one_hot(&s, sd, tasks, shape.tasks);
        let x2 = with_task_one_hot(&s2, sd, tasks, shape.tasks);
        FlatBatch {
            x: tensor(x, sd + shape.tasks),
            a: tensor(a, ad),
            r: tensor(r, 1),
            done: tensor(d, 1),
            s2: tensor(s2, sd),
            x2: tensor(x2, sd + shape.tasks),
            groups: row_groups(tasks),
        }
    }

    /// PEARL's batch: rows `[s, a, r, done, s']` conditioned on the latents `e` (`[n, e_dim]`,
    /// with the encoder's graph in meta-training, constant at meta-test); `x2` sees `e` detached.
    /// One row group: the rows carry a latent, not a task index.
    pub fn with_latent(rows: &[f32], e: Tensor<2>, state: usize, action: usize, device: &Device) -> Self {
        let n = rows.len() / (2 * state + action + 2);
        let [s, a, r, d, s2] = columns(rows, state, action);
        let tensor = |v: Vec<f32>, cols: usize| Tensor::<2>::from_data(TensorData::new(v, [n, cols]), device);
        let (s, s2) = (tensor(s, state), tensor(s2, state));
        FlatBatch {
            x: Tensor::cat(vec![s, e.clone()], 1),
            x2: Tensor::cat(vec![s2.clone(), e.detach()], 1),
            a: tensor(a, action),
            r: tensor(r, 1),
            done: tensor(d, 1),
            s2,
            groups: vec![RowGroup { group: 0, start: 0, len: n }],
        }
    }
}

/// `(s ⊕ one-hot, a)` pairs from `B_on` for the behaviour-cloning term.
pub struct BcBatch {
    pub x: Tensor<2>,
    pub a: Tensor<2>,
}

/// The numbers of one π_imp update.
#[derive(Debug, Clone, Copy, Default)]
pub struct FlatMetrics {
    pub critic_loss: f64,
    pub policy_loss: f64,
    pub q_mean: f64,
    /// Mean log π_imp of the sampled actions (−entropy).
    pub log_pi: f64,
    pub alpha: f64,
    /// Mean −log π_imp(a|s,i) on `B_on` pairs (0 without a BC batch).
    pub bc_nll: f64,
    pub rnd_loss: f64,
    /// Mean normalised intrinsic reward of the batch.
    pub intrinsic: f64,
}

/// π_imp, Q_imp, Q̄_imp, RND and their optimizers, and α.
pub struct FlatSac {
    pub policy: ImpPolicy,
    pub critic: TwinQ,
    pub target: TwinQ,
    pub rnd: Rnd,
    pub alpha: KlCoefficient,
    pub settings: FlatSettings,
    policy_optim: ModuleOptimizer,
    critic_optim: ModuleOptimizer,
    rnd_optim: ModuleOptimizer,
    shards: GradShards,
    /// The reparameterisation noise's own generator: its draws do not depend on what else in the
    /// process draws from the device's generator, or when.
    noise: SislRng,
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

impl FlatSac {
    /// A freshly initialised flat SAC with `[sisl.imp]`'s sizes and settings over `tasks` tasks
    /// (SISL's π_imp; SAC's per-test-task policy with `tasks` = 1; PEARL's with `tasks` = dim(e)),
    /// with weights `intrinsic` (δ_int) and `bc` (λ_kld_imp).
    pub fn for_tasks(
        config: &sisl_config::Config,
        dims: sisl_protocol::TrajectoryDims,
        tasks: usize,
        intrinsic: f64,
        bc: f64,
        device: &Device,
    ) -> Self {
        let i = &config.sisl.imp;
        let (sd, ad) = (dims.state, dims.action);
        let input = sd + tasks + ad;
        let settings = FlatSettings {
            gamma: i.gamma,
            tau: i.tau,
            lr: i.lr,
            extrinsic: i.extrinsic,
            intrinsic,
            bc,
            bc_pre_tanh: i.bc_likelihood == sisl_config::sisl::BcLikelihood::PreTanh,
            grad_shards: config.run.threads,
            noise_seed: config.run.seed,
        };
        let alpha = KlCoefficient::entropy(i.entropy_init, i.target_entropy_per_dim * ad as f64, config.high_level.coefficient_lr);
        FlatSac::new(
            i.net.init_policy(sd, tasks, ad, device),
            TwinQ::new(input, &i.net.hidden, i.net.activation, device),
            TwinQ::new(input, &i.net.hidden, i.net.activation, device),
            i.rnd.init(sd, tasks, tasks, device),
            alpha,
            settings,
        )
    }

    /// `target` is a second, independently made critic (see `HighLevelSac::new` for why).
    pub fn new(policy: ImpPolicy, critic: TwinQ, target: TwinQ, rnd: Rnd, alpha: KlCoefficient, settings: FlatSettings) -> Self {
        let target = polyak(target, &critic, 1.0);
        FlatSac {
            policy,
            critic,
            target,
            rnd,
            alpha,
            settings,
            policy_optim: AdamConfig::new().init(),
            critic_optim: AdamConfig::new().init(),
            rnd_optim: AdamConfig::new().init(),
            shards: GradShards::new(settings.grad_shards),
            noise: seeded(settings.noise_seed, NOISE_STREAM),
        }
    }

    /// A copy for fine-tuning on one task (PEARL at meta-test): the same networks, RND and α,
    /// fresh optimizers.
    pub fn fork(&self) -> Self {
        FlatSac {
            policy: self.policy.clone(),
            critic: self.critic.clone(),
            target: self.target.clone(),
            rnd: self.rnd.clone(),
            alpha: self.alpha,
            settings: self.settings,
            policy_optim: AdamConfig::new().init(),
            critic_optim: AdamConfig::new().init(),
            rnd_optim: AdamConfig::new().init(),
            shards: GradShards::new(self.settings.grad_shards),
            noise: self.noise.clone(),
        }
    }

    /// One update of the RND predictor (on its cadence), critic, target, policy and α. A batch without a graph
    /// (every caller but PEARL's meta-training) has its critic and policy gradients computed in
    /// `grad_shards` shards, one thread each ([`GradShards`]).
    pub fn update(&mut self, b: &FlatBatch, bc: Option<&BcBatch>) -> FlatMetrics {
        if b.x.is_tracked() || self.shards.count() == 1 {
            return self.update_with(b, bc, None).0;
        }
        let st = self.settings;
        let n = b.x.dims()[0];
        let mut m = FlatMetrics::default();
        let r_int = self.rnd_step(b, &mut m);
        let eps2 = self.noise(b);
        let (policy, target) = (self.policy.valid(), self.target.valid());
        let (params, parts) = self.shards.grads(&self.critic, n, |critic: &TwinQ, s| {
            let part = CriticInputs { b: b.shard(s), r_int: s.take(&r_int), eps: s.take(&eps2) };
            let (loss, q_mean) = self.critic_loss(critic, &policy, &target, part);
            let w = s.weight(n);
            let terms = [scalar(loss.clone().detach()) * w, q_mean * w];
            (loss.mul_scalar(w), terms)
        });
        [m.critic_loss, m.q_mean] = sum_parts(&parts);
        self.step_critic(params);
        let eps = self.noise(b);
        let critic = self.critic.valid();
        let (params, parts) = self.shards.grads(&self.policy, n, |policy: &ImpPolicy, s| {
            let bc = bc.filter(|_| st.bc != 0.0).and_then(|bc| bc.shard(s));
            let bc_w = bc.as_ref().map_or(0.0, |(_, w)| *w);
            let terms = self.policy_loss(policy, &critic, s.take(&b.x), s.take(&eps), bc.as_ref().map(|(bc, _)| bc));
            let w = s.weight(n);
            let total = terms.rl.mul_scalar(w) + terms.bc.map_or_else(|| Tensor::zeros([1], &b.x.device()), |t| t.mul_scalar(st.bc * bc_w));
            let parts = [scalar(total.clone().detach()), terms.log_pi * w, terms.bc_nll * bc_w];
            (total, parts)
        });
        [m.policy_loss, m.log_pi, m.bc_nll] = sum_parts(&parts);
        self.policy = self.policy_optim.step(st.lr, self.policy.clone(), params);
        self.finish_update(&mut m);
        m
    }

    /// [`Self::update`] on the whole batch at once where `extra` (PEARL: the task encoder's KL
    /// term) joins the critic's loss; returns the critic step's gradients too, for whatever else is
    /// in its graph (PEARL: the encoder that made the latent half of `b.x`). The policy sees `b.x`
    /// detached.
    pub fn update_with(&mut self, b: &FlatBatch, bc: Option<&BcBatch>, extra: Option<Tensor<1>>) -> (FlatMetrics, Gradients) {
        let st = self.settings;
        let mut m = FlatMetrics::default();
        let r_int = self.rnd_step(b, &mut m);
        let eps2 = self.noise(b);
        let (policy, target) = (self.policy.valid(), self.target.valid());
        let inputs = CriticInputs { b: b.shard(Shard { index: 0, count: 1 }), r_int, eps: eps2 };
        let (loss, q_mean) = self.critic_loss(&self.critic, &policy, &target, inputs);
        m.q_mean = q_mean;
        m.critic_loss = scalar(loss.clone().detach());
        let loss = match extra {
            Some(extra) => loss + extra,
            None => loss,
        };
        let mut critic_grads = loss.backward();
        self.step_critic(GradientsParams::from_module(&mut critic_grads, &self.critic));
        let eps = self.noise(b);
        let critic = self.critic.valid();
        let bc = bc.filter(|_| st.bc != 0.0).map(|bc| BcBatch { x: bc.x.clone(), a: bc.a.clone() });
        let terms = self.policy_loss(&self.policy, &critic, b.x.clone().detach(), eps, bc.as_ref());
        let loss = match terms.bc {
            Some(nll) => terms.rl + nll.mul_scalar(st.bc),
            None => terms.rl,
        };
        m.policy_loss = scalar(loss.clone().detach());
        (m.log_pi, m.bc_nll) = (terms.log_pi, terms.bc_nll);
        let mut grads = loss.backward();
        let params = GradientsParams::from_module(&mut grads, &self.policy);
        self.policy = self.policy_optim.step(st.lr, self.policy.clone(), params);
        self.finish_update(&mut m);
        (m, critic_grads)
    }

    /// δ_int's reward of the batch's next states (zeros without RND), and the RND predictor's step
    /// when this batch is one of its `train_every` ([`Rnd::step`]); the bonus and the predictor's
    /// loss into `m`. RND sees s′ with the policy's task columns (`x2` past the state).
    fn rnd_step(&mut self, b: &FlatBatch, m: &mut FlatMetrics) -> Tensor<2> {
        if self.settings.intrinsic == 0.0 {
            return b.r.zeros_like();
        }
        let (sd, w) = (b.s2.dims()[1], b.x2.dims()[1]);
        let step = self.rnd.step(b.s2.clone(), b.x2.clone().narrow(1, sd, w - sd), &b.groups);
        m.intrinsic = scalar(step.bonus.clone().mean());
        m.rnd_loss = step.loss_value;
        if let Some(loss) = step.loss {
            let mut grads = loss.backward();
            let params = GradientsParams::from_module(&mut grads, &self.rnd);
            self.rnd = self.rnd_optim.step(self.settings.lr, self.rnd.clone(), params);
        }
        step.bonus
    }

    /// Standard-normal noise for one reparameterised action per row, drawn for the whole batch.
    fn noise(&mut self, b: &FlatBatch) -> Tensor<2> {
        standard_normal(&mut self.noise, b.a.dims(), &b.a.device())
    }

    /// The twin-Q regression loss on `inputs` and the mean Q1: the target from π_imp (`policy`,
    /// a copy without autodiff) and Q̄_imp (`target`, likewise) on the next states.
    fn critic_loss(&self, critic: &TwinQ, policy: &ImpPolicy, target: &TwinQ, inputs: CriticInputs) -> (Tensor<1>, f64) {
        let st = self.settings;
        let CriticInputs { b, r_int, eps } = inputs;
        let y = {
            let x2 = b.x2.clone().inner();
            let (a2, logp2) = policy.forward(x2.clone()).rsample_with(eps.inner());
            let v = target.min(Tensor::cat(vec![x2, a2], 1)) - logp2.mul_scalar(self.alpha.value());
            let r = b.r.clone().inner().mul_scalar(st.extrinsic) + r_int.inner().mul_scalar(st.intrinsic);
            r + b.done.clone().inner().neg().add_scalar(1.0).mul(v).mul_scalar(st.gamma)
        };
        let (q1, q2) = critic.forward(Tensor::cat(vec![b.x.clone(), b.a.clone()], 1));
        let q_mean = scalar(q1.clone().mean().detach());
        let loss = ((q1 - y.clone()).square().mean() + (q2 - y).square().mean()).mul_scalar(0.5);
        (loss, q_mean)
    }

    /// Adam on the critic, then the Polyak step of the target.
    fn step_critic(&mut self, params: GradientsParams) {
        self.critic = self.critic_optim.step(self.settings.lr, self.critic.clone(), params);
        self.target = polyak(self.target.clone(), &self.critic, self.settings.tau);
    }

    /// α·log π − min Q on states `x` (the action drawn with `eps`; `critic` a copy without
    /// autodiff, so only the action carries gradient into it), and −log π on B_on's pairs.
    fn policy_loss(&self, policy: &ImpPolicy, critic: &TwinQ, x: Tensor<2>, eps: Tensor<2>, bc: Option<&BcBatch>) -> PolicyTerms {
        let (a, logp) = policy.forward(x.clone()).rsample_with(eps);
        let q = critic.min(Tensor::cat(vec![x, a], 1));
        let rl = (logp.clone().mul_scalar(self.alpha.value()) - q).mean();
        let bc = bc.map(|bc| {
            let pi = policy.forward(bc.x.clone());
            let log_p = if self.settings.bc_pre_tanh { pi.log_prob_pre_tanh(bc.a.clone()) } else { pi.log_prob(bc.a.clone()) };
            log_p.neg().mean()
        });
        let bc_nll = bc.as_ref().map_or(0.0, |t| scalar(t.clone().detach()));
        PolicyTerms { rl, bc, log_pi: scalar(logp.mean().detach()), bc_nll }
    }

    /// α's step from the batch's log π.
    fn finish_update(&mut self, m: &mut FlatMetrics) {
        m.alpha = self.alpha.update(m.log_pi);
    }
}

/// One shard's critic inputs: the transitions, their intrinsic reward and the target's noise.
struct CriticInputs {
    b: FlatBatch,
    r_int: Tensor<2>,
    eps: Tensor<2>,
}

/// The policy loss's parts: the RL term (a mean over the rows), the BC NLL (a mean over B_on's
/// pairs, unweighted) and the metrics.
struct PolicyTerms {
    rl: Tensor<1>,
    bc: Option<Tensor<1>>,
    log_pi: f64,
    bc_nll: f64,
}

impl FlatBatch {
    /// The rows of one shard, for the critic's loss (RND ran on the whole batch: no row groups).
    fn shard(&self, s: Shard) -> FlatBatch {
        FlatBatch {
            x: s.take(&self.x),
            a: s.take(&self.a),
            r: s.take(&self.r),
            done: s.take(&self.done),
            s2: s.take(&self.s2),
            x2: s.take(&self.x2),
            groups: Vec::new(),
        }
    }
}

impl BcBatch {
    /// One shard's pairs and their share of the BC mean (none for a shard with no pairs).
    fn shard(&self, s: Shard) -> Option<(BcBatch, f64)> {
        let n = self.x.dims()[0];
        (!s.rows(n).is_empty()).then(|| (BcBatch { x: s.take(&self.x), a: s.take(&self.a) }, s.weight(n)))
    }
}

#[cfg(test)]
#[path = "flat_sac_tests.rs"]
mod tests;

//! KL-regularised SAC on the high level (SPEC §1): twin Q_h with Polyak targets, π_h as a residual on the frozen skill prior, the increase-only λ; the task latent enters as part of the state.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use sisl_nets::{DiagGaussian, HighPolicy, KlCoefficient, SkillModel, TwinQ, clipped_kl, polyak};

/// Hyper-parameters of one SAC learner.
#[derive(Debug, Clone, Copy)]
pub struct SacSettings {
    pub gamma: f64,
    pub tau: f64,
    pub lr: f64,
    pub kl_clip: f64,
}

/// A sampled batch of high-level transitions, with the task latent of each row.
///
/// # Shapes
/// `s`, `s2`: `[n, state]`; `z`: `[n, z]`; `r`, `done`: `[n, 1]`
pub struct SacBatch {
    pub s: Tensor<2>,
    pub z: Tensor<2>,
    pub r: Tensor<2>,
    pub done: Tensor<2>,
    pub s2: Tensor<2>,
}

impl SacBatch {
    /// From rows `[s, z, r, done, s']`.
    pub fn from_rows(rows: Vec<f32>, state: usize, z: usize, device: &Device) -> Self {
        let w = 2 * state + z + 2;
        let n = rows.len() / w;
        let all = Tensor::<2>::from_data(TensorData::new(rows, [n, w]), device);
        SacBatch {
            s: all.clone().narrow(1, 0, state),
            z: all.clone().narrow(1, state, z),
            r: all.clone().narrow(1, state + z, 1),
            done: all.clone().narrow(1, state + z + 1, 1),
            s2: all.narrow(1, state + z + 2, state),
        }
    }
}

/// The numbers of one update.
#[derive(Debug, Clone, Copy, Default)]
pub struct SacMetrics {
    pub critic_loss: f64,
    pub policy_loss: f64,
    pub q_mean: f64,
    /// Mean KL(π_h ‖ p) on the batch.
    pub kl: f64,
    pub alpha: f64,
}

/// Plain copies (no autodiff) of π_h, Q̄_h and Q_h; see [`HighLevelSac::plain_nets`].
pub struct PlainNets {
    pub policy: HighPolicy,
    pub target: TwinQ,
    pub critic: TwinQ,
}

/// π_h, Q_h, the target Q̄_h, their optimizers and λ.
pub struct HighLevelSac {
    pub policy: HighPolicy,
    pub critic: TwinQ,
    pub target: TwinQ,
    policy_optim: ModuleOptimizer,
    critic_optim: ModuleOptimizer,
    pub alpha: KlCoefficient,
    pub settings: SacSettings,
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

impl HighLevelSac {
    /// π_h, Q_h, Q̄_h and λ freshly initialised with `[high_level]`'s sizes and settings.
    pub fn fresh(config: &sisl_config::Config, dims: sisl_protocol::TrajectoryDims, device: &Device) -> Self {
        let hl = &config.high_level;
        let input = dims.state + hl.net.e_dim + dims.z;
        let policy = hl.net.init_policy(dims.state, dims.z, device);
        let critic = TwinQ::new(input, &hl.net.hidden, hl.net.activation, device);
        let target = TwinQ::new(input, &hl.net.hidden, hl.net.activation, device);
        let settings = SacSettings { gamma: hl.gamma, tau: hl.tau, lr: hl.lr, kl_clip: hl.kl_clip };
        let alpha = KlCoefficient::new(hl.policy_kl_init, hl.policy_target_kl, hl.coefficient_lr);
        HighLevelSac::new(policy, critic, target, alpha, settings)
    }

    /// `target` is a second, independently made critic of the same shape: it becomes a copy of
    /// `critic`. (Not a clone: a burn parameter that is still lazily initialised shares its
    /// require-grad flag with its clones, so `no_grad` on a clone would freeze the critic too.)
    pub fn new(policy: HighPolicy, critic: TwinQ, target: TwinQ, alpha: KlCoefficient, settings: SacSettings) -> Self {
        let target = polyak(target, &critic, 1.0);
        HighLevelSac {
            policy,
            critic,
            target,
            policy_optim: AdamConfig::new().init(),
            critic_optim: AdamConfig::new().init(),
            alpha,
            settings,
        }
    }

    /// π_h, Q̄_h and Q_h as plain copies without autodiff: what the TD target and the policy
    /// step read but do not differentiate (made once per update, shared by its gradient shards).
    pub fn plain_nets(&self) -> PlainNets {
        PlainNets { policy: self.policy.valid(), target: self.target.valid(), critic: self.critic.valid() }
    }

    /// The TD loss of `critic` (Q_h or a shard's fork of it); `e` (per row) may carry gradients to
    /// the task encoder, the target uses it detached; `eps2` (`[n, z]`, standard normal) draws the
    /// next skill. The prior `p(·|s')` comes from the frozen `skills` (a plain copy).
    pub fn critic_loss(
        &self,
        critic: &TwinQ,
        plain: &PlainNets,
        b: &SacBatch,
        e: Tensor<2>,
        skills: &SkillModel,
        eps2: Tensor<2>,
    ) -> (Tensor<1>, f64) {
        let target = {
            // Without autodiff throughout: nothing here is differentiated.
            let prior2 = skills.prior(b.s2.clone().inner());
            let s2e = Tensor::cat(vec![b.s2.clone().inner(), e.clone().inner()], 1);
            let pi2 = plain.policy.forward(s2e.clone(), &prior2);
            let z2 = pi2.rsample_with(eps2.inner());
            let kl2 = clipped_kl(pi2.kl(&prior2), self.settings.kl_clip);
            let q2 = plain.target.min(Tensor::cat(vec![s2e, z2], 1));
            let v = q2 - kl2.mul_scalar(self.alpha.value());
            b.r.clone().inner() + b.done.clone().inner().neg().add_scalar(1.0).mul(v).mul_scalar(self.settings.gamma)
        };
        let (q1, q2) = critic.forward(Tensor::cat(vec![b.s.clone(), e, b.z.clone()], 1));
        let q_mean = scalar(q1.clone().mean().detach());
        let loss = ((q1 - target.clone()).square().mean() + (q2 - target).square().mean()).mul_scalar(0.5);
        (loss, q_mean)
    }

    /// Adam on the critic from its gradients, then the Polyak step of the target.
    pub fn step_critic(&mut self, params: GradientsParams) {
        self.critic = self.critic_optim.step(self.settings.lr, self.critic.clone(), params);
        self.target = polyak(self.target.clone(), &self.critic, self.settings.tau);
    }

    /// `λ·KL(π_h ‖ p) − min Q(s, e, z̃)` of `policy` (π_h or a shard's fork) with e detached and
    /// z̃ drawn with `eps` (`[n, z]`), Q through the plain critic: the gradient reaches z̃ (and
    /// π_h), and no time goes into the critic's own weight gradients. Returns the loss and the
    /// mean KL.
    pub fn policy_loss(
        &self,
        policy: &HighPolicy,
        plain: &PlainNets,
        s: Tensor<2>,
        e: Tensor<2>,
        skills: &SkillModel,
        eps: Tensor<2>,
    ) -> (Tensor<1>, f64) {
        let prior = skills.prior(s.clone().inner());
        let se = Tensor::cat(vec![s, e.detach()], 1);
        let pi: DiagGaussian = policy.forward(se.clone(), &prior);
        let z = pi.rsample_with(eps);
        let kl = pi.kl(&prior);
        let q = plain.critic.min(Tensor::cat(vec![se, z], 1));
        let kl_value = scalar(kl.clone().mean().detach());
        ((kl.mul_scalar(self.alpha.value()) - q).mean(), kl_value)
    }

    /// Adam on π_h from its gradients, then λ's step toward the target KL.
    pub fn step_policy(&mut self, params: GradientsParams, kl: f64) {
        self.policy = self.policy_optim.step(self.settings.lr, self.policy.clone(), params);
        self.alpha.update(kl);
    }

    /// A full update with a fixed latent per row (meta-test, SPiRL): critic, target, policy, λ.
    pub fn update_fixed(&mut self, b: &SacBatch, e: Tensor<2>, skills: &SkillModel) -> SacMetrics {
        let plain = self.plain_nets();
        let skills = skills.valid();
        let noise = || Tensor::random(b.z.shape(), Distribution::Normal(0.0, 1.0), &b.z.device());
        let (loss, q_mean) = self.critic_loss(&self.critic, &plain, b, e.clone(), &skills, noise());
        let critic_loss = scalar(loss.clone().detach());
        let mut grads = loss.backward();
        self.step_critic(GradientsParams::from_module(&mut grads, &self.critic));
        let plain = self.plain_nets();
        let (loss, kl) = self.policy_loss(&self.policy, &plain, b.s.clone(), e, &skills, noise());
        let policy_loss = scalar(loss.clone().detach());
        let params = GradientsParams::from_grads(loss.backward(), &self.policy);
        self.step_policy(params, kl);
        SacMetrics { critic_loss, policy_loss, q_mean, kl, alpha: self.alpha.value() }
    }

    /// Weights of π_h, Q_h and Q̄_h.
    pub fn to_bytes(&self) -> [Vec<u8>; 3] {
        [sisl_nets::weights::to_bytes(&self.policy), sisl_nets::weights::to_bytes(&self.critic), sisl_nets::weights::to_bytes(&self.target)]
    }

    /// A copy for fine-tuning on one task: same weights, fresh optimizers (Algorithm 2), λ given.
    pub fn fork(&self, alpha: KlCoefficient, settings: SacSettings) -> Self {
        HighLevelSac {
            policy: self.policy.clone(),
            critic: self.critic.clone(),
            target: self.target.clone(),
            policy_optim: AdamConfig::new().init(),
            critic_optim: AdamConfig::new().init(),
            alpha,
            settings,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Module;
    use sisl_nets::{HighLevelNetConfig, SkillModelConfig};

    fn setup() -> (HighLevelSac, SkillModel, Device) {
        let device = Device::flex().autodiff();
        device.seed(5);
        let skills = SkillModelConfig { decoder_hidden: vec![8], prior_hidden: vec![8], encoder_hidden: 8, ..Default::default() }
            .for_dims(4, 2)
            .init(&device)
            .no_grad();
        let net = HighLevelNetConfig { hidden: vec![16], e_dim: 2, ..HighLevelNetConfig::default() };
        let policy = net.init_policy(4, 10, &device);
        let critic = TwinQ::new(4 + 2 + 10, &[16], net.activation, &device);
        let target = TwinQ::new(4 + 2 + 10, &[16], net.activation, &device);
        // γ = 0: the TD target is the reward itself, so the critic must fit it.
        let settings = SacSettings { gamma: 0.0, tau: 0.5, lr: 1e-2, kl_clip: 5.0 };
        (HighLevelSac::new(policy, critic, target, KlCoefficient::new(0.01, 1.0, 3e-4), settings), skills, device)
    }

    #[test]
    fn updates_fit_the_critic_to_a_fixed_batch() {
        let (mut sac, skills, device) = setup();
        let rows: Vec<f32> = (0..32 * 20).map(|i| ((i * 13 % 17) as f32) / 17.0).collect();
        let batch = SacBatch::from_rows(rows, 4, 10, &device);
        let e = Tensor::<2>::zeros([32, 2], &device);
        let first = sac.update_fixed(&batch, e.clone(), &skills).critic_loss;
        let mut last = first;
        for _ in 0..300 {
            last = sac.update_fixed(&batch, e.clone(), &skills).critic_loss;
        }
        assert!(last < 0.1 * first, "critic loss {first} -> {last}");
    }

    #[test]
    fn the_target_starts_as_a_copy_and_stays_out_of_the_graph() {
        let (sac, _, device) = setup();
        let x = Tensor::<2>::ones([3, 16], &device);
        let (a, b) = (sac.critic.min(x.clone()), sac.target.min(x));
        assert_eq!(a.clone().into_data().try_to_vec::<f32>().unwrap(), b.into_data().try_to_vec::<f32>().unwrap());
        // The online critic still tracks gradients after the target was made from it.
        let grads = a.sum().backward();
        let mut n = 0;
        struct Count<'a>(&'a burn::tensor::Gradients, &'a mut usize);
        impl burn::module::ModuleVisitor for Count<'_> {
            fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
                *self.1 += p.val().grad(self.0).is_some() as usize;
            }
        }
        sac.critic.visit(&mut Count(&grads, &mut n));
        assert!(n > 0);
    }

    /// Every parameter gradient of `module` in `grads`, in visiting order (absent ones as an empty entry).
    fn param_grads<M: Module>(module: &M, grads: &burn::tensor::Gradients) -> Vec<Vec<f32>> {
        struct Collect<'a>(&'a burn::tensor::Gradients, Vec<Vec<f32>>);
        impl burn::module::ModuleVisitor for Collect<'_> {
            fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
                self.1.push(p.val().grad(self.0).map(|g| g.into_data().try_to_vec::<f32>().unwrap()).unwrap_or_default());
            }
        }
        let mut c = Collect(grads, Vec::new());
        module.visit(&mut c);
        c.1
    }

    /// The policy step reads Q through a plain copy of the critic: the gradient must still reach
    /// z̃ and π_h through it, as through the tracked critic (only the critic's own weight
    /// gradients are left out).
    #[test]
    fn the_policy_gradient_through_the_plain_critic_equals_the_tracked_one() {
        let (sac, skills, device) = setup();
        let skills = skills.valid();
        let s = Tensor::<2>::from_data(
            TensorData::new((0..8 * 4).map(|k| ((k * 7 % 11) as f32) / 5.0 - 1.0).collect::<Vec<f32>>(), [8, 4]),
            &device,
        );
        let e = Tensor::<2>::from_data(TensorData::new((0..8 * 2).map(|k| (k % 3) as f32 - 1.0).collect::<Vec<f32>>(), [8, 2]), &device);
        let eps = Tensor::<2>::from_data(
            TensorData::new((0..8 * 10).map(|k| ((k * 5 % 13) as f32) / 6.0 - 1.0).collect::<Vec<f32>>(), [8, 10]),
            &device,
        );
        let plain = sac.plain_nets();
        let (loss, _) = sac.policy_loss(&sac.policy, &plain, s.clone(), e.clone(), &skills, eps.clone());
        let through_plain = param_grads(&sac.policy, &loss.backward());
        let tracked = PlainNets { critic: sac.critic.clone(), ..sac.plain_nets() };
        let (loss, _) = sac.policy_loss(&sac.policy, &tracked, s.clone(), e.clone(), &skills, eps.clone());
        let through_tracked = param_grads(&sac.policy, &loss.backward());
        // Without the Q term: the KL alone (what a dropped critic gradient would leave).
        let zero_q = PlainNets { critic: sac.critic.clone().map(&mut Zero), ..sac.plain_nets() };
        let (loss, _) = sac.policy_loss(&sac.policy, &zero_q, s, e, &skills, eps);
        let kl_only = param_grads(&sac.policy, &loss.backward());
        assert_eq!(through_plain.len(), through_tracked.len());
        let mut q_matters = false;
        for (k, (a, b)) in through_plain.iter().zip(&through_tracked).enumerate() {
            assert_eq!(a.len(), b.len(), "parameter {k} has a gradient on one side only");
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() <= 1e-5 * (1.0 + y.abs()), "parameter {k}: plain {x} vs tracked {y}");
            }
            q_matters |= a.iter().zip(&kl_only[k]).any(|(x, y)| (x - y).abs() > 1e-4);
        }
        assert!(q_matters, "the Q term changes the policy gradient");
    }

    /// Sets every float parameter to zero (a critic that answers 0 everywhere).
    struct Zero;
    impl burn::module::ModuleMapper for Zero {
        fn map_float<const D: usize>(&mut self, p: burn::module::Param<Tensor<D>>) -> burn::module::Param<Tensor<D>> {
            p.map(|t| t.zeros_like())
        }
    }
}

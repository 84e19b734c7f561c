//! One meta-training update: a batch of tasks' contexts through the task encoder (PEARL-style, prior and posterior groups), then the KL-regularised SAC of π_h over skills (SiMPL, SISL) or the flat SAC of π(a | s, e) (PEARL), with the encoder trained through the critic.

use burn::optim::GradientsParams;
use burn::tensor::{Distribution, Gradients, Tensor, TensorData};
use rand::RngExt;
use sisl_envs::rng::SislRng;
use sisl_nets::DiagGaussian;

use crate::imp_sac::{ImpBatch, ImpMetrics};
use crate::learner::Learner;
use crate::sac::{SacBatch, SacMetrics};

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

/// A sampled batch with its task latents.
struct EncodedBatch {
    /// e per row, with the encoder's graph: `[rows, e_dim]`.
    e: Tensor<2>,
    /// The RL rows, in the buffers' layout.
    rows: Vec<f32>,
    /// Mean KL(q_e(· | c) ‖ N(0, I)) over every task of the batch, with the encoder's graph.
    kl: Tensor<1>,
    /// The same over the posterior group only (what β is tuned on).
    posterior_kl: f64,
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

    /// Draws the prior group (short contexts) and the posterior group of tasks and encodes them.
    fn encoded_batch(&mut self) -> EncodedBatch {
        let hl = self.config.high_level.clone();
        let ready: Vec<usize> = (0..self.rl.len()).filter(|&t| !self.rl[t].is_empty() && !self.enc[t].is_empty()).collect();
        let pick = |rng: &mut SislRng, k: usize| -> Vec<usize> { (0..k).map(|_| ready[rng.random_range(0..ready.len())]).collect() };
        let prior_tasks = pick(&mut self.rng, hl.prior_tasks);
        let post_tasks = pick(&mut self.rng, hl.posterior_tasks);
        let w = self.layout.width();
        let mut es = Vec::new();
        let mut rows_all = Vec::new();
        let mut enc_kl_post = None;
        let mut enc_kl_all = Vec::new();
        for (tasks, context) in [(&prior_tasks, hl.prior_context_size), (&post_tasks, hl.context_size)] {
            if tasks.is_empty() {
                continue;
            }
            let (ctx, rows) = self.sample_group(tasks, context, hl.batch_size);
            let sets = Tensor::<3>::from_data(TensorData::new(ctx, [tasks.len(), context, w]), &self.device);
            let q = self.encoder.forward(sets);
            let kl = q.kl_standard();
            if context == hl.context_size {
                enc_kl_post = Some(kl.clone());
            }
            enc_kl_all.push(kl);
            es.push(per_row_sample(&q, hl.batch_size));
            rows_all.extend(rows);
        }
        let kl = Tensor::cat(enc_kl_all, 0).mean();
        let posterior_kl = enc_kl_post.map(|k| scalar(k.mean().detach())).unwrap_or_else(|| scalar(kl.clone().detach()));
        EncodedBatch { e: Tensor::cat(es, 0), rows: rows_all, kl, posterior_kl }
    }

    /// The encoder's step from the critic's gradients, and β's.
    fn step_encoder(&mut self, grads: &mut Gradients, posterior_kl: f64) {
        let params = GradientsParams::from_module(grads, &self.encoder);
        self.encoder = self.encoder_optim.step(self.config.high_level.lr, self.encoder.clone(), params);
        self.beta.update(posterior_kl);
    }

    /// One update of critic + encoder, policy, λ (or α) and β on a batch of tasks; the SAC
    /// numbers, the encoder's KL, and PEARL's flat-SAC numbers (RND's included).
    pub(crate) fn update(&mut self) -> (SacMetrics, f64, Option<ImpMetrics>) {
        if self.flat.is_some() {
            let (sac, kl, flat) = self.flat_update();
            return (sac, kl, Some(flat));
        }
        let b = self.encoded_batch();
        let batch = SacBatch::from_rows(b.rows, self.layout.state, self.layout.z, &self.device);
        let critic_span = tracing::info_span!("critic_and_encoder").entered();
        let (critic_loss, q_mean) = self.sac.critic_loss(&batch, b.e.clone(), &self.skills);
        let loss = critic_loss.clone() + b.kl.clone().mul_scalar(self.beta.value());
        let mut grads = loss.backward();
        self.sac.step_critic(&mut grads);
        self.step_encoder(&mut grads, b.posterior_kl);
        drop(critic_span);
        let _span = tracing::info_span!("policy").entered();
        let (policy_loss, kl) = self.sac.step_policy(batch.s.clone(), b.e, &self.skills);
        self.updates += 1;
        let m = SacMetrics { critic_loss: scalar(critic_loss.detach()), policy_loss, q_mean, kl, alpha: self.sac.alpha.value() };
        (m, scalar(b.kl.detach()), None)
    }

    /// PEARL: the flat SAC on rows conditioned on e, the encoder's KL term in the critic's loss.
    /// `kl` is NaN (there is no prior to be close to); `alpha` is the entropy temperature.
    fn flat_update(&mut self) -> (SacMetrics, f64, ImpMetrics) {
        let b = self.encoded_batch();
        let batch = ImpBatch::with_latent(&b.rows, b.e, self.layout.state, self.layout.z, &self.device);
        let extra = b.kl.clone().mul_scalar(self.beta.value());
        let flat = self.flat.as_mut().expect("a PEARL learner");
        let _span = tracing::info_span!("flat_sac_and_encoder").entered();
        let (m, mut grads) = flat.update_with(&batch, None, Some(extra));
        self.step_encoder(&mut grads, b.posterior_kl);
        self.updates += 1;
        let sac = SacMetrics { critic_loss: m.critic_loss, policy_loss: m.policy_loss, q_mean: m.q_mean, kl: f64::NAN, alpha: m.alpha };
        (sac, scalar(b.kl.detach()), m)
    }
}

/// e per row: each task's posterior sampled independently for each of its `batch` rows.
fn per_row_sample(q: &DiagGaussian, batch: usize) -> Tensor<2> {
    let [t, e] = q.mean.dims();
    let rep = |x: Tensor<2>| x.unsqueeze_dim::<3>(1).repeat_dim(1, batch).reshape([t * batch, e]);
    let mean = rep(q.mean.clone());
    let std = rep(q.std());
    let eps = Tensor::random([t * batch, e], Distribution::Normal(0.0, 1.0), &mean.device());
    mean + std * eps
}

//! Tests of π_imp's SAC: the task-conditioned bandit, the BC pull, PEARL's latent-conditioned case, and sharded updates against whole-batch ones.

use super::*;
use rand::RngExt;
use sisl_core::rng::seeded;
use sisl_nets::{ImpNetConfig, RndConfig};

const SHAPE: FlatShape = FlatShape { state: 1, action: 1, tasks: 2 };

/// What the tests share: γ 0.99, τ 0.05, lr 3e-3, the task reward only, the exact BC
/// likelihood, the whole batch at once; each test sets what it is about.
const BASE: FlatSettings = FlatSettings {
    gamma: 0.99,
    tau: 0.05,
    lr: 3e-3,
    extrinsic: 1.0,
    intrinsic: 0.0,
    bc: 0.0,
    bc_pre_tanh: false,
    grad_shards: 1,
    noise_seed: 0,
};

fn sac(device: &Device, settings: FlatSettings) -> FlatSac {
    let net = ImpNetConfig { hidden: vec![32, 32], ..ImpNetConfig::default() };
    let input = SHAPE.state + SHAPE.tasks + SHAPE.action;
    FlatSac::new(
        net.init_policy(SHAPE.state, SHAPE.tasks, SHAPE.action, device),
        TwinQ::new(input, &net.hidden, net.activation, device),
        TwinQ::new(input, &net.hidden, net.activation, device),
        RndConfig { hidden: vec![16], output: 4, input_dropout: 0.0, ..RndConfig::default() }.init(
            SHAPE.state,
            SHAPE.tasks,
            SHAPE.tasks,
            device,
        ),
        KlCoefficient::entropy(0.05, -1.0, 3e-4),
        settings,
    )
}

#[test]
fn a_sharded_update_is_the_whole_batch_update_up_to_rounding() {
    // Every term on: critic with RND's reward, policy with the BC pull (9 pairs over 2 shards).
    let device = Device::flex().autodiff();
    device.seed(8);
    let settings = FlatSettings { gamma: 0.9, intrinsic: 0.5, bc: 0.7, noise_seed: 8, ..BASE };
    let first = sac(&device, settings);
    // Both start from the same networks and noise generator (a fork), one on the whole batch.
    let run = |mut s: FlatSac, grad_shards: usize| {
        s.settings.grad_shards = grad_shards;
        s.shards = GradShards::new(grad_shards);
        let mut rng = seeded(8, 0);
        let bc = BcBatch { x: task_inputs(1, 9, &device), a: Tensor::<2>::ones([9, 1], &device).mul_scalar(0.3) };
        let mut m = FlatMetrics::default();
        for _ in 0..3 {
            let (rows, tasks) = bandit(101, &mut rng);
            m = s.update(&FlatBatch::from_rows(&rows, &tasks, SHAPE, &device), Some(&bc));
        }
        let x = Tensor::cat(vec![task_inputs(0, 1, &device), task_inputs(1, 1, &device)], 0);
        let q = s.critic.min(Tensor::cat(vec![x.clone(), Tensor::zeros([2, 1], &device)], 1));
        let out = [s.policy.forward(x).mean, q].map(|t| t.into_data().try_to_vec::<f32>().unwrap());
        (m, out.concat())
    };
    let (whole, w_out) = run(first.fork(), 1);
    let (split, s_out) = run(first.fork(), 2);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * a.abs().max(1.0);
    for (a, b) in [
        (whole.critic_loss, split.critic_loss),
        (whole.policy_loss, split.policy_loss),
        (whole.bc_nll, split.bc_nll),
        (whole.log_pi, split.log_pi),
        (whole.q_mean, split.q_mean),
    ] {
        assert!(close(a, b), "{whole:?} vs {split:?}");
    }
    for (a, b) in w_out.iter().zip(&s_out) {
        assert!((a - b).abs() <= 1e-4 * a.abs().max(1.0), "after three updates: {a} vs {b}");
    }
}

/// One-step bandit: task 0 pays a, task 1 pays −a. π_imp must learn the sign from the one-hot.
fn bandit(n: usize, rng: &mut impl rand::Rng) -> (Vec<f32>, Vec<usize>) {
    let (mut rows, mut tasks) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let task = rng.random_range(0..2usize);
        let a: f32 = rng.random_range(-1.0..1.0);
        let r = if task == 0 { a } else { -a };
        rows.extend_from_slice(&[0.0, a, r, 1.0, 0.0]);
        tasks.push(task);
    }
    (rows, tasks)
}

/// `n` copies of the bandit's one state with `task`'s one-hot.
fn task_inputs(task: usize, n: usize, device: &Device) -> Tensor<2> {
    let x = with_task_one_hot(&vec![0.0; n], 1, &vec![task; n], 2);
    Tensor::<2>::from_data(TensorData::new(x, [n, 3]), device)
}

fn mean_action(s: &FlatSac, task: usize, device: &Device) -> f32 {
    s.policy.forward(task_inputs(task, 1, device)).mode().into_scalar::<f32>()
}

#[test]
fn learns_the_task_conditioned_bandit() {
    let device = Device::flex().autodiff();
    device.seed(5);
    let mut rng = seeded(5, 0);
    let settings = FlatSettings { intrinsic: 0.01, grad_shards: 2, ..BASE };
    let mut s = sac(&device, settings);
    let mut last = FlatMetrics::default();
    for _ in 0..300 {
        let (rows, tasks) = bandit(128, &mut rng);
        last = s.update(&FlatBatch::from_rows(&rows, &tasks, SHAPE, &device), None);
    }
    let (a0, a1) = (mean_action(&s, 0, &device), mean_action(&s, 1, &device));
    assert!(a0 > 0.5 && a1 < -0.5, "task 0 → {a0}, task 1 → {a1}");
    assert!(last.critic_loss.is_finite() && last.rnd_loss > 0.0 && last.alpha > 0.0);
}

#[test]
fn the_bc_term_pulls_toward_online_actions() {
    // No reward at all: only behaviour cloning toward a = 0.6 for task 1 shapes the policy.
    let device = Device::flex().autodiff();
    device.seed(6);
    let mut rng = seeded(6, 0);
    let settings = FlatSettings { extrinsic: 0.0, bc: 1.0, grad_shards: 2, ..BASE };
    let mut s = sac(&device, settings);
    let bc = BcBatch { x: task_inputs(1, 64, &device), a: Tensor::<2>::ones([64, 1], &device).mul_scalar(0.6) };
    let before = share_of_samples_near(&s, 1, 0.6, &device);
    let mut nll = Vec::new();
    for _ in 0..200 {
        let (rows, tasks) = bandit(64, &mut rng);
        nll.push(s.update(&FlatBatch::from_rows(&rows, &tasks, SHAPE, &device), Some(&bc)).bc_nll);
    }
    let a1 = mean_action(&s, 1, &device);
    assert!((a1 - 0.6).abs() < 0.15, "task 1 → {a1}");
    // The sampled actions, not just the mode, gather at the cloned action. (The NLL of one step
    // is no measure: the targets are a point mass, so log σ falls toward its −20 floor and the
    // NLL swings with every small move of the mean.)
    let after = share_of_samples_near(&s, 1, 0.6, &device);
    assert!(before < 0.5 && after > 0.9, "share of samples within 0.15 of 0.6: {before} → {after}");
    assert!(nll.iter().all(|v| v.is_finite()), "{nll:?}");
}

#[test]
fn the_pre_tanh_likelihood_keeps_the_bc_term_bounded_at_saturated_actions() {
    // Cloned actions of exactly ±1: the exact tanh likelihood's NLL is atanh's edge (≈ +12.7 per
    // dimension of log-det alone), the release's pre-tanh Gaussian one stays near its value at 1.
    let device = Device::flex().autodiff();
    device.seed(6);
    let nll = |pre_tanh: bool| {
        let settings = FlatSettings { extrinsic: 0.0, bc: 1.0, bc_pre_tanh: pre_tanh, ..BASE };
        let mut s = sac(&device, settings);
        let bc = BcBatch { x: task_inputs(1, 64, &device), a: Tensor::<2>::ones([64, 1], &device) };
        let (rows, tasks) = bandit(64, &mut seeded(6, 0));
        s.update(&FlatBatch::from_rows(&rows, &tasks, SHAPE, &device), Some(&bc)).bc_nll
    };
    let (exact, pre) = (nll(false), nll(true));
    assert!(exact > 10.0 && pre < 5.0 && pre.is_finite(), "exact {exact}, pre-tanh {pre}");
}

/// The share of 1,000 sampled actions for `task` within 0.15 of `target`.
fn share_of_samples_near(s: &FlatSac, task: usize, target: f32, device: &Device) -> f32 {
    let a = s.policy.forward(task_inputs(task, 1000, device)).rsample().0.into_data().try_to_vec::<f32>().unwrap();
    a.iter().filter(|v| (*v - target).abs() < 0.15).count() as f32 / a.len() as f32
}

#[test]
fn a_latent_conditioned_policy_learns_the_bandit_and_passes_gradients_to_the_latent() {
    // PEARL's case: the task is told by a latent (here ±1, one column), not a one-hot.
    let device = Device::flex().autodiff();
    device.seed(7);
    let mut rng = seeded(7, 0);
    let settings = BASE;
    let net = ImpNetConfig { hidden: vec![32, 32], ..ImpNetConfig::default() };
    let mut s = FlatSac::new(
        net.init_policy(1, 1, 1, &device),
        TwinQ::new(3, &net.hidden, net.activation, &device),
        TwinQ::new(3, &net.hidden, net.activation, &device),
        RndConfig { hidden: vec![16], output: 4, input_dropout: 0.0, ..RndConfig::default() }.init(1, 1, 1, &device),
        KlCoefficient::entropy(0.05, -1.0, 3e-4),
        settings,
    );
    let mut reached = 0;
    for _ in 0..300 {
        let (rows, tasks) = bandit(128, &mut rng);
        let e: Vec<f32> = tasks.iter().map(|&t| if t == 0 { 1.0 } else { -1.0 }).collect();
        let e = Tensor::<2>::from_data(TensorData::new(e, [128, 1]), &device).require_grad();
        let batch = FlatBatch::with_latent(&rows, e.clone(), 1, 1, &device);
        let (_, grads) = s.update_with(&batch, None, None);
        reached += e.grad(&grads).is_some_and(|g| g.abs().sum().into_scalar::<f32>() > 0.0) as usize;
    }
    assert_eq!(reached, 300, "the critic's gradient reaches the latent (and so the encoder) every update");
    let act = |e: f32| {
        let x = Tensor::<2>::from_data(TensorData::new(vec![0.0, e], [1, 2]), &device);
        s.policy.forward(x).mode().into_scalar::<f32>()
    };
    let (a0, a1) = (act(1.0), act(-1.0));
    assert!(a0 > 0.5 && a1 < -0.5, "e = +1 → {a0}, e = −1 → {a1}");
}

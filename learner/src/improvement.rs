//! SISL's learner-side state: π_imp with RND and its buffers `B_imp^i`, the online buffers `B_on^i` of the best trajectories, and the reward model R̂; what the π_h and π_imp episodes of an iteration feed into them, and their updates.

use std::path::Path;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand::RngExt;
use sisl_config::run_dir::ONLINE_BUFFERS;
use sisl_config::{Ablation, Config};
use sisl_core::atomic_file::write_atomic;
use sisl_core::replay::{OnlineBuffer, OnlineTrajectory, load_online_buffers, save_online_buffers};
use sisl_core::rng::SislRng;
use sisl_envs::dataset::{OfflineDataset, offline_start};
use sisl_nets::imp_policy::with_task_one_hot;
use sisl_nets::weights::{load_bytes, to_bytes};
use sisl_nets::{KlCoefficient, RewardModel};
use sisl_protocol::TrajectoryDims;

use crate::buffer::{RowLayout, TransitionRing};
use crate::flat_sac::{BcBatch, FlatBatch, FlatMetrics, FlatSac, FlatShape};

/// Averages over an iteration's π_imp and R̂ updates, and the state of the online buffers.
#[derive(Debug, Clone, Copy, Default)]
pub struct ImprovementMetrics {
    pub imp: FlatMetrics,
    pub imp_updates: usize,
    /// R̂ updates of the iteration (its pre-training included).
    pub reward_updates: usize,
    /// Refinement steps the skill-trainer is told to take for the next iteration.
    pub refine_steps: usize,
    /// Share of π_imp's RL rows drawn from `B_on`'s online trajectories.
    pub online_share: f64,
    pub reward_mse: f64,
    /// R̂'s MSE on the iteration's new π_imp transitions before it trains on them (held out; App.
    /// F.5's measure), NaN before R̂ first trained or without new transitions.
    pub reward_heldout_mse: f64,
    /// Mean over tasks with online trajectories of their mean return in `B_on^i` (Ḡ_on), NaN
    /// when none holds any (the offline start has no observed return).
    pub online_return: f64,
    /// The same mean of their lengths (after the cut at the last reward).
    pub online_length: f64,
    /// Mean over tasks of the share of `B_on^i`'s transitions that are online ones (not the
    /// offline start): how far `B_on` is "dominated by improved trajectories" (§3.1).
    pub online_fraction: f64,
    /// Mean transitions per task in `B_on`.
    pub online_size: f64,
}

/// An iteration's update counts for π_imp and R̂ (see [`sisl_config::Budget`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Steps {
    pub imp: usize,
    pub reward: usize,
}

impl ImprovementMetrics {
    /// Means of `n` flat-SAC updates summed in `sum`, for the π_imp columns (no R̂, no `B_on`):
    /// what PEARL's meta-training and the flat test agents report.
    pub fn flat(sum: FlatMetrics, n: usize) -> Self {
        let mut mean = FlatMetrics::default();
        add(&mut mean, &sum, 1.0 / n.max(1) as f64);
        let nan = f64::NAN;
        ImprovementMetrics {
            imp: mean,
            imp_updates: n,
            online_share: nan,
            reward_mse: nan,
            reward_heldout_mse: nan,
            online_return: nan,
            online_length: nan,
            online_fraction: nan,
            online_size: nan,
            ..ImprovementMetrics::default()
        }
    }
}

/// π_imp, `B_imp^i`, `B_on^i`, R̂.
pub struct Improvement {
    pub sac: FlatSac,
    imp: Vec<TransitionRing>,
    pub online: Vec<OnlineBuffer>,
    pub reward: RewardModel,
    reward_optim: ModuleOptimizer,
    /// R̂ updates taken so far (0: not pre-trained yet).
    pub reward_steps: u64,
    /// R̂'s squared error summed over the π_imp rows stored since the last update, and their count.
    heldout: (f64, usize),
    shape: FlatShape,
    config: Config,
    device: Device,
}

/// Indices of `k` tasks drawn with replacement from `ready`.
fn pick(rng: &mut SislRng, ready: &[usize], k: usize) -> Vec<usize> {
    (0..k).map(|_| ready[rng.random_range(0..ready.len())]).collect()
}

impl Improvement {
    pub fn new(config: &Config, dims: TrajectoryDims, tasks: usize, device: &Device) -> Self {
        let c = &config.sisl;
        let (sd, ad) = (dims.state, dims.action);
        let bc = if c.has(Ablation::NoOnline) { 0.0 } else { c.imp.bc };
        let sac = FlatSac::for_tasks(config, dims, tasks, c.intrinsic(), bc, device);
        let layout = RowLayout { state: sd, z: ad };
        Improvement {
            sac,
            imp: (0..tasks).map(|_| TransitionRing::new(layout, c.imp.buffer_size)).collect(),
            online: (0..tasks).map(|_| OnlineBuffer::new(c.online_capacity, sd, ad)).collect(),
            reward: c.reward_model.init(sd, ad, tasks, device),
            reward_optim: AdamConfig::new().init(),
            reward_steps: 0,
            heldout: (0.0, 0),
            shape: FlatShape { state: sd, action: ad, tasks },
            config: config.clone(),
            device: device.clone(),
        }
    }

    /// Stores the low-level rows `[s, a, r, done, s']` of a π_imp episode of `task`, scoring R̂ on
    /// them first (they are new to it).
    pub fn store_improvement_rows(&mut self, task: usize, rows: &[f32]) -> usize {
        let w = 2 * self.shape.state + self.shape.action + 2;
        if self.reward_steps > 0 && self.config.sisl.relabels() && !rows.is_empty() {
            let (sd, ad) = (self.shape.state, self.shape.action);
            let n = rows.len() / w;
            let (mut st, mut a, mut r) = (Vec::with_capacity(n * sd), Vec::with_capacity(n * ad), Vec::with_capacity(n));
            for row in rows.chunks_exact(w) {
                st.extend_from_slice(&row[..sd]);
                a.extend_from_slice(&row[sd..sd + ad]);
                r.push(row[sd + ad]);
            }
            let (x, y) = self.reward_batch(&st, &a, r, &vec![task; n]);
            let mse = self.reward.loss(x, y).into_scalar::<f32>() as f64;
            self.heldout.0 += mse * n as f64;
            self.heldout.1 += n;
        }
        for r in rows.chunks_exact(w) {
            self.imp[task].push(r);
        }
        rows.len() / w
    }

    /// Whether `B_on` starts from the offline data (see [`sisl_config::SislConfig::online_from_offline`]).
    pub fn starts_from_offline(&self) -> bool {
        self.config.sisl.online_from_offline()
    }

    /// `sisl.online_start = "offline"`: every `B_on^i` starts from a seeded pick of `ds`'s episodes
    /// (the same the skill-trainer picks).
    pub fn start_online_from(&mut self, ds: &OfflineDataset) -> anyhow::Result<()> {
        let (sd, ad) = (self.shape.state, self.shape.action);
        if (ds.obs_dim, ds.act_dim) != (sd, ad) {
            anyhow::bail!("the offline dataset has observation/action sizes {}/{}, the run has {sd}/{ad}", ds.obs_dim, ds.act_dim);
        }
        let c = &self.config;
        self.online = offline_start(ds, self.online.len(), c.sisl.online_capacity, c.run.seed);
        Ok(())
    }

    /// Offers an episode of either policy to `B_on^task`; true when it entered.
    pub fn offer_online(&mut self, task: usize, t: OnlineTrajectory) -> anyhow::Result<bool> {
        if self.config.sisl.has(Ablation::NoOnline) || t.is_empty() {
            return Ok(false);
        }
        self.online[task].offer(t).map_err(|e| anyhow::anyhow!("B_on of task {task}: {e}"))
    }

    /// `steps.imp` π_imp updates (none before `B_imp` holds data) and `steps.reward` R̂ updates.
    pub fn update(&mut self, steps: Steps, rng: &mut SislRng) -> ImprovementMetrics {
        let mut m = ImprovementMetrics::default();
        let ready: Vec<usize> = (0..self.imp.len()).filter(|&t| !self.imp[t].is_empty()).collect();
        let (mut from_online, mut rows) = (0, 0);
        if !ready.is_empty() && steps.imp > 0 {
            let n = steps.imp;
            for _ in 0..n {
                if sisl_protocol::shutdown::requested() {
                    break;
                }
                let _span = tracing::info_span!("imp_update").entered();
                let (got, online, total) = self.update_once(&ready, rng);
                (from_online, rows) = (from_online + online, rows + total);
                add(&mut m.imp, &got, 1.0 / n as f64);
            }
            m.imp_updates = n;
        }
        m.online_share = if rows == 0 { f64::NAN } else { from_online as f64 / rows as f64 };
        (m.reward_mse, m.reward_updates) = self.update_reward_model(steps.reward, rng);
        let (sum, n) = std::mem::take(&mut self.heldout);
        m.reward_heldout_mse = if n == 0 { f64::NAN } else { sum / n as f64 };
        let mean = |v: Vec<f64>| if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 };
        m.online_return = mean(self.online.iter().filter_map(OnlineBuffer::mean_return).collect());
        m.online_length = mean(self.online.iter().filter_map(OnlineBuffer::mean_online_length).collect());
        m.online_fraction = mean(
            self.online.iter().filter(|b| b.transitions() > 0).map(|b| b.rewarded_transitions() as f64 / b.transitions() as f64).collect(),
        );
        m.online_size = self.online.iter().map(|b| b.transitions() as f64).sum::<f64>() / self.online.len().max(1) as f64;
        m
    }

    /// One π_imp update on `tasks_per_update` tasks of `ready`: per task `batch_size` RL rows
    /// drawn uniformly over `B_imp^i ∪ B_on^i`'s online transitions (`imp.replay_online`) and
    /// the BC pairs from all of `B_on^i`. Returns its metrics and how many rows came from `B_on`.
    fn update_once(&mut self, ready: &[usize], rng: &mut SislRng) -> (FlatMetrics, usize, usize) {
        let i = &self.config.sisl.imp;
        let tasks = pick(rng, ready, i.tasks_per_update);
        let (mut rows, mut row_tasks) = (Vec::new(), Vec::new());
        let (mut bs, mut ba, mut bt, mut unused) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut from_online = 0;
        for &t in &tasks {
            let on = if i.replay_online { self.online[t].replayable_transitions() } else { 0 };
            let p_on = on as f64 / (on + self.imp[t].len()) as f64;
            let k = (0..i.batch_size).filter(|_| rng.random::<f64>() < p_on).count();
            self.imp[t].sample_into(i.batch_size - k, rng, &mut rows);
            self.online[t].sample_rows_into(k, rng, &mut rows);
            from_online += k;
            row_tasks.extend(std::iter::repeat_n(t, i.batch_size));
            let before = ba.len();
            self.online[t].sample_into(i.batch_size, rng, &mut bs, &mut ba, &mut unused);
            bt.extend(std::iter::repeat_n(t, (ba.len() - before) / self.shape.action));
        }
        let batch = FlatBatch::from_rows(&rows, &row_tasks, self.shape, &self.device);
        let bc = (!bt.is_empty()).then(|| {
            let x = with_task_one_hot(&bs, self.shape.state, &bt, self.shape.tasks);
            let n = bt.len();
            BcBatch {
                x: Tensor::from_data(TensorData::new(x, [n, self.shape.state + self.shape.tasks]), &self.device),
                a: Tensor::from_data(TensorData::new(ba, [n, self.shape.action]), &self.device),
            }
        });
        (self.sac.update(&batch, bc.as_ref()), from_online, tasks.len() * i.batch_size)
    }

    /// R̂'s input `[s, a, one-hot task]` and target `[r]` for rows of states `s`, actions `a`,
    /// rewards `r` and their tasks.
    fn reward_batch(&self, s: &[f32], a: &[f32], r: Vec<f32>, task_of: &[usize]) -> (Tensor<2>, Tensor<2>) {
        let (sd, ad, tasks, n) = (self.shape.state, self.shape.action, self.shape.tasks, r.len());
        let mut x = Vec::with_capacity(n * (sd + ad + tasks));
        for (k, row) in with_task_one_hot(s, sd, task_of, tasks).chunks_exact(sd + tasks).enumerate() {
            x.extend_from_slice(&row[..sd]);
            x.extend_from_slice(&a[k * ad..(k + 1) * ad]);
            x.extend_from_slice(&row[sd..]);
        }
        let x = Tensor::<2>::from_data(TensorData::new(x, [n, sd + ad + tasks]), &self.device);
        (x, Tensor::<2>::from_data(TensorData::new(r, [n, 1]), &self.device))
    }

    /// `updates` MSE steps of R̂ on the rewarded transitions of `B_imp^i ∪ B_on^i` (the first
    /// time there are any, `reward_pretrain_steps` more before them); returns the mean MSE (NaN
    /// without data) and the steps taken. None in the ablations that do not relabel.
    fn update_reward_model(&mut self, updates: usize, rng: &mut SislRng) -> (f64, usize) {
        let c = &self.config.sisl;
        if !c.relabels() {
            return (f64::NAN, 0);
        }
        let (sd, ad) = (self.shape.state, self.shape.action);
        let ready: Vec<usize> =
            (0..self.imp.len()).filter(|&t| !self.imp[t].is_empty() || self.online[t].rewarded_transitions() > 0).collect();
        let steps = updates + if self.reward_steps == 0 { c.reward_pretrain_steps } else { 0 };
        if ready.is_empty() || steps == 0 {
            return (f64::NAN, 0);
        }
        let w = 2 * sd + ad + 2;
        let mut total = 0.0;
        for _ in 0..steps {
            let _span = tracing::info_span!("reward_update").entered();
            let tasks = pick(rng, &ready, c.imp.tasks_per_update);
            let (mut s, mut a, mut r, mut task_of) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for &t in &tasks {
                let half = c.reward_batch_size / 2;
                let before = r.len();
                if !self.imp[t].is_empty() {
                    let mut rows = Vec::new();
                    let k = if self.online[t].rewarded_transitions() > 0 { half } else { c.reward_batch_size };
                    self.imp[t].sample_into(k, rng, &mut rows);
                    for row in rows.chunks_exact(w) {
                        s.extend_from_slice(&row[..sd]);
                        a.extend_from_slice(&row[sd..sd + ad]);
                        r.push(row[sd + ad]);
                    }
                }
                let rest = c.reward_batch_size - (r.len() - before);
                self.online[t].sample_rewarded_into(rest, rng, &mut s, &mut a, &mut r);
                task_of.extend(std::iter::repeat_n(t, r.len() - before));
            }
            let (x, y) = self.reward_batch(&s, &a, r, &task_of);
            let loss = self.reward.loss(x, y);
            total += loss.clone().detach().into_scalar::<f32>() as f64;
            let mut grads = loss.backward();
            let params = GradientsParams::from_module(&mut grads, &self.reward);
            self.reward = self.reward_optim.step(c.reward_lr, self.reward.clone(), params);
        }
        self.reward_steps += steps as u64;
        (total / steps as f64, steps)
    }
}

/// Files of SISL's part of a learner checkpoint.
const IMP_NETS: [&str; 5] = ["imp-policy.bpk", "imp-critic.bpk", "imp-target.bpk", "imp-rnd.bpk", "reward.bpk"];
const IMP_BUFFERS: &str = "imp-buffers.bin";

impl Improvement {
    /// Writes π_imp, Q_imp, Q̄_imp, RND, R̂, `B_imp` and `B_on` into the checkpoint directory `dir`.
    pub fn save(&self, dir: &Path) -> std::io::Result<()> {
        let s = &self.sac;
        let nets = [to_bytes(&s.policy), to_bytes(&s.critic), to_bytes(&s.target), to_bytes(&s.rnd), to_bytes(&self.reward)];
        for (name, bytes) in IMP_NETS.iter().zip(nets) {
            write_atomic(&dir.join(name), &bytes)?;
        }
        crate::checkpoint::save_buffer_file(&dir.join(IMP_BUFFERS), &self.imp.iter().collect::<Vec<_>>())?;
        save_online_buffers(&dir.join(ONLINE_BUFFERS), &self.online)
    }

    /// Reads what [`Self::save`] wrote, with π_imp's α; the optimizers' moments start over.
    pub fn load(&mut self, dir: &Path, alpha: KlCoefficient) -> anyhow::Result<()> {
        let read = |name: &str| std::fs::read(dir.join(name)).map_err(|e| anyhow::anyhow!("cannot read {}: {e}", dir.join(name).display()));
        let bad = |name: &'static str| move |e: sisl_nets::NetsError| anyhow::anyhow!("{}: {e}", dir.join(name).display());
        let [p, c, t, r, m] = IMP_NETS;
        self.sac.policy = load_bytes(self.sac.policy.clone(), &read(p)?).map_err(bad(p))?;
        self.sac.critic = load_bytes(self.sac.critic.clone(), &read(c)?).map_err(bad(c))?;
        self.sac.target = load_bytes(self.sac.target.clone(), &read(t)?).map_err(bad(t))?.no_grad();
        self.sac.rnd = load_bytes(self.sac.rnd.clone(), &read(r)?).map_err(bad(r))?.with_fixed_target();
        self.reward = load_bytes(self.reward.clone(), &read(m)?).map_err(bad(m))?;
        self.sac.alpha = alpha;
        let (tasks, s) = (self.shape.tasks, &self.config.sisl);
        let layout = RowLayout { state: self.shape.state, z: self.shape.action };
        self.imp = crate::checkpoint::load_buffer_file(&dir.join(IMP_BUFFERS), layout, s.imp.buffer_size, tasks)?;
        self.online = load_online_buffers(&dir.join(ONLINE_BUFFERS), tasks, s.online_capacity, self.shape.state, self.shape.action)?;
        Ok(())
    }
}

/// Adds `w` · `m` into `acc` (α: the newest).
pub(crate) fn add(acc: &mut FlatMetrics, m: &FlatMetrics, w: f64) {
    acc.critic_loss += w * m.critic_loss;
    acc.policy_loss += w * m.policy_loss;
    acc.q_mean += w * m.q_mean;
    acc.log_pi += w * m.log_pi;
    acc.alpha = m.alpha;
    acc.bc_nll += w * m.bc_nll;
    acc.rnd_loss += w * m.rnd_loss;
    acc.intrinsic += w * m.intrinsic;
}

#[cfg(test)]
mod tests {
    use super::*;
    use sisl_config::role::RoleSetup;

    fn weights(imp: &Improvement) -> Vec<Vec<u8>> {
        let s = &imp.sac;
        vec![to_bytes(&s.policy), to_bytes(&s.critic), to_bytes(&s.target), to_bytes(&s.rnd), to_bytes(&imp.reward)]
    }

    #[test]
    fn r_hat_is_pre_trained_once_and_never_on_the_reward_free_offline_rows() {
        let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/maze2d-smoke.toml");
        let role = RoleSetup::load(Path::new(cfg), "imp-pretrain").unwrap();
        let c = &role.config.sisl;
        let (sd, ad) = (role.dims.state, role.dims.action);
        let mut imp = Improvement::new(&role.config, role.dims, 2, &role.config.run.device.training());
        let mut rng = sisl_core::rng::seeded(0, 1);
        // B_on holding only an offline trajectory: nothing with a reward to learn from yet.
        let offline = OnlineTrajectory::offline(sisl_core::replay::OFFLINE_ORIGIN | 3, vec![0.1; 5 * sd], vec![0.2; 5 * ad], 5);
        assert!(imp.online[0].offer(offline).unwrap());
        assert!(imp.update_reward_model(7, &mut rng).0.is_nan());
        assert_eq!(imp.reward_steps, 0);
        let row: Vec<f32> = (0..2 * sd + ad + 2).map(|k| k as f32 / 10.0).collect();
        imp.store_improvement_rows(1, &row);
        let (mse, steps) = imp.update_reward_model(7, &mut rng);
        assert!(mse.is_finite());
        assert_eq!((steps, imp.reward_steps as usize), (c.reward_pretrain_steps + 7, c.reward_pretrain_steps + 7));
        assert_eq!(imp.update_reward_model(7, &mut rng).1, 7);
        assert_eq!(imp.reward_steps as usize, c.reward_pretrain_steps + 14);
    }

    #[test]
    fn a_checkpoint_brings_back_the_networks_and_buffers_of_pi_imp_and_b_on() {
        let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/maze2d-smoke.toml");
        let role = RoleSetup::load(Path::new(cfg), "imp-checkpoint").unwrap();
        let (device, tasks) = (role.config.run.device.training(), 3);
        let (sd, ad) = (role.dims.state, role.dims.action);
        let mut saved = Improvement::new(&role.config, role.dims, tasks, &device);
        let mut rng = sisl_core::rng::seeded(0, 1);
        let row: Vec<f32> = (0..2 * sd + ad + 2).map(|k| k as f32 / 10.0).collect();
        assert_eq!(saved.store_improvement_rows(1, &[row.clone(), row.clone()].concat()), 2);
        let traj = |episode: u64, ret: f64| OnlineTrajectory {
            ret,
            discounted: ret,
            rewards: vec![0.0, 0.0, 1.0],
            next_state: vec![0.5; sd],
            terminal: true,
            ..OnlineTrajectory::offline(episode, vec![0.5; 3 * sd], vec![0.1; 3 * ad], 3)
        };
        assert!(saved.offer_online(2, traj(7, 1.0)).unwrap() && saved.offer_online(2, traj(9, 0.0)).unwrap());
        saved.update(Steps { imp: 2, reward: 2 }, &mut rng);
        saved.sac.alpha = KlCoefficient::entropy(0.3, -2.0, 1e-3);
        let dir = tempfile::tempdir().unwrap();
        saved.save(dir.path()).unwrap();

        // A fresh π_imp with other initial weights takes the saved ones.
        let mut back = Improvement::new(&role.config, role.dims, tasks, &device);
        assert_ne!(weights(&back), weights(&saved));
        back.load(dir.path(), saved.sac.alpha).unwrap();
        assert_eq!(weights(&back), weights(&saved));
        assert_eq!(back.sac.alpha, saved.sac.alpha);
        assert_eq!(back.imp[1].newest(10), [row.clone(), row].concat());
        assert!(back.imp[0].is_empty());
        assert_eq!(back.online.iter().map(OnlineBuffer::episode_ids).collect::<Vec<_>>(), vec![vec![], vec![], vec![7, 9]]);
        // Another run's sizes are refused with the file named.
        let mut other = Improvement::new(&role.config, role.dims, tasks + 1, &device);
        let err = other.load(dir.path(), saved.sac.alpha).unwrap_err().to_string();
        assert!(err.contains("imp-policy.bpk"), "{err}");
    }
}

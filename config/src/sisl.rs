//! The `[sisl]` section: π_imp with RND, the online buffers, the reward model, relabelling and the skill refresh (SPEC §1–2, the paper's Maze2D values), and the paper's ablations as switches.

use serde::{Deserialize, Serialize};
use sisl_nets::{ImpNetConfig, RewardModelConfig, RndConfig};

use crate::checks::{at_least_one, in_unit, positive};

/// Where `B_on^i` starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OnlineStart {
    /// From the offline trajectories (the paper).
    Offline,
    /// Empty (the authors' release).
    Empty,
}

/// How the relabelled return Ĝ of an offline trajectory is computed from R̂.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Relabel {
    /// Eq. 5 (the default), bounded: `min(max_i Σ_t γ^t R̂(s_t, a_t, i), return_max)`, so Ĝ stays
    /// on the scale of the returns Ḡ_on averages and β (Eq. 7) compares like with like.
    Discounted,
    /// Eq. 5 as printed, unbounded (sisl before #24): in worlds whose episodes end at the goal an
    /// offline trajectory that lingers near one sums many rewards, so Ĝ outgrows every return
    /// and the noisiest trajectories get the most weight.
    DiscountedUncapped,
    /// The authors' release: per task, the steps where R̂ exceeds `reward_bound` are reward
    /// events, counted up to `return_max`; Ĝ is the best task's count, on the returns' scale.
    Events,
}

/// Which meta-training episodes are offered to `B_on` (`sisl.online_intake`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnlineIntake {
    /// π_imp's and π_h's posterior-e episodes (the default: Algorithm 1 filters τ_l^i, collected
    /// with q_e, and τ_imp^i; the authors' release offers the same).
    Posterior,
    /// Every π_h episode too, the prior-e ones included (sisl before #24).
    All,
}

/// How many π_imp, R̂ and skill-refinement steps an iteration takes (`sisl.budget`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Budget {
    /// The paper's Algorithm 1 (the default): one loop of gradient steps updates π_imp, π_h, R̂
    /// and the skills together, so each takes as many steps as π_h (SiMPL's count).
    Paper,
    /// The authors' release (`Sisl.py`): π_imp and R̂ each `imp.update_ratio` · ⌊(π_imp + π_h
    /// posterior transitions) / H / imp.tasks_per_update⌋ steps (at least `update_ratio`); the
    /// refinement `skill_train_ratio` · (transitions that entered `B_on`) / H, at most twice
    /// π_imp's and at least `skill_train_ratio`.
    Release,
    /// sisl before #24: π_imp `imp.update_ratio` · new π_imp transitions / (tasks_per_update ·
    /// batch_size), R̂ `reward_updates`, the refinement `skill_steps_per_iteration`.
    Fixed,
}

/// One of the paper's ablations (Section 5.3), chosen with `--set sisl.ablations=["no_rnd"]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ablation {
    /// The skill loss ignores `B_off` (β = 1).
    NoOffline,
    /// `B_off` is sampled uniformly, not by `P_B_off` (no relabelling).
    UniformOffline,
    /// No `B_on`: the skills see only `B_off` (β = 0).
    NoOnline,
    /// No π_imp: every sampled task runs π_h.
    NoImp,
    /// π_imp without the RND bonus (δ_int = 0).
    NoRnd,
    /// π_h, its coefficient and its buffer are kept across skill refreshes.
    NoReinit,
}

/// The likelihood of π_imp's behaviour-cloning term on `B_on`'s pairs (`sisl.imp.bc_likelihood`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BcLikelihood {
    /// The tanh-Gaussian's exact log π_imp(a|s, i) (the paper's formula, the default): steep where
    /// the cloned action is ±1, as oracle and decoded actions often are.
    Tanh,
    /// log N(a; μ, σ) of the raw action under the pre-tanh Gaussian (the release, `Sisl.py:490`,
    /// with which λ_kld_imp = 0.001 was tuned): bounded.
    PreTanh,
}

/// The flat SAC: SISL's π_imp, and the same network, settings and buffer size for the SAC,
/// SAC+RND, PEARL and PEARL+RND baselines (`[sisl.imp]` configures them too).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImpConfig {
    pub net: ImpNetConfig,
    pub rnd: RndConfig,
    /// Low-level transitions of `B_imp^i` per task.
    pub buffer_size: usize,
    /// Transitions per task in an update.
    pub batch_size: usize,
    /// Tasks per update.
    pub tasks_per_update: usize,
    /// Updates per iteration = update_ratio · new π_imp transitions / (tasks_per_update · batch_size), at least 1.
    pub update_ratio: f64,
    /// γ_imp.
    pub gamma: f64,
    pub tau: f64,
    pub lr: f64,
    /// δ_ext and δ_int.
    pub extrinsic: f64,
    pub intrinsic: f64,
    /// λ_ent_imp, α at the start.
    pub entropy_init: f64,
    /// Target entropy per action dimension (the authors use −1.5·dim(a)).
    pub target_entropy_per_dim: f64,
    /// λ_kld_imp, the weight of −log π_imp on `B_on`'s pairs.
    pub bc: f64,
    /// Which likelihood that term takes.
    pub bc_likelihood: BcLikelihood,
    /// Half of each task's RL batch comes from `B_on`'s online trajectories (Eq. B.3: π_imp trains
    /// on `B_imp ∪ B_on`); false: `B_imp` alone (sisl before #24).
    pub replay_online: bool,
    /// π_h's posterior-e episodes are stored in `B_imp` too (the authors' release,
    /// `use_posterior_sample_to_exploration`); false: π_imp's own episodes only.
    pub posterior_episodes: bool,
}

impl Default for ImpConfig {
    fn default() -> Self {
        ImpConfig {
            net: ImpNetConfig::default(),
            rnd: RndConfig::default(),
            buffer_size: 100_000,
            batch_size: 256,
            tasks_per_update: 30,
            update_ratio: 5.0,
            gamma: 0.99,
            tau: 0.005,
            lr: 3e-4,
            extrinsic: 10.0,
            intrinsic: 0.01,
            entropy_init: 0.1,
            target_entropy_per_dim: -1.5,
            bc: 0.001,
            bc_likelihood: BcLikelihood::Tanh,
            replay_online: true,
            posterior_episodes: true,
        }
    }
}

/// SISL's additions to SiMPL; the defaults are the paper's Maze2D values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SislConfig {
    /// `[sisl.imp]`: π_imp's SAC, shared by the flat baselines.
    pub imp: ImpConfig,
    pub reward_model: RewardModelConfig,
    /// Learning rate of R̂.
    pub reward_lr: f64,
    /// How many π_imp, R̂ and refinement steps an iteration takes.
    pub budget: Budget,
    /// `budget = "fixed"`: R̂ updates per iteration; `reward_batch_size`: their batch (transitions per task).
    pub reward_updates: usize,
    /// R̂ updates in the first iteration with data, before the per-iteration ones (the authors'
    /// release pre-trains R̂ for 3,000 steps, so the first relabelling uses a trained model).
    pub reward_pretrain_steps: usize,
    pub reward_batch_size: usize,
    /// Low-level transitions of `B_on^i` per task.
    pub online_capacity: usize,
    /// γ of the discounted return Σγ^t r that ranks equal returns in `B_on` (the release's `skill_gamma`).
    pub online_gamma: f64,
    /// Which episodes are offered to `B_on`.
    pub online_intake: OnlineIntake,
    /// Where `B_on` starts: `offline` (the paper: each `B_on^i` holds a seeded pick of offline
    /// episodes with return 0, displaced by rewarded online ones) or `empty` (the authors' release).
    pub online_start: OnlineStart,
    /// Offline trajectories whose relabelled return Ĝ is refreshed per iteration.
    pub n_priority: usize,
    /// T of `P_B_off = softmax(Ĝ/T)` and of β (Eq. 7).
    pub temperature: f64,
    /// How Ĝ is computed from R̂.
    pub relabel: Relabel,
    /// `relabel = "events"`: R̂ above this is a reward event (the authors' `reward_bound`).
    pub reward_bound: f64,
    /// `relabel = "events"`: the most events a trajectory counts (the authors' `return_max`: 1 in
    /// Maze2D, whose episodes end at the goal; 4 in Kitchen's four subtasks).
    pub return_max: f64,
    /// Iterations between skill refreshes (K_iter).
    pub k_iter: usize,
    /// A refresh keeps π_h's high-level buffers (the release: only the networks and λ start over);
    /// false: they are emptied too (sisl before #24).
    pub refresh_keeps_buffers: bool,
    /// After a refresh, one posterior-e π_h episode per training task and π_h's updates on them
    /// before the next iteration (the release's warm-up); false: none.
    pub refresh_warmup: bool,
    /// `budget = "fixed"`: skill-refinement steps per learner iteration.
    pub skill_steps_per_iteration: usize,
    /// `budget = "release"`: refinement steps per (`B_on` transition / H) (the release's `skill_train_ratio`).
    pub skill_train_ratio: f64,
    pub ablations: Vec<Ablation>,
}

impl Default for SislConfig {
    fn default() -> Self {
        SislConfig {
            imp: ImpConfig::default(),
            reward_model: RewardModelConfig::default(),
            reward_lr: 3e-4,
            budget: Budget::Paper,
            reward_updates: 10,
            reward_pretrain_steps: 3000,
            reward_batch_size: 256,
            online_capacity: 10_000,
            online_gamma: 0.99,
            online_intake: OnlineIntake::Posterior,
            online_start: OnlineStart::Offline,
            n_priority: 200,
            temperature: 0.5,
            relabel: Relabel::Discounted,
            reward_bound: 0.8,
            return_max: 1.0,
            k_iter: 1000,
            refresh_keeps_buffers: true,
            refresh_warmup: true,
            skill_steps_per_iteration: 100,
            skill_train_ratio: 5.0,
            ablations: Vec::new(),
        }
    }
}

impl SislConfig {
    pub fn has(&self, a: Ablation) -> bool {
        self.ablations.contains(&a)
    }

    /// Whether `B_on` starts from the offline data (`online_start = "offline"`, and `B_on` not ablated).
    pub fn online_from_offline(&self) -> bool {
        self.online_start == OnlineStart::Offline && !self.has(Ablation::NoOnline)
    }

    /// Whether the offline data is relabelled by R̂ (and so R̂ trained): not with the uniform
    /// `P_B_off` or without `B_off` (the paper's ablations "do not perform reward model training").
    pub fn relabels(&self) -> bool {
        !self.has(Ablation::UniformOffline) && !self.has(Ablation::NoOffline)
    }

    /// δ_int after the ablations.
    pub fn intrinsic(&self) -> f64 {
        if self.has(Ablation::NoRnd) { 0.0 } else { self.imp.intrinsic }
    }

    pub fn validate(&self) -> Result<(), String> {
        let i = &self.imp;
        for (k, h) in
            [("imp.net.hidden", &i.net.hidden), ("imp.rnd.hidden", &i.rnd.hidden), ("reward_model.hidden", &self.reward_model.hidden)]
        {
            if h.is_empty() || h.contains(&0) {
                return Err(format!("invalid setting sisl.{k}: needs layers of at least 1 unit"));
            }
        }
        let counts = [
            ("imp.rnd.output", i.rnd.output),
            ("imp.rnd.train_every", i.rnd.train_every as usize),
            ("imp.buffer_size", i.buffer_size),
            ("imp.batch_size", i.batch_size),
            ("imp.tasks_per_update", i.tasks_per_update),
            ("reward_batch_size", self.reward_batch_size),
            ("online_capacity", self.online_capacity),
            ("k_iter", self.k_iter),
        ];
        at_least_one("sisl", &counts)?;
        positive(
            "sisl",
            &[
                ("imp.update_ratio", i.update_ratio),
                ("imp.lr", i.lr),
                ("imp.entropy_init", i.entropy_init),
                ("reward_lr", self.reward_lr),
                ("temperature", self.temperature),
                ("return_max", self.return_max),
                ("skill_train_ratio", self.skill_train_ratio),
            ],
        )?;
        in_unit("sisl", &[("imp.gamma", i.gamma), ("imp.tau", i.tau), ("online_gamma", self.online_gamma)])?;
        if !self.reward_bound.is_finite() {
            return Err(format!("invalid setting sisl.reward_bound: must be a number, got {}", self.reward_bound));
        }
        if !(0.0..1.0).contains(&i.rnd.input_dropout) {
            return Err(format!("invalid setting sisl.imp.rnd.input_dropout: must be in [0, 1), got {}", i.rnd.input_dropout));
        }
        for (k, v) in [("imp.extrinsic", i.extrinsic), ("imp.intrinsic", i.intrinsic), ("imp.bc", i.bc)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("invalid setting sisl.{k}: must be ≥ 0, got {v}"));
            }
        }
        if !i.target_entropy_per_dim.is_finite() {
            return Err("invalid setting sisl.imp.target_entropy_per_dim: must be finite".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ablations_parse_from_toml_and_unknown_ones_are_refused() {
        let c: SislConfig = toml::from_str("ablations = [\"no_rnd\", \"no_reinit\"]").unwrap();
        assert!(c.has(Ablation::NoRnd) && c.has(Ablation::NoReinit) && !c.has(Ablation::NoImp));
        assert_eq!(c.intrinsic(), 0.0);
        let err = toml::from_str::<SislConfig>("ablations = [\"no_skills\"]").unwrap_err().to_string();
        assert!(err.contains("no_skills") && err.contains("no_rnd"), "{err}");
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut c = SislConfig::default();
        assert!(c.validate().is_ok());
        c.imp.gamma = 1.5;
        assert_eq!(c.validate().unwrap_err(), "invalid setting sisl.imp.gamma: must be in (0, 1], got 1.5");
        let mut c = SislConfig::default();
        c.imp.rnd.input_dropout = 1.0;
        assert!(c.validate().unwrap_err().contains("input_dropout"));
        let mut c = SislConfig::default();
        c.imp.rnd.train_every = 0;
        assert_eq!(c.validate().unwrap_err(), "invalid setting sisl.imp.rnd.train_every: must be at least 1");
    }

    #[test]
    fn b_on_starts_from_the_offline_data_by_default_unless_told_or_ablated() {
        assert!(SislConfig::default().online_from_offline());
        let c: SislConfig = toml::from_str("online_start = \"empty\"").unwrap();
        assert_eq!(c.online_start, OnlineStart::Empty);
        assert!(!c.online_from_offline());
        let c: SislConfig = toml::from_str("ablations = [\"no_online\"]").unwrap();
        assert!(!c.online_from_offline());
        let err = toml::from_str::<SislConfig>("online_start = \"full\"").unwrap_err().to_string();
        assert!(err.contains("full") && err.contains("offline") && err.contains("empty"), "{err}");
    }
}

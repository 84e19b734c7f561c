//! The `[run]` section: which algorithm, how many iterations, actors and tasks, and how the learner computes (SPEC §2; CleanRL-style, one doc line per field).

use serde::{Deserialize, Serialize};
use sisl_nets::DeviceKind;

/// The width of SAC+HER's goal input: a position (x, y) in the observation's frame.
pub const GOAL_DIM: usize = 2;

/// The meta-learning algorithm of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// Flat SAC trained on each test task from scratch: no skills, no offline data, no meta-training.
    Sac,
    /// SAC plus the RND bonus, with π_imp's extrinsic and intrinsic reward weights.
    #[serde(rename = "sac-rnd")]
    SacRnd,
    /// Goal-conditioned SAC with hindsight experience replay (App. H, Table H.1): a flat SAC per
    /// test task from scratch, given the task's goal position, its replay relabelled with positions
    /// reached later in the same episode. Goal-reaching worlds only (Maze2D, AntMaze).
    #[serde(rename = "sac-her")]
    SacHer,
    /// PEARL: context-based meta-RL with flat actions — a Set Transformer task encoder, a flat SAC
    /// policy π(a | s, e) meta-trained over the training tasks, fine-tuned per test task.
    Pearl,
    /// PEARL plus the RND bonus (π_imp's extrinsic and intrinsic reward weights).
    #[serde(rename = "pearl-rnd")]
    PearlRnd,
    /// Skills plus a high-level SAC per test task from scratch: no meta-training (the paper's SPiRL column).
    Spirl,
    /// Skills frozen after pre-training, meta-trained π_h with a Set Transformer task encoder.
    Simpl,
    /// SiMPL plus the skill-improvement policy π_imp, the online buffers and periodic skill refresh.
    Sisl,
}

impl Algo {
    /// Every algorithm, in the order of the paper's Table 1 columns.
    pub const ALL: [Algo; 8] = [Algo::Sac, Algo::SacRnd, Algo::SacHer, Algo::Pearl, Algo::PearlRnd, Algo::Spirl, Algo::Simpl, Algo::Sisl];

    /// The name configs, flags and run directories use (serde's spelling).
    pub fn name(self) -> &'static str {
        match self {
            Algo::Sac => "sac",
            Algo::SacRnd => "sac-rnd",
            Algo::SacHer => "sac-her",
            Algo::Pearl => "pearl",
            Algo::PearlRnd => "pearl-rnd",
            Algo::Spirl => "spirl",
            Algo::Simpl => "simpl",
            Algo::Sisl => "sisl",
        }
    }

    /// Whether the algorithm meta-trains before the test tasks (SPiRL does not).
    pub fn meta_trains(self) -> bool {
        matches!(self, Algo::Simpl | Algo::Sisl | Algo::Pearl | Algo::PearlRnd)
    }

    /// Whether the algorithm acts through the skills (SAC and PEARL, with and without RND, act with flat actions).
    pub fn uses_skills(self) -> bool {
        !matches!(self, Algo::Sac | Algo::SacRnd | Algo::SacHer | Algo::Pearl | Algo::PearlRnd)
    }

    /// Whether the skills are refined during meta-training from online data (SISL): the
    /// skill-trainer relabels and refines, and the learner shares `B_on` with it.
    pub fn refines_skills(self) -> bool {
        matches!(self, Algo::Sisl)
    }

    /// Whether the flat policies add the RND bonus (SAC+RND, PEARL+RND; SISL's π_imp has its own switch).
    pub fn flat_rnd(self) -> bool {
        matches!(self, Algo::SacRnd | Algo::PearlRnd)
    }

    /// Width of what conditions the flat policies the actors follow, None when no flat policy
    /// acts: SISL's π_imp sees a one-hot over the training tasks, SAC's per-test-task policies the
    /// one-hot `[1]`, SAC+HER's the goal position (x, y), PEARL's policy the task latent e (`e_dim` wide).
    pub fn flat_policy_tasks(self, train_tasks: usize, e_dim: usize) -> Option<usize> {
        match self {
            Algo::Sisl => Some(train_tasks),
            Algo::Sac | Algo::SacRnd => Some(1),
            Algo::SacHer => Some(GOAL_DIM),
            Algo::Pearl | Algo::PearlRnd => Some(e_dim),
            Algo::Spirl | Algo::Simpl => None,
        }
    }

    pub fn parse(s: &str) -> Result<Self, String> {
        Algo::ALL.into_iter().find(|a| a.name() == s).ok_or_else(|| {
            let known: Vec<&str> = Algo::ALL.iter().map(|a| a.name()).collect();
            format!("unknown algorithm '{s}' (known: {})", known.join(", "))
        })
    }
}

/// How a run is driven; the defaults are the paper's Maze2D budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Algorithm (`sisl run --algo` overrides).
    pub algo: Algo,
    /// Meta-training iterations.
    pub iterations: usize,
    /// Training tasks that collect episodes per iteration (0: all of them).
    pub tasks_per_iteration: usize,
    /// Actor processes (`sisl run --actors` overrides).
    pub actors: usize,
    /// Seed of everything the run samples.
    pub seed: u64,
    /// Iterations between learner checkpoints (one is always written at the end).
    pub checkpoint_every: usize,
    /// The learner's compute device.
    pub device: DeviceKind,
    /// The learner's tensor threads, and the shards of the flat SAC's gradients (π_imp, `sac`,
    /// PEARL's fine-tuning; one thread each, `sisl_nets::GradShards`): the numbers depend on this
    /// setting, not on the machine's cores.
    pub threads: usize,
    /// Seconds the learner waits for the episodes of one work order before it gives up.
    pub episode_timeout_s: f64,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            algo: Algo::Simpl,
            iterations: 4000,
            tasks_per_iteration: 0,
            actors: 2,
            seed: 0,
            checkpoint_every: 100,
            device: DeviceKind::Flex,
            threads: 2,
            episode_timeout_s: 600.0,
        }
    }
}

impl RunConfig {
    pub fn validate(&self) -> Result<(), String> {
        let counts = [
            ("iterations", self.iterations),
            ("actors", self.actors),
            ("checkpoint_every", self.checkpoint_every),
            ("threads", self.threads),
        ];
        crate::checks::at_least_one("run", &counts)?;
        self.device.check_built().map_err(|e| format!("invalid setting run.device: {e}"))?;
        if self.actors > 64 {
            return Err(format!("invalid setting run.actors: at most 64, got {}", self.actors));
        }
        if !(self.episode_timeout_s.is_finite() && self.episode_timeout_s > 0.0) {
            return Err("invalid setting run.episode_timeout_s: must be > 0".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_algorithm_parses_from_its_name_and_from_toml() {
        for a in Algo::ALL {
            assert_eq!(Algo::parse(a.name()), Ok(a));
            let c: RunConfig = toml::from_str(&format!("algo = \"{}\"", a.name())).unwrap();
            assert_eq!(c.algo, a);
        }
        assert!(Algo::parse("maml").unwrap_err().contains("known: sac, sac-rnd, sac-her, pearl, pearl-rnd, spirl, simpl, sisl"));
    }

    #[test]
    fn only_the_flat_baselines_go_without_skills() {
        assert!(!Algo::Sac.uses_skills() && !Algo::SacRnd.uses_skills() && !Algo::Pearl.uses_skills());
        assert!(Algo::Spirl.uses_skills() && !Algo::Spirl.meta_trains() && Algo::PearlRnd.meta_trains());
        assert_eq!(Algo::Sisl.flat_policy_tasks(40, 6), Some(40));
        assert_eq!(Algo::Sac.flat_policy_tasks(40, 6), Some(1));
        assert!(!Algo::SacHer.uses_skills() && !Algo::SacHer.meta_trains());
        assert_eq!(Algo::SacHer.flat_policy_tasks(40, 6), Some(2));
        assert_eq!(Algo::Pearl.flat_policy_tasks(40, 6), Some(6));
        assert_eq!(Algo::Simpl.flat_policy_tasks(40, 6), None);
    }
}

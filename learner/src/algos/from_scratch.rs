//! The methods without meta-training: SAC, SAC+RND and SAC+HER (a fresh flat SAC per test task, no skills; SAC+HER's given the goal) and SPiRL (the skills and a fresh π_h per test task).

use std::path::Path;

use sisl_config::Algo;

use super::{MetaTrainer, Saved};
use crate::checkpoint::{LearnerState, LearnerWeights};
use crate::clock::Clock;
use crate::test_agents::TaskAgents;
use crate::test_agents::flat::FlatAgents;
use crate::test_agents::high::HighAgents;

/// Nothing to meta-train: only the test agents to make.
pub struct FromScratch {
    /// π_h over skills (SPiRL) or flat (SAC), with or without RND, or goal-conditioned with HER.
    skills: bool,
    rnd: bool,
    her: bool,
}

impl FromScratch {
    pub fn new(c: &Clock) -> Self {
        let algo = c.config.run.algo;
        FromScratch { skills: algo == Algo::Spirl, rnd: algo.flat_rnd(), her: algo == Algo::SacHer }
    }
}

impl MetaTrainer for FromScratch {
    fn meta_trains(&self) -> bool {
        false
    }

    fn low_level(&self) -> bool {
        !self.skills
    }

    /// No task encoder: NaN.
    fn beta(&self) -> f64 {
        f64::NAN
    }

    fn save(&self, _c: &Clock, _dir: &Path) -> anyhow::Result<Saved> {
        anyhow::bail!("a run without meta-training has no learner checkpoint")
    }

    fn restore(&mut self, _w: &LearnerWeights, _state: &LearnerState, _dir: &Path) -> anyhow::Result<()> {
        anyhow::bail!("a run without meta-training has no learner checkpoint")
    }

    fn resume(&mut self, _c: &mut Clock, _dir: &Path, _state: &LearnerState) -> anyhow::Result<String> {
        anyhow::bail!("a run without meta-training has nothing to resume: rerun it")
    }

    fn test_agents(&mut self, c: &mut Clock, n_tasks: usize) -> anyhow::Result<Box<dyn TaskAgents>> {
        Ok(if self.skills {
            Box::new(HighAgents::from_scratch(c, n_tasks))
        } else if self.her {
            anyhow::ensure!(
                c.test_goals.len() >= n_tasks,
                "SAC+HER needs the goals of {n_tasks} test tasks, the world gave {}",
                c.test_goals.len()
            );
            Box::new(FlatAgents::goal_conditioned(c, &c.test_goals[..n_tasks]))
        } else {
            Box::new(FlatAgents::from_scratch(c, n_tasks, self.rnd))
        })
    }
}

//! The methods without meta-training: SAC and SAC+RND (a fresh flat SAC per test task, no skills) and SPiRL (the skills and a fresh π_h per test task).

use std::path::Path;

use sisl_config::Algo;
use sisl_nets::KlCoefficient;

use super::{MetaTrainer, Saved};
use crate::checkpoint::{LearnerState, LearnerWeights};
use crate::clock::Clock;
use crate::sac::HighLevelSac;
use crate::test_agents::TaskAgents;
use crate::test_agents::flat::FlatAgents;
use crate::test_agents::high::HighAgents;

/// Nothing to meta-train: only the test agents to make.
pub struct FromScratch {
    /// π_h over skills (SPiRL) or flat (SAC), with or without RND.
    skills: bool,
    rnd: bool,
    beta: KlCoefficient,
}

impl FromScratch {
    pub fn new(c: &Clock) -> Self {
        let hl = &c.config.high_level;
        // Not used: drawn so that the device's random stream is the one earlier versions drew.
        let _ = HighLevelSac::fresh(&c.config, c.dims, &c.device);
        let _ = hl.encoder.init(c.layout.width(), hl.net.e_dim, &c.device);
        let algo = c.config.run.algo;
        FromScratch {
            skills: algo == Algo::Spirl,
            rnd: algo.flat_rnd(),
            beta: KlCoefficient::new(hl.encoder_kl_init, hl.encoder_target_kl, hl.coefficient_lr),
        }
    }
}

impl MetaTrainer for FromScratch {
    fn meta_trains(&self) -> bool {
        false
    }

    fn low_level(&self) -> bool {
        !self.skills
    }

    fn beta(&self) -> f64 {
        self.beta.value()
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

    fn test_agents(&mut self, c: &mut Clock, n_tasks: usize) -> anyhow::Result<(Vec<Vec<f32>>, Box<dyn TaskAgents>)> {
        Ok(if self.skills {
            let agents = HighAgents::from_scratch(c, n_tasks);
            (agents.latents().to_vec(), Box::new(agents))
        } else {
            let agents = FlatAgents::from_scratch(c, n_tasks, self.rnd);
            (agents.latents().to_vec(), Box::new(agents))
        })
    }
}

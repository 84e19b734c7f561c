//! What every role process does first: load the run's config and world, name the run's services, derive the trajectory shapes and the weight services' layouts.

use std::path::Path;

use sisl_envs::{EnvSpec, LoadedWorld};
use sisl_protocol::{RunId, ServiceNames, TrajectoryDims};

use crate::{Config, ConfigError};

/// A role's view of its run.
pub struct RoleSetup {
    pub config: Config,
    pub world: LoadedWorld,
    pub spec: EnvSpec,
    pub names: ServiceNames,
    pub dims: TrajectoryDims,
}

impl RoleSetup {
    /// Loads `config_path` and its world for run `run`; every error is one line naming the file or the id.
    pub fn load(config_path: &Path, run: &str) -> Result<Self, ConfigError> {
        let config = Config::load(config_path)?;
        let world = config.world.load(&config.base_dir).map_err(|e| ConfigError(format!("config {}: {e}", config.path.display())))?;
        let names = ServiceNames::new(RunId::new(run).map_err(|e| ConfigError(e.to_string()))?);
        let spec = world.spec().clone();
        let dims = config.trajectory_dims(&spec);
        Ok(RoleSetup { config, world, spec, names, dims })
    }
}

/// The `sisl.layout` attribute of each weight service of a run: every process that opens one of
/// them (learner, actors, skill-trainer, bridges) derives it here, so they cannot disagree.
#[derive(Debug, Clone, PartialEq)]
pub struct Layouts {
    pub skills: String,
    pub policy: String,
    /// Flat policies (SISL's π_imp, SAC's and PEARL's): `None` when the run has none.
    pub flat_policy: Option<String>,
    /// SISL's reward model R̂.
    pub reward_model: Option<String>,
}

impl Layouts {
    /// `train_tasks` sizes π_imp's task one-hot and R̂'s input.
    pub fn new(config: &Config, dims: &TrajectoryDims, train_tasks: usize) -> Self {
        let tasks = config.run.algo.flat_policy_tasks(train_tasks, config.high_level.net.e_dim);
        Layouts {
            skills: config.skills.model.clone().for_dims(dims.state, dims.action).layout(),
            policy: config.high_level.net.policy_layout(dims.state, dims.z),
            flat_policy: tasks.map(|t| config.sisl.imp.net.policy_layout(dims.state, t, dims.action)),
            reward_model: (config.run.algo == crate::Algo::Sisl)
                .then(|| config.sisl.reward_model.layout(dims.state, dims.action, train_tasks)),
        }
    }
}

impl RoleSetup {
    pub fn layouts(&self) -> Layouts {
        Layouts::new(&self.config, &self.dims, self.world.num_tasks(sisl_envs::TaskSet::Train))
    }
}

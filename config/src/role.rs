//! What every role process does first: load the run's config and world, name the run's services, and derive the trajectory shapes.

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

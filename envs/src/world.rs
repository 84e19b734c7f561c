//! The registry of worlds: a world's resolved config, loading it, and making its envs and experts without naming its type.

use std::path::Path;
use std::sync::Arc;

use crate::antmaze::{AntMaze, AntMazeConfig, AntMazeExpert, AntMazeWorld};
use crate::expert::Expert;
use crate::kitchen::{Kitchen, KitchenConfig, KitchenOracle, KitchenWorld};
use crate::maze2d::{Maze2d, Maze2dConfig, Maze2dExpert, Maze2dWorld};
use crate::office::{Office, OfficeConfig, OfficeExpert, OfficeWorld};
use crate::{Env, EnvError, EnvSpec, Goal, TaskSet};

/// The worlds this build knows, as named by a config's `world` key.
pub const WORLDS: &[&str] = &["maze2d", "antmaze", "kitchen", "office"];

/// A world's resolved settings.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldConfig {
    Maze2d(Maze2dConfig),
    AntMaze(AntMazeConfig),
    Kitchen(KitchenConfig),
    Office(OfficeConfig),
}

impl WorldConfig {
    /// The world's name as a config names it.
    pub fn name(&self) -> &'static str {
        match self {
            WorldConfig::Maze2d(_) => "maze2d",
            WorldConfig::AntMaze(_) => "antmaze",
            WorldConfig::Kitchen(_) => "kitchen",
            WorldConfig::Office(_) => "office",
        }
    }

    /// Validates the settings and loads the world's data files, relative to `base_dir`.
    pub fn load(&self, base_dir: &Path) -> Result<LoadedWorld, EnvError> {
        match self {
            WorldConfig::Maze2d(c) => Ok(LoadedWorld::Maze2d(Maze2dWorld::load(c, base_dir)?)),
            WorldConfig::AntMaze(c) => Ok(LoadedWorld::AntMaze(AntMazeWorld::load(c, base_dir)?)),
            WorldConfig::Kitchen(c) => Ok(LoadedWorld::Kitchen(KitchenWorld::load(c, base_dir)?)),
            WorldConfig::Office(c) => Ok(LoadedWorld::Office(OfficeWorld::load(c, base_dir)?)),
        }
    }
}

/// A loaded world, shared by all the envs made from it.
#[derive(Debug, Clone)]
pub enum LoadedWorld {
    Maze2d(Arc<Maze2dWorld>),
    AntMaze(Arc<AntMazeWorld>),
    Kitchen(Arc<KitchenWorld>),
    Office(Arc<OfficeWorld>),
}

impl LoadedWorld {
    /// The world's name as a config names it.
    pub fn name(&self) -> &'static str {
        match self {
            LoadedWorld::Maze2d(_) => "maze2d",
            LoadedWorld::AntMaze(_) => "antmaze",
            LoadedWorld::Kitchen(_) => "kitchen",
            LoadedWorld::Office(_) => "office",
        }
    }

    /// Dimensions and bounds.
    pub fn spec(&self) -> &EnvSpec {
        match self {
            LoadedWorld::Maze2d(w) => &w.spec,
            LoadedWorld::AntMaze(w) => &w.spec,
            LoadedWorld::Kitchen(w) => &w.spec,
            LoadedWorld::Office(w) => &w.spec,
        }
    }

    /// Number of tasks in `set`.
    pub fn num_tasks(&self, set: TaskSet) -> usize {
        match self {
            LoadedWorld::Maze2d(w) => w.tasks.get(set).len(),
            LoadedWorld::AntMaze(w) => w.tasks.get(set).len(),
            LoadedWorld::Kitchen(w) => w.tasks.get(set).len(),
            LoadedWorld::Office(w) => w.tasks.get(set).len(),
        }
    }

    /// Task `index`'s goal in a goal-reaching world (Maze2D, AntMaze); `None` in the kitchen and the office.
    pub fn goal(&self, set: TaskSet, index: usize) -> Result<Option<Goal>, EnvError> {
        match self {
            LoadedWorld::Maze2d(w) => w.goal(set, index).map(Some),
            LoadedWorld::AntMaze(w) => w.goal(set, index).map(Some),
            LoadedWorld::Kitchen(_) | LoadedWorld::Office(_) => Ok(None),
        }
    }

    /// A new environment instance.
    pub fn make_env(&self) -> Box<dyn Env + Send> {
        match self {
            LoadedWorld::Maze2d(w) => Box::new(Maze2d::new(w.clone())),
            LoadedWorld::AntMaze(w) => Box::new(AntMaze::new(w.clone())),
            LoadedWorld::Kitchen(w) => Box::new(Kitchen::new(w.clone())),
            LoadedWorld::Office(w) => Box::new(Office::new(w.clone())),
        }
    }

    /// A new instance of the world's scripted expert.
    pub fn make_expert(&self) -> Box<dyn Expert + Send> {
        match self {
            LoadedWorld::Maze2d(w) => Box::new(Maze2dExpert::new(w.clone())),
            LoadedWorld::AntMaze(w) => Box::new(AntMazeExpert::new(w.clone())),
            LoadedWorld::Kitchen(w) => Box::new(KitchenOracle::new(w.clone())),
            LoadedWorld::Office(w) => Box::new(OfficeExpert::new(w.clone())),
        }
    }

    /// The resolved settings as JSON, recorded in dataset metadata.
    pub fn config_json(&self) -> serde_json::Value {
        match self {
            LoadedWorld::Maze2d(w) => serde_json::to_value(&w.config).unwrap_or_default(),
            LoadedWorld::AntMaze(w) => serde_json::to_value(&w.config).unwrap_or_default(),
            LoadedWorld::Kitchen(w) => serde_json::to_value(&w.config).unwrap_or_default(),
            LoadedWorld::Office(w) => serde_json::to_value(&w.config).unwrap_or_default(),
        }
    }
}

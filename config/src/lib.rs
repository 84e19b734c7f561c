//! The run config file: TOML with unknown keys rejected, resolved into the world, its datasets and the roles' settings; every error is one line naming the file.

pub mod checks;
pub mod cli;
pub mod high_level;
pub mod metrics_csv;
pub mod overrides;
pub mod role;
pub mod run;
pub mod run_dir;
pub mod sisl;
pub mod skills;
pub mod trace;

use std::path::{Path, PathBuf};

use serde::Deserialize;
use sisl_envs::antmaze::AntMazeConfig;
use sisl_envs::dataset::DatasetConfig;
use sisl_envs::kitchen::KitchenConfig;
use sisl_envs::maze2d::Maze2dConfig;
use sisl_envs::office::OfficeConfig;
use sisl_envs::{WORLDS, WorldConfig};

pub use high_level::{HighLevelConfig, MetaTestConfig};
pub use run::{Algo, RunConfig};
pub use sisl::{Ablation, Budget, OnlineIntake, OnlineStart, Relabel, SislConfig};
pub use skills::SkillTrainConfig;

/// A config that cannot be used; the message is one line and names the file.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// The file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    /// Which world: one of [`WORLDS`].
    world: String,
    /// Where relative data paths point (default: the file's directory). Run directories record
    /// the original directory here, so their copy of the config resolves the same files.
    #[serde(default)]
    base_dir: Option<PathBuf>,
    /// Maze2D settings (defaults: D4RL's point mass with SiMPL's tasks).
    #[serde(default)]
    maze2d: Option<Maze2dConfig>,
    /// AntMaze settings (defaults: the D4RL ant on the authors' 10×10 maze).
    #[serde(default)]
    antmaze: Option<AntMazeConfig>,
    /// Kitchen settings (defaults: SiMPL's Franka Kitchen over D4RL's).
    #[serde(default)]
    kitchen: Option<KitchenConfig>,
    /// Office settings (defaults: roboverse's office as SISL runs it).
    #[serde(default)]
    office: Option<OfficeConfig>,
    /// Dataset budget, seed and presets.
    dataset: DatasetConfig,
    /// The paper's studies as named `sisl experiment --study` grids: a file relative to the data directory.
    #[serde(default)]
    studies_file: Option<PathBuf>,
    /// Skill-model sizes and training (defaults: the paper's).
    #[serde(default)]
    skills: SkillTrainConfig,
    /// Algorithm, iterations, actors (defaults: the paper's Maze2D budget).
    #[serde(default)]
    run: RunConfig,
    /// π_h, Q_h, task encoder and SAC settings.
    #[serde(default)]
    high_level: HighLevelConfig,
    /// Fine-tuning on the unseen tasks.
    #[serde(default)]
    meta_test: MetaTestConfig,
    /// SISL's π_imp, online buffers, reward model, relabelling, refresh and ablations.
    #[serde(default)]
    sisl: SislConfig,
}

/// A validated config.
#[derive(Debug, Clone)]
pub struct Config {
    /// The file it came from.
    pub path: PathBuf,
    /// Directory that relative data paths in the config are resolved against.
    pub base_dir: PathBuf,
    pub world: WorldConfig,
    pub dataset: DatasetConfig,
    pub skills: SkillTrainConfig,
    pub run: RunConfig,
    pub high_level: HighLevelConfig,
    pub meta_test: MetaTestConfig,
    pub sisl: SislConfig,
    /// The named experiment grids' file (`studies_file`), resolved against `base_dir`.
    pub studies_file: Option<PathBuf>,
    /// The file's text, recorded in run directories.
    pub text: String,
}

/// `line L, column C` of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

/// When the file parses but the overridden text does not, the error's line and column point into
/// text nobody wrote: the error names the first `--set` that breaks the parse instead.
fn culprit_override(text: &str, overrides: &[String], path: &Path) -> Option<ConfigError> {
    toml::from_str::<ConfigFile>(text).ok()?;
    (1..=overrides.len()).find_map(|k| {
        let partial = overrides::apply(text, &overrides[..k]).ok()?;
        let e = toml::from_str::<ConfigFile>(&partial).err()?;
        Some(ConfigError(format!("config {}: --set {}: {}", path.display(), overrides[k - 1], e.message().trim().replace('\n', " "))))
    })
}

impl Config {
    /// Reads, parses and validates `path`; data paths resolve against its directory.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::load_with_overrides(path, &[])
    }

    /// The shapes of this run's trajectories in `world`.
    pub fn trajectory_dims(&self, spec: &sisl_envs::EnvSpec) -> sisl_protocol::TrajectoryDims {
        let m = &self.skills.model;
        sisl_protocol::TrajectoryDims {
            state: spec.obs_dim,
            action: spec.act_dim,
            z: m.z_dim,
            horizon: m.horizon,
            max_steps: spec.max_steps,
        }
    }

    /// Like [`Config::load`], with `key=value` overrides (`sisl run --set`) applied first; the
    /// resolved text (what a run directory records) replaces the file's.
    pub fn load_with_overrides(path: &Path, overrides: &[String]) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError(format!("cannot read config {}: {e}", path.display())))?;
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        if overrides.is_empty() {
            return Self::from_text(text, path, &base_dir);
        }
        let resolved = overrides::apply(&text, overrides).map_err(|e| ConfigError(format!("config {}: {e}", path.display())))?;
        Self::from_text(resolved, path, &base_dir).map_err(|e| culprit_override(&text, overrides, path).unwrap_or(e))
    }

    /// Parses and validates config text (a run directory's copy, say); `path` names it in
    /// messages, `base_dir` is where its relative data paths point.
    pub fn from_text(text: String, path: &Path, base_dir: &Path) -> Result<Self, ConfigError> {
        let shown = path.display();
        let file: ConfigFile = toml::from_str(&text).map_err(|e| {
            let message = e.message().trim().replace('\n', " ");
            match e.span().map(|s| line_col(&text, s.start)) {
                Some((l, c)) => ConfigError(format!("config {shown} line {l} column {c}: {message}")),
                None => ConfigError(format!("config {shown}: {message}")),
            }
        })?;
        let base_dir = file.base_dir.as_deref().unwrap_or(base_dir);
        let sections = [
            ("maze2d", file.maze2d.is_some()),
            ("antmaze", file.antmaze.is_some()),
            ("kitchen", file.kitchen.is_some()),
            ("office", file.office.is_some()),
        ];
        let world = match file.world.as_str() {
            "maze2d" => WorldConfig::Maze2d(file.maze2d.unwrap_or_default()),
            "antmaze" => WorldConfig::AntMaze(file.antmaze.unwrap_or_default()),
            "kitchen" => WorldConfig::Kitchen(file.kitchen.unwrap_or_default()),
            "office" => WorldConfig::Office(file.office.unwrap_or_default()),
            other => return Err(ConfigError(format!("config {shown}: unknown world '{other}' (known: {})", WORLDS.join(", ")))),
        };
        if file.run.algo == Algo::SacHer && matches!(world, WorldConfig::Kitchen(_) | WorldConfig::Office(_)) {
            return Err(ConfigError(format!(
                "config {shown}: run.algo = \"sac-her\" needs a goal-reaching world (maze2d, antmaze): {} has no goal position",
                world.name()
            )));
        }
        if let Some((name, _)) = sections.iter().find(|(name, given)| *given && *name != file.world) {
            return Err(ConfigError(format!("config {shown}: section [{name}] does not apply to world '{}'", file.world)));
        }
        let mut dataset = file.dataset;
        dataset.read_presets_file(base_dir).map_err(|e| ConfigError(format!("config {shown}: {e}")))?;
        dataset.validate().map_err(|e| ConfigError(format!("config {shown}: {e}")))?;
        let checks =
            [file.skills.validate(), file.run.validate(), file.high_level.validate(), file.meta_test.validate(), file.sisl.validate()];
        if let Some(Err(e)) = checks.into_iter().find(Result::is_err) {
            return Err(ConfigError(format!("config {shown}: {e}")));
        }
        Ok(Config {
            path: path.into(),
            base_dir: base_dir.into(),
            world,
            dataset,
            skills: file.skills,
            run: file.run,
            high_level: file.high_level,
            meta_test: file.meta_test,
            sisl: file.sisl,
            studies_file: file.studies_file.map(|f| base_dir.join(f)),
            text,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_of_an_offset() {
        assert_eq!(line_col("a = 1\nbb = 2\n", 6), (2, 1));
        assert_eq!(line_col("a = 1\nbb = 2\n", 8), (2, 3));
        assert_eq!(line_col("x", 0), (1, 1));
    }

    #[test]
    fn the_shipped_config_loads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/maze2d.toml");
        let c = Config::load(&path).unwrap();
        assert!(matches!(c.world, WorldConfig::Maze2d(_)));
        assert_eq!(c.skills.model.z_dim, 10);
        assert_eq!(c.dataset.presets["expert"].noise, Some(0.1));
        assert_eq!(c.sisl.relabel, Relabel::Discounted);
    }

    #[test]
    fn the_relabelling_is_chosen_by_name_and_a_bad_one_is_named() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/maze2d.toml");
        let set = |v: &str| Config::load_with_overrides(&path, &[v.to_string()]);
        assert_eq!(set("sisl.relabel=\"events\"").unwrap().sisl.relabel, Relabel::Events);
        let err = set("sisl.relabel=\"sum\"").expect_err("an unknown relabelling").to_string();
        assert!(err.contains("unknown variant `sum`"), "{err}");
        let err = set("sisl.return_max=0").expect_err("a zero cap").to_string();
        assert!(err.contains("sisl.return_max"), "{err}");
    }

    #[test]
    fn an_override_that_breaks_the_parse_is_named_not_a_line_of_the_file() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/maze2d.toml");
        let sets = ["run.seed=3".to_string(), "run.device=\"tpu\"".to_string()];
        let err = Config::load_with_overrides(&path, &sets).expect_err("an unknown device").to_string();
        assert!(err.contains("--set run.device=\"tpu\": unknown variant `tpu`"), "{err}");
        assert!(!err.contains(" line "), "{err}");
    }
}

//! The run config file: TOML with unknown keys rejected, resolved into a world and its dataset settings, errors on one line.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use sisl_envs::dataset::DatasetConfig;
use sisl_envs::maze2d::Maze2dConfig;
use sisl_envs::{WORLDS, WorldConfig};

use crate::failure::bad_input;

/// The file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    /// Which world: one of [`WORLDS`].
    world: String,
    /// Maze2D settings (defaults: D4RL's point mass with SiMPL's tasks).
    #[serde(default)]
    maze2d: Option<Maze2dConfig>,
    /// Dataset budget, seed and presets.
    dataset: DatasetConfig,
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
}

/// `line L, column C` of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

impl Config {
    /// Reads, parses and validates `path`; every failure is a one-line bad-input error naming the file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let shown = path.display();
        let text = std::fs::read_to_string(path).map_err(|e| bad_input(format!("cannot read config {shown}: {e}")))?;
        let file: ConfigFile = toml::from_str(&text).map_err(|e| {
            let at = e.span().map(|s| line_col(&text, s.start));
            let message = e.message().trim().replace('\n', " ");
            match at {
                Some((l, c)) => bad_input(format!("config {shown} line {l} column {c}: {message}")),
                None => bad_input(format!("config {shown}: {message}")),
            }
        })?;
        let world = match file.world.as_str() {
            "maze2d" => WorldConfig::Maze2d(file.maze2d.unwrap_or_default()),
            other => return Err(bad_input(format!("config {shown}: unknown world '{other}' (known: {})", WORLDS.join(", ")))),
        };
        file.dataset.validate().map_err(|e| bad_input(format!("config {shown}: {e}")))?;
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(Config { path: path.into(), base_dir, world, dataset: file.dataset })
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
}

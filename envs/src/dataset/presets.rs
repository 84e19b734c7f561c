//! The `[dataset]` config section: the default budget and seed, and the named presets (the paper's datasets), inline or from a world's presets file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::{EnvError, NoiseModel};

/// Dataset defaults and presets of a world's config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetConfig {
    /// Transitions collected when neither the preset nor the command line says otherwise.
    pub transitions: usize,
    /// Seed used when the command line gives none.
    #[serde(default)]
    pub seed: u64,
    /// Gaussian action-noise σ of the dataset `sisl run` trains on.
    #[serde(default)]
    pub noise: Option<f64>,
    /// ... or its random-action injection probability.
    #[serde(default)]
    pub inject: Option<f64>,
    /// ... or the σ of an expert that acts for a random prefix of each episode (random actions after).
    #[serde(default)]
    pub expert_prefix: Option<f64>,
    /// Named datasets, e.g. `expert`, `0.5`, `1.0`, `1.5`, `inject-0.25`.
    #[serde(default)]
    pub presets: BTreeMap<String, DatasetPreset>,
    /// ... or a TOML file of them (one table per preset), relative to the config's data directory: one
    /// world's datasets shared by its full, small and smoke configs.
    #[serde(default)]
    pub presets_file: Option<PathBuf>,
}

/// One named dataset: exactly one noise model, and optionally its own size.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetPreset {
    /// Gaussian action-noise σ.
    pub noise: Option<f64>,
    /// Random-action injection probability.
    pub inject: Option<f64>,
    /// σ of an expert acting for a prefix of each episode of uniform random length, random actions after.
    pub expert_prefix: Option<f64>,
    /// Transitions of this dataset.
    pub transitions: Option<usize>,
    /// ... or its size as a fraction of the config's `[dataset] transitions` (the appendix's 50/25/10 %).
    pub fraction: Option<f64>,
}

impl DatasetPreset {
    /// The preset's noise model; `name` is used in the error.
    pub fn noise_model(&self, name: &str) -> Result<NoiseModel, EnvError> {
        noise_model(&format!("dataset.presets.{name}"), self.noise, self.inject, self.expert_prefix)
    }

    /// The preset's transitions, if it sets them: its own, or its fraction of `default` (at least 1).
    pub fn transitions_of(&self, default: usize) -> Option<usize> {
        self.transitions.or(self.fraction.map(|f| ((default as f64 * f).round() as usize).max(1)))
    }

    /// The `--set` overrides that make a config's run data this preset's: its noise model (which
    /// replaces the config's, see `sisl_config::overrides`) and its size where it sets one.
    pub fn overrides(&self, name: &str, default_transitions: usize) -> Result<Vec<String>, EnvError> {
        let mut out = vec![match self.noise_model(name)? {
            NoiseModel::Gaussian { sigma } => format!("dataset.noise={sigma}"),
            NoiseModel::Inject { probability } => format!("dataset.inject={probability}"),
            NoiseModel::ExpertPrefix { sigma } => format!("dataset.expert_prefix={sigma}"),
        }];
        out.extend(self.transitions_of(default_transitions).map(|n| format!("dataset.transitions={n}")));
        Ok(out)
    }
}

impl DatasetConfig {
    /// The noise model of the run's dataset (`[dataset] noise` or `inject`).
    pub fn run_noise(&self) -> Result<NoiseModel, EnvError> {
        noise_model("dataset", self.noise, self.inject, self.expert_prefix)
    }

    /// Checks the default budget and every preset.
    pub fn validate(&self) -> Result<(), EnvError> {
        if self.transitions == 0 {
            return Err(EnvError::setting("dataset.transitions", "must be at least 1"));
        }
        if self.noise.is_some() || self.inject.is_some() || self.expert_prefix.is_some() {
            self.run_noise()?;
        }
        for (name, p) in &self.presets {
            p.noise_model(name)?;
            let key = |k: &str| format!("dataset.presets.{name}.{k}");
            match (p.transitions, p.fraction) {
                (Some(0), _) => return Err(EnvError::setting(key("transitions"), "must be at least 1")),
                (Some(_), Some(_)) => return Err(EnvError::setting(key("fraction"), "give `transitions` or `fraction`, not both")),
                (_, Some(f)) if !(f > 0.0 && f <= 1.0) => {
                    return Err(EnvError::setting(key("fraction"), format!("must be in (0, 1], got {f}")));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Reads `presets_file` (relative to `base_dir`) into `presets`; a config gives its presets
    /// inline or by file, not both.
    pub fn read_presets_file(&mut self, base_dir: &Path) -> Result<(), EnvError> {
        let Some(file) = &self.presets_file else { return Ok(()) };
        if !self.presets.is_empty() {
            return Err(EnvError::setting("dataset.presets_file", "give the presets inline or by file, not both"));
        }
        let path = base_dir.join(file);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| EnvError::setting("dataset.presets_file", format!("cannot read {}: {e}", path.display())))?;
        self.presets = toml::from_str(&text).map_err(|e| {
            EnvError::setting("dataset.presets_file", format!("{}: {}", path.display(), e.message().trim().replace('\n', " ")))
        })?;
        Ok(())
    }
}

/// The one noise model that `key`'s section names.
fn noise_model(key: &str, noise: Option<f64>, inject: Option<f64>, expert_prefix: Option<f64>) -> Result<NoiseModel, EnvError> {
    let (model, field) = match (noise, inject, expert_prefix) {
        (Some(s), None, None) => (NoiseModel::gaussian(s), "noise"),
        (None, Some(p), None) => (NoiseModel::inject(p), "inject"),
        (None, None, Some(s)) => (NoiseModel::expert_prefix(s), "expert_prefix"),
        _ => {
            return Err(EnvError::setting(
                key,
                "needs exactly one of `noise` (σ), `inject` (probability) or `expert_prefix` (the prefix expert's σ)",
            ));
        }
    };
    model.map_err(|e| match e {
        EnvError::InvalidSetting { message, .. } => EnvError::setting(format!("{key}.{field}"), message),
        other => other,
    })
}

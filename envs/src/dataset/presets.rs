//! The `[dataset]` config section: the default budget and seed, and the named presets (the paper's datasets).

use std::collections::BTreeMap;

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
    /// Named datasets, e.g. `expert`, `0.5`, `1.0`, `1.5`, `inject-0.25`.
    #[serde(default)]
    pub presets: BTreeMap<String, DatasetPreset>,
}

/// One named dataset: exactly one noise model, and optionally its own size.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetPreset {
    /// Gaussian action-noise σ.
    pub noise: Option<f64>,
    /// Random-action injection probability.
    pub inject: Option<f64>,
    /// Transitions of this dataset.
    pub transitions: Option<usize>,
}

impl DatasetPreset {
    /// The preset's noise model; `name` is used in the error.
    pub fn noise_model(&self, name: &str) -> Result<NoiseModel, EnvError> {
        let key = format!("dataset.presets.{name}");
        match (self.noise, self.inject) {
            (Some(s), None) => NoiseModel::gaussian(s).map_err(|e| EnvError::setting(&key, e.to_string())),
            (None, Some(p)) => NoiseModel::inject(p).map_err(|e| EnvError::setting(&key, e.to_string())),
            _ => Err(EnvError::setting(key, "needs exactly one of `noise` or `inject`")),
        }
    }
}

impl DatasetConfig {
    /// The noise model of the run's dataset (`[dataset] noise` or `inject`).
    pub fn run_noise(&self) -> Result<NoiseModel, EnvError> {
        match (self.noise, self.inject) {
            (Some(s), None) => NoiseModel::gaussian(s).map_err(|e| EnvError::setting("dataset.noise", e.to_string())),
            (None, Some(p)) => NoiseModel::inject(p).map_err(|e| EnvError::setting("dataset.inject", e.to_string())),
            _ => Err(EnvError::setting("dataset", "a run needs exactly one of `noise` (σ) or `inject` (probability)")),
        }
    }

    /// Checks the default budget and every preset.
    pub fn validate(&self) -> Result<(), EnvError> {
        if self.transitions == 0 {
            return Err(EnvError::setting("dataset.transitions", "must be at least 1"));
        }
        if self.noise.is_some() || self.inject.is_some() {
            self.run_noise()?;
        }
        for (name, p) in &self.presets {
            p.noise_model(name)?;
            if p.transitions == Some(0) {
                return Err(EnvError::setting(format!("dataset.presets.{name}.transitions"), "must be at least 1"));
            }
        }
        Ok(())
    }
}

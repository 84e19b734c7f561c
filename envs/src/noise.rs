//! Action-noise models of the offline datasets: Gaussian noise then clipping, or uniform random-action injection.

use rand::RngExt;
use rand_distr::StandardNormal;
use serde::Serialize;

use crate::EnvError;
use sisl_core::rng::SislRng;

/// How the expert's action is corrupted before it is executed and recorded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NoiseModel {
    /// `a + N(0, σ²)` per dimension, then clipped to the action bounds (SPEC §4).
    Gaussian { sigma: f64 },
    /// With probability `probability` the whole action is replaced by a uniform random one (appendix).
    Inject { probability: f64 },
}

impl NoiseModel {
    /// A Gaussian model; σ must be finite and ≥ 0.
    pub fn gaussian(sigma: f64) -> Result<Self, EnvError> {
        if sigma.is_finite() && sigma >= 0.0 {
            Ok(NoiseModel::Gaussian { sigma })
        } else {
            Err(EnvError::setting("noise", format!("σ must be a finite number >= 0, got {sigma}")))
        }
    }

    /// An injection model; the probability must be in [0, 1].
    pub fn inject(probability: f64) -> Result<Self, EnvError> {
        if (0.0..=1.0).contains(&probability) {
            Ok(NoiseModel::Inject { probability })
        } else {
            Err(EnvError::setting("inject", format!("probability must be in [0, 1], got {probability}")))
        }
    }

    /// Corrupts `action` in place and clips it to `[low, high]`.
    pub fn apply(&self, action: &mut [f32], low: &[f32], high: &[f32], rng: &mut SislRng) {
        match *self {
            NoiseModel::Gaussian { sigma } => {
                for a in action.iter_mut() {
                    let n: f64 = rng.sample(StandardNormal);
                    *a = (*a as f64 + sigma * n) as f32;
                }
            }
            NoiseModel::Inject { probability } => {
                let u: f64 = rng.random();
                if u < probability {
                    for (i, a) in action.iter_mut().enumerate() {
                        *a = rng.random_range(low[i]..=high[i]);
                    }
                }
            }
        }
        for (i, a) in action.iter_mut().enumerate() {
            *a = a.clamp(low[i], high[i]);
        }
    }

    /// A short label for file names and logs, e.g. `gauss-0.5` or `inject-0.25`.
    pub fn label(&self) -> String {
        match self {
            NoiseModel::Gaussian { sigma } => format!("gauss-{sigma}"),
            NoiseModel::Inject { probability } => format!("inject-{probability}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sisl_core::rng::seeded;

    #[test]
    fn rejects_bad_parameters() {
        assert!(NoiseModel::gaussian(-0.1).is_err());
        assert!(NoiseModel::gaussian(f64::NAN).is_err());
        assert!(NoiseModel::inject(1.5).is_err());
        assert!(NoiseModel::inject(-0.01).is_err());
        assert!(NoiseModel::inject(1.0).is_ok());
    }

    #[test]
    fn gaussian_noise_has_its_sigma_and_is_clipped() {
        let m = NoiseModel::gaussian(0.2).unwrap();
        let mut rng = seeded(1, 2);
        let (mut sum, mut sq, n) = (0.0, 0.0, 20_000);
        for _ in 0..n {
            let mut a = [0.0f32];
            m.apply(&mut a, &[-1.0], &[1.0], &mut rng);
            sum += a[0] as f64;
            sq += (a[0] as f64).powi(2);
        }
        let std = (sq / n as f64 - (sum / n as f64).powi(2)).sqrt();
        assert!((std - 0.2).abs() < 0.01, "std {std}");
        let big = NoiseModel::gaussian(5.0).unwrap();
        for _ in 0..1000 {
            let mut a = [0.9f32, -0.9];
            big.apply(&mut a, &[-1.0; 2], &[1.0; 2], &mut rng);
            assert!(a.iter().all(|x| (-1.0..=1.0).contains(x)));
        }
    }

    #[test]
    fn injection_replaces_at_its_rate() {
        let m = NoiseModel::inject(0.25).unwrap();
        let mut rng = seeded(3, 4);
        let replaced = (0..20_000)
            .filter(|_| {
                let mut a = [0.5f32, 0.5];
                m.apply(&mut a, &[-1.0; 2], &[1.0; 2], &mut rng);
                a != [0.5, 0.5]
            })
            .count();
        assert!((replaced as f64 / 20_000.0 - 0.25).abs() < 0.015, "{replaced}");
    }
}

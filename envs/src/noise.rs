//! Action-noise models of the offline datasets: Gaussian noise then clipping, uniform random-action injection, or the expert for a random prefix of each episode.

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
    /// The expert with Gaussian noise σ for the first `h` steps of each episode, `h` drawn per episode
    /// uniformly from `0..=max_steps`, uniform random actions after: data of diverse quality (the
    /// appendix's "medium" Kitchen dataset, return ≈ 2 of 4).
    ExpertPrefix { sigma: f64 },
}

/// A noise model as it acts within one episode: it knows the episode's step and, for
/// [`NoiseModel::ExpertPrefix`], the step from which the actions are random.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeNoise {
    model: NoiseModel,
    step: usize,
    random_from: Option<usize>,
}

impl EpisodeNoise {
    /// Corrupts this step's `action` in place and clips it to `[low, high]`.
    pub fn apply(&mut self, action: &mut [f32], low: &[f32], high: &[f32], rng: &mut SislRng) {
        if self.random_from.is_some_and(|h| self.step >= h) {
            uniform_action(action, low, high, rng);
        } else {
            self.model.apply(action, low, high, rng);
        }
        self.step += 1;
    }

    /// The step from which this episode's actions are uniform random, if any.
    pub fn random_from(&self) -> Option<usize> {
        self.random_from
    }
}

fn uniform_action(action: &mut [f32], low: &[f32], high: &[f32], rng: &mut SislRng) {
    for (i, a) in action.iter_mut().enumerate() {
        *a = rng.random_range(low[i]..=high[i]);
    }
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

    /// An expert-prefix model; σ must be finite and ≥ 0.
    pub fn expert_prefix(sigma: f64) -> Result<Self, EnvError> {
        Self::gaussian(sigma).map(|_| NoiseModel::ExpertPrefix { sigma })
    }

    /// The model for one episode of at most `max_steps` steps; draws from `rng` only for
    /// [`NoiseModel::ExpertPrefix`], so the other models' datasets do not depend on it.
    pub fn episode(&self, max_steps: usize, rng: &mut SislRng) -> EpisodeNoise {
        let random_from = match self {
            NoiseModel::ExpertPrefix { .. } => Some(rng.random_range(0..=max_steps)),
            _ => None,
        };
        EpisodeNoise { model: *self, step: 0, random_from }
    }

    /// Corrupts `action` in place and clips it to `[low, high]` (an expert prefix's noise before its
    /// random steps; [`EpisodeNoise::apply`] switches to them).
    pub fn apply(&self, action: &mut [f32], low: &[f32], high: &[f32], rng: &mut SislRng) {
        match *self {
            NoiseModel::Gaussian { sigma } | NoiseModel::ExpertPrefix { sigma } => {
                for a in action.iter_mut() {
                    let n: f64 = rng.sample(StandardNormal);
                    *a = (*a as f64 + sigma * n) as f32;
                }
            }
            NoiseModel::Inject { probability } => {
                let u: f64 = rng.random();
                if u < probability {
                    uniform_action(action, low, high, rng);
                }
            }
        }
        for (i, a) in action.iter_mut().enumerate() {
            *a = a.clamp(low[i], high[i]);
        }
    }

    /// A short label for file names and logs, e.g. `gauss-0.5`, `inject-0.25` or `prefix-0.05`.
    pub fn label(&self) -> String {
        match self {
            NoiseModel::Gaussian { sigma } => format!("gauss-{sigma}"),
            NoiseModel::Inject { probability } => format!("inject-{probability}"),
            NoiseModel::ExpertPrefix { sigma } => format!("prefix-{sigma}"),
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
        assert!(NoiseModel::expert_prefix(-1.0).is_err());
        assert!(NoiseModel::expert_prefix(f64::INFINITY).is_err());
    }

    #[test]
    fn an_expert_prefix_is_noisy_expert_then_uniform_random_from_a_uniform_step() {
        let m = NoiseModel::expert_prefix(0.0).unwrap();
        let mut rng = seeded(5, 6);
        let mut handovers = vec![];
        for _ in 0..2000 {
            let mut ep = m.episode(10, &mut rng);
            let h = ep.random_from().expect("an expert prefix hands over");
            handovers.push(h);
            for t in 0..10 {
                let mut a = [0.25f32, -0.25];
                ep.apply(&mut a, &[-1.0; 2], &[1.0; 2], &mut rng);
                assert_eq!(a == [0.25, -0.25], t < h, "step {t}, random from {h}: {a:?}");
            }
        }
        // Every handover step 0..=10 occurs, each about 1/11 of the time.
        for h in 0..=10 {
            let share = handovers.iter().filter(|&&x| x == h).count() as f64 / 2000.0;
            assert!((share - 1.0 / 11.0).abs() < 0.025, "step {h}: {share}");
        }
        let mut g = NoiseModel::gaussian(0.1).unwrap().episode(10, &mut rng);
        assert_eq!(g.random_from(), None);
        let (mut a, mut b) = ([0.0f32], [0.0f32]);
        let (mut r1, mut r2) = (seeded(9, 9), seeded(9, 9));
        g.apply(&mut a, &[-1.0], &[1.0], &mut r1);
        NoiseModel::gaussian(0.1).unwrap().apply(&mut b, &[-1.0], &[1.0], &mut r2);
        assert_eq!(a, b, "per episode the Gaussian model is the step model");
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

//! Every H_s-step window that fits inside an episode, split by episode into training and held-out sets.

use rand::{Rng, RngExt};
use sisl_core::rng::seeded;
use sisl_envs::dataset::OfflineDataset;

/// The windows of a dataset. Held-out episodes are chosen by the seed, never by position, so
/// they cover every offline pair in expectation.
#[derive(Debug, Clone)]
pub struct Windows {
    observations: Vec<f32>,
    actions: Vec<f32>,
    obs_dim: usize,
    act_dim: usize,
    horizon: usize,
    train: Vec<usize>,
    holdout: Vec<usize>,
    holdout_episodes: usize,
}

impl Windows {
    /// Cuts `ds` into windows of `horizon` steps; `holdout_fraction` of the episodes (at least
    /// one when the fraction is positive and there are two or more) go to the held-out set.
    pub fn new(ds: &OfflineDataset, horizon: usize, holdout_fraction: f64, seed: u64) -> Result<Self, String> {
        let episodes: Vec<_> = ds.episodes().into_iter().filter(|e| e.len() >= horizon).collect();
        if episodes.is_empty() {
            return Err(format!("no episode is at least {horizon} steps long, so no skill window fits"));
        }
        let mut order: Vec<usize> = (0..episodes.len()).collect();
        let mut rng = seeded(seed, 0x5eed_0001);
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let n_hold = if holdout_fraction > 0.0 && episodes.len() >= 2 {
            ((episodes.len() as f64 * holdout_fraction).round() as usize).clamp(1, episodes.len() - 1)
        } else {
            0
        };
        let mut held = vec![false; episodes.len()];
        for &i in &order[..n_hold] {
            held[i] = true;
        }
        let (mut train, mut holdout) = (Vec::new(), Vec::new());
        for (i, e) in episodes.iter().enumerate() {
            let starts = e.start..=e.end - horizon;
            if held[i] { holdout.extend(starts) } else { train.extend(starts) }
        }
        Ok(Windows {
            observations: ds.observations.clone(),
            actions: ds.actions.clone(),
            obs_dim: ds.obs_dim,
            act_dim: ds.act_dim,
            horizon,
            train,
            holdout,
            holdout_episodes: n_hold,
        })
    }

    pub fn train_len(&self) -> usize {
        self.train.len()
    }

    pub fn holdout_len(&self) -> usize {
        self.holdout.len()
    }

    pub fn holdout_episodes(&self) -> usize {
        self.holdout_episodes
    }

    /// Row-major states `[n, horizon, obs_dim]` and actions `[n, horizon, act_dim]` of the windows starting at `starts`.
    pub fn gather(&self, starts: &[usize]) -> (Vec<f32>, Vec<f32>) {
        let (h, od, ad) = (self.horizon, self.obs_dim, self.act_dim);
        let mut s = Vec::with_capacity(starts.len() * h * od);
        let mut a = Vec::with_capacity(starts.len() * h * ad);
        for &t in starts {
            s.extend_from_slice(&self.observations[t * od..(t + h) * od]);
            a.extend_from_slice(&self.actions[t * ad..(t + h) * ad]);
        }
        (s, a)
    }

    /// `n` training windows drawn uniformly with replacement.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> (Vec<f32>, Vec<f32>) {
        let starts: Vec<usize> = (0..n).map(|_| self.train[rng.random_range(0..self.train.len())]).collect();
        self.gather(&starts)
    }

    /// Up to `max` held-out window starts, evenly spaced (the same ones every evaluation).
    pub fn holdout_starts(&self, max: usize) -> Vec<usize> {
        spaced(&self.holdout, max)
    }

    /// Up to `max` training window starts, evenly spaced: the training-set counterpart of the held-out error.
    pub fn train_starts(&self, max: usize) -> Vec<usize> {
        spaced(&self.train, max)
    }
}

fn spaced(v: &[usize], max: usize) -> Vec<usize> {
    if v.len() <= max {
        return v.to_vec();
    }
    (0..max).map(|i| v[i * v.len() / max]).collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Episodes of the given lengths; observation i = i, action i = −i.
    pub(crate) fn dataset(lengths: &[usize]) -> OfflineDataset {
        let n: usize = lengths.iter().sum();
        let mut timeouts = vec![false; n];
        let mut end = 0;
        for l in lengths {
            end += l;
            timeouts[end - 1] = true;
        }
        OfflineDataset {
            states: None,
            obs_dim: 1,
            act_dim: 1,
            observations: (0..n).map(|i| i as f32).collect(),
            actions: (0..n).map(|i| -(i as f32)).collect(),
            next_observations: (0..n).map(|i| i as f32 + 1.0).collect(),
            terminals: vec![false; n],
            timeouts,
            metadata: serde_json::json!({}),
        }
    }

    #[test]
    fn windows_stay_inside_episodes() {
        let w = Windows::new(&dataset(&[12, 5, 10]), 10, 0.0, 0).unwrap();
        // 3 windows in the first episode, none in the 5-step one, 1 in the last.
        assert_eq!(w.train_len(), 4);
        let (s, a) = w.gather(&w.train_starts(10));
        assert_eq!(s.len(), 40);
        assert_eq!(&s[30..40], &(17..27).map(|i| i as f32).collect::<Vec<_>>()[..]);
        assert_eq!(a[30], -17.0);
    }

    #[test]
    fn holdout_takes_whole_episodes() {
        let w = Windows::new(&dataset(&[20; 40]), 10, 0.05, 1).unwrap();
        assert_eq!(w.holdout_episodes(), 2);
        assert_eq!(w.holdout_len(), 2 * 11);
        assert_eq!(w.train_len(), 38 * 11);
        assert!(Windows::new(&dataset(&[5, 5]), 10, 0.05, 1).is_err());
    }
}

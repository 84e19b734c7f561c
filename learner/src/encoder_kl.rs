//! β_e, the task encoder's KL coefficient: one for all tasks or one per training task (the release's), each tuned toward the target KL on its tasks' KLs.

use serde::{Deserialize, Serialize};
use sisl_nets::KlCoefficient;

/// β_e of every task. In a checkpoint's `state.json` a list (one per task, or one shared); a
/// single coefficient (checkpoints before per-task β) reads as the shared one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "Stored", into = "Vec<KlCoefficient>")]
pub struct EncoderKl {
    betas: Vec<KlCoefficient>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Stored {
    List(Vec<KlCoefficient>),
    One(KlCoefficient),
}

impl From<Stored> for EncoderKl {
    fn from(s: Stored) -> Self {
        match s {
            Stored::List(betas) => EncoderKl { betas },
            Stored::One(b) => EncoderKl { betas: vec![b] },
        }
    }
}

impl From<EncoderKl> for Vec<KlCoefficient> {
    fn from(e: EncoderKl) -> Self {
        e.betas
    }
}

impl EncoderKl {
    /// `high_level`'s β_e, per task over `tasks` training tasks when `encoder_kl_per_task`.
    pub fn new(hl: &sisl_config::high_level::HighLevelConfig, tasks: usize) -> Self {
        let one = KlCoefficient::new(hl.encoder_kl_init, hl.encoder_target_kl, hl.coefficient_lr);
        EncoderKl { betas: vec![one; if hl.encoder_kl_per_task { tasks.max(1) } else { 1 }] }
    }

    /// β_e of training task `task`.
    pub fn of(&self, task: usize) -> f64 {
        self.betas[if self.betas.len() == 1 { 0 } else { task }].value()
    }

    /// The mean β_e over the tasks (what the metrics log).
    pub fn mean(&self) -> f64 {
        self.betas.iter().map(KlCoefficient::value).sum::<f64>() / self.betas.len() as f64
    }

    /// One step toward the target KL from an update's `(task, KL)` pairs: the shared β_e on their
    /// mean, or each task's β_e on the mean of its own pairs (a task absent from them is left as it is).
    pub fn update(&mut self, kls: &[(usize, f64)]) {
        if kls.is_empty() {
            return;
        }
        if self.betas.len() == 1 {
            self.betas[0].update(kls.iter().map(|(_, k)| k).sum::<f64>() / kls.len() as f64);
            return;
        }
        let mut sums = std::collections::BTreeMap::<usize, (f64, usize)>::new();
        for &(t, k) in kls {
            let e = sums.entry(t).or_default();
            *e = (e.0 + k, e.1 + 1);
        }
        for (t, (sum, n)) in sums {
            self.betas[t].update(sum / n as f64);
        }
    }

    /// How many coefficients: 1 shared, or one per training task.
    pub fn len(&self) -> usize {
        self.betas.len()
    }

    pub fn is_empty(&self) -> bool {
        self.betas.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hl(per_task: bool) -> sisl_config::high_level::HighLevelConfig {
        sisl_config::high_level::HighLevelConfig { encoder_kl_per_task: per_task, ..Default::default() }
    }

    #[test]
    fn per_task_coefficients_move_only_with_their_own_tasks_kl() {
        let mut b = EncoderKl::new(&hl(true), 3);
        let start = b.of(0);
        // Task 2's KL is above the target (its β grows), task 0's below it (an increase-only β
        // stays), task 1 is not in the batch.
        for _ in 0..50 {
            b.update(&[(0, 0.1), (2, 40.0), (2, 60.0)]);
        }
        assert!(b.of(2) > start && b.of(0) == start && b.of(1) == start, "{b:?}");
        assert!((b.mean() - (b.of(2) + 2.0 * start) / 3.0).abs() < 1e-15);
        let mut shared = EncoderKl::new(&hl(false), 3);
        shared.update(&[(0, 0.1), (2, 50.0)]);
        assert_eq!(shared.of(0), shared.of(2));
        assert_eq!((shared.len(), b.len()), (1, 3));
    }

    #[test]
    fn a_checkpoint_reads_back_and_a_single_coefficient_reads_as_the_shared_one() {
        let mut b = EncoderKl::new(&hl(true), 2);
        b.update(&[(1, 0.5)]);
        let back: EncoderKl = serde_json::from_str(&serde_json::to_string(&b).unwrap()).unwrap();
        assert_eq!(back, b);
        let one = serde_json::to_string(&KlCoefficient::new(0.01, 10.0, 3e-4)).unwrap();
        let old: EncoderKl = serde_json::from_str(&one).unwrap();
        assert!(old.len() == 1 && (old.of(7) - 0.01).abs() < 1e-12);
    }
}

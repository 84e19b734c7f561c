//! Running mean and variance of vectors, one set per group (a task), kept as untracked module parameters so a checkpoint carries them (the release's `RunningMeanStd`).

use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor, TensorData};

/// Rows `start..start + len` of a batch belong to group `group`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowGroup {
    pub group: usize,
    pub start: usize,
    pub len: usize,
}

/// The groups of a batch whose rows come in runs of the same group index (`rows[i]`: row i's).
pub fn row_groups(rows: &[usize]) -> Vec<RowGroup> {
    let mut out: Vec<RowGroup> = Vec::new();
    for (i, &g) in rows.iter().enumerate() {
        match out.last_mut() {
            Some(last) if last.group == g => last.len += 1,
            _ => out.push(RowGroup { group: g, start: i, len: 1 }),
        }
    }
    out
}

/// Per group: mean, variance and the count they were made from (starting at mean 0, variance
/// 1, count 1e-4, as the release's). Parameters never track gradients.
#[derive(Module, Debug)]
pub struct RunningStats {
    mean: Param<Tensor<2>>,
    var: Param<Tensor<2>>,
    count: Param<Tensor<1>>,
}

impl RunningStats {
    pub fn new(groups: usize, dim: usize, device: &Device) -> Self {
        RunningStats {
            mean: Param::from_tensor(Tensor::zeros([groups, dim], device)),
            var: Param::from_tensor(Tensor::ones([groups, dim], device)),
            count: Param::from_tensor(Tensor::full([groups], 1e-4, device)),
        }
        .no_grad()
    }

    fn read<const D: usize>(p: &Param<Tensor<D>>) -> Vec<f64> {
        p.val().into_data().iter::<f32>().map(f64::from).collect()
    }

    /// Takes each group's rows of `x` (`[n, dim]` row-major, `n` rows in all) into its statistics
    /// (Chan's parallel update with the rows' unbiased variance, as the release), then returns
    /// `x` with every row normalised by its group's updated mean and standard deviation.
    pub fn update_and_normalise(&mut self, x: &[f32], groups: &[RowGroup]) -> Vec<f32> {
        let dim = self.mean.val().dims()[1];
        let device = self.mean.val().device();
        let (mut mean, mut var, mut count) = (Self::read(&self.mean), Self::read(&self.var), Self::read(&self.count));
        for g in groups.iter().filter(|g| g.len > 1) {
            let rows = &x[g.start * dim..(g.start + g.len) * dim];
            let n = g.len as f64;
            let (m, v, c) =
                (&mut mean[g.group * dim..(g.group + 1) * dim], &mut var[g.group * dim..(g.group + 1) * dim], &mut count[g.group]);
            let total = *c + n;
            for k in 0..dim {
                let col = rows.iter().skip(k).step_by(dim).map(|&v| v as f64);
                let bm = col.clone().sum::<f64>() / n;
                let bv = col.map(|v| (v - bm).powi(2)).sum::<f64>() / (n - 1.0);
                let delta = bm - m[k];
                let m2 = v[k] * *c + bv * n + delta * delta * *c * n / total;
                m[k] += delta * n / total;
                v[k] = m2 / total;
            }
            *c = total;
        }
        let g = count.len();
        *self = RunningStats {
            mean: Param::from_tensor(tensor(&mean, [g, dim], &device)),
            var: Param::from_tensor(tensor(&var, [g, dim], &device)),
            count: Param::from_tensor(tensor(&count, [g], &device)),
        }
        .no_grad();
        // Normalised by the f32 values stored, so a checkpointed run normalises the same.
        let stored = |v: Vec<f64>| -> Vec<f64> { v.into_iter().map(|x| x as f32 as f64).collect() };
        let (mean, var) = (stored(mean), stored(var));
        let mut out = x.to_vec();
        for g in groups {
            for row in out[g.start * dim..(g.start + g.len) * dim].chunks_exact_mut(dim) {
                for (k, v) in row.iter_mut().enumerate() {
                    let i = g.group * dim + k;
                    *v = ((*v as f64 - mean[i]) / (var[i] + 1e-8).sqrt()) as f32;
                }
            }
        }
        out
    }

    /// Each group's mean (row-major `[groups, dim]`).
    pub fn means(&self) -> Vec<f64> {
        Self::read(&self.mean)
    }
}

fn tensor<const D: usize>(v: &[f64], shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(v.iter().map(|&x| x as f32).collect::<Vec<_>>(), shape), device)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_are_runs_of_equal_indices() {
        let g = row_groups(&[3, 3, 1, 1, 1, 3]);
        let want =
            [RowGroup { group: 3, start: 0, len: 2 }, RowGroup { group: 1, start: 2, len: 3 }, RowGroup { group: 3, start: 5, len: 1 }];
        assert_eq!(g, want);
    }

    #[test]
    fn statistics_are_the_pooled_mean_and_variance_per_group() {
        let device = Device::flex();
        let mut s = RunningStats::new(2, 2, &device);
        // Group 1 sees two batches; group 0 one; their numbers never mix.
        let a = [1.0f32, 10.0, 3.0, 30.0, 5.0, 50.0];
        let b = [7.0f32, 70.0, 9.0, 90.0];
        let c = [-1.0f32, 0.0, 1.0, 0.0];
        s.update_and_normalise(&a, &[RowGroup { group: 1, start: 0, len: 3 }]);
        let out = s.update_and_normalise(
            &[&b[..], &c[..]].concat(),
            &[RowGroup { group: 1, start: 0, len: 2 }, RowGroup { group: 0, start: 2, len: 2 }],
        );
        let m = s.means();
        // Pooled over 1, 3, 5, 7, 9 (and the tiny starting count): mean 5, column 2 ten times that.
        assert!((m[2] - 5.0).abs() < 1e-3 && (m[3] - 50.0).abs() < 1e-2, "{m:?}");
        assert!(m[0].abs() < 1e-6 && m[1].abs() < 1e-6, "{m:?}");
        // 9 normalised by group 1's mean 5 and variance 9.2: the release pools each batch's
        // unbiased variance by its count, M2 = 4·3 + 2·2 + 5²·3·2/5 = 46 over 5 rows.
        let want = (9.0 - 5.0) / 9.2f64.sqrt();
        assert!((out[2] as f64 - want).abs() < 2e-3, "{} vs {want}", out[2]);
        // Group 0: mean 0; the second column has zero variance and is left at 0.
        assert!((out[4] + out[6]).abs() < 1e-6 && out[5] == 0.0, "{out:?}");
    }

    #[test]
    fn the_statistics_never_track_gradients() {
        let s = RunningStats::new(3, 4, &Device::flex().autodiff());
        assert!(!s.mean.val().is_require_grad() && !s.var.val().is_require_grad() && !s.count.val().is_require_grad());
    }
}

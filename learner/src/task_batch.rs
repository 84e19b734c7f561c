//! An update's batch of tasks (the prior group with short contexts, the posterior group with full ones), their rows and noise, and the tasks through the task encoder with e sampled per row.

use std::ops::Range;

use burn::tensor::{Tensor, TensorData};
use sisl_nets::{DiagGaussian, TaskEncoder};

use crate::sac::SacBatch;

/// e per row: each task's posterior sampled independently for each of its `batch` rows, with
/// standard-normal `eps` (`[tasks · batch, e]`).
fn per_row_sample(q: &DiagGaussian, batch: usize, eps: Tensor<2>) -> Tensor<2> {
    let [t, e] = q.mean.dims();
    let rep = |x: Tensor<2>| x.unsqueeze_dim::<3>(1).repeat_dim(1, batch).reshape([t * batch, e]);
    rep(q.mean.clone()) + rep(q.std()) * eps
}

/// One group of an update's tasks: where it starts in the update's task list, and its contexts.
pub(crate) struct TaskGroup {
    pub(crate) offset: usize,
    pub(crate) count: usize,
    /// `[count, context, width]`
    pub(crate) sets: Tensor<3>,
    /// The posterior group (full contexts), whose KL tunes β.
    pub(crate) posterior: bool,
}

/// The rows of an update's tasks, `per_task` per task in task order, and their noise.
pub(crate) struct TaskRows {
    pub(crate) batch: SacBatch,
    /// For e per row, `[rows, e]`.
    pub(crate) eps_e: Tensor<2>,
    /// For the TD target's next skill and for the policy step's skill, `[rows, z]`.
    pub(crate) noise2: Tensor<2>,
    pub(crate) noise: Tensor<2>,
}

impl TaskRows {
    /// Rows `start..start + len`.
    pub(crate) fn narrow(&self, start: usize, len: usize) -> TaskRows {
        let n = |t: &Tensor<2>| t.clone().narrow(0, start, len);
        let b = &self.batch;
        TaskRows {
            batch: SacBatch { s: n(&b.s), z: n(&b.z), r: n(&b.r), done: n(&b.done), s2: n(&b.s2) },
            eps_e: n(&self.eps_e),
            noise2: n(&self.noise2),
            noise: n(&self.noise),
        }
    }
}

/// An update's tasks: the groups' contexts and all rows.
pub(crate) struct TaskBatch {
    pub(crate) groups: Vec<TaskGroup>,
    pub(crate) rows: TaskRows,
    /// The same rows in the buffers' layout (PEARL's flat batch is made from them).
    pub(crate) raw_rows: Vec<f32>,
    pub(crate) per_task: usize,
    /// The training task of each of the update's tasks, and its β_e.
    pub(crate) task_ids: Vec<usize>,
    pub(crate) betas: Vec<f64>,
}

/// A shard's tasks encoded: e per row (with the encoder's graph), the sum of their KLs each
/// weighted by its task's β_e (graph too), the unweighted sum's value, and each task's
/// `(training task, KL)` of the posterior group (of every group when there is no posterior one).
pub(crate) struct Encoded {
    pub(crate) e: Tensor<2>,
    pub(crate) weighted_kl: Tensor<1>,
    pub(crate) kl_value: f64,
    pub(crate) tuning_kls: Vec<(usize, f64)>,
}

impl TaskBatch {
    pub(crate) fn tasks(&self) -> usize {
        self.groups.iter().map(|g| g.count).sum()
    }

    pub(crate) fn posterior_tasks(&self) -> usize {
        self.groups.iter().filter(|g| g.posterior).map(|g| g.count).sum()
    }

    /// The tasks `tasks` (of the update's task list) through `encoder`.
    pub(crate) fn encode(&self, encoder: &TaskEncoder, tasks: Range<usize>) -> Encoded {
        let mut es = Vec::new();
        let mut weighted: Option<Tensor<1>> = None;
        let mut kl_value = 0.0;
        let (mut posterior, mut prior) = (Vec::new(), Vec::new());
        let tuned_by_posterior = self.posterior_tasks() > 0;
        for g in &self.groups {
            let (lo, hi) = (tasks.start.max(g.offset), tasks.end.min(g.offset + g.count));
            if lo >= hi {
                continue;
            }
            let q = encoder.forward(g.sets.clone().narrow(0, lo - g.offset, hi - lo));
            let kl = q.kl_standard();
            let values: Vec<f32> = kl.clone().detach().into_data().iter::<f32>().collect();
            kl_value += values.iter().map(|&v| v as f64).sum::<f64>();
            let pairs = self.task_ids[lo..hi].iter().copied().zip(values.iter().map(|&v| v as f64));
            if g.posterior {
                posterior.extend(pairs)
            } else {
                prior.extend(pairs)
            }
            let betas: Vec<f32> = self.betas[lo..hi].iter().map(|&b| b as f32).collect();
            let betas = Tensor::<2>::from_data(TensorData::new(betas, [hi - lo, 1]), &kl.device());
            let term = (kl * betas).sum();
            weighted = Some(match weighted {
                Some(acc) => acc + term,
                None => term,
            });
            let eps = self.rows.eps_e.clone().narrow(0, lo * self.per_task, (hi - lo) * self.per_task);
            es.push(per_row_sample(&q, self.per_task, eps));
        }
        let tuning_kls = if tuned_by_posterior { posterior } else { prior };
        Encoded { e: Tensor::cat(es, 0), weighted_kl: weighted.expect("a shard has at least one task"), kl_value, tuning_kls }
    }
}

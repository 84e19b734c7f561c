//! Data-parallel gradients: a batch cut into a fixed number of shards, each shard's loss differentiated on its own thread with its own copy of the parameters, the gradients summed in shard order.
//!
//! Why: burn-flex parallelises inside each matrix product, which at these sizes (a 128- or
//! 1024-row batch through 128- or 256-wide layers) scales 1.4–1.6× from one to two threads; whole
//! shards on separate threads scale with the cores. The shard count is a setting, not the thread
//! count: with fewer threads than shards the shards run in turn, so a run gives the same numbers
//! on a one-core laptop and a 16-core server.

use std::ops::Range;

use burn::module::Module;
use burn::optim::{GradientsAccumulator, GradientsParams};
use burn::tensor::{Device, Tensor};

/// One shard of a batch: which rows of every batch-sized input it takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// The rows of an `n`-row batch this shard takes: contiguous, sizes differ by at most one.
    pub fn rows(&self, n: usize) -> Range<usize> {
        n * self.index / self.count..n * (self.index + 1) / self.count
    }

    /// This shard's share of an `n`-row mean (its rows / n): a shard's loss is its own mean times
    /// this, so the shards' losses sum to the whole batch's mean.
    pub fn weight(&self, n: usize) -> f64 {
        if n == 0 { 0.0 } else { self.rows(n).len() as f64 / n as f64 }
    }

    /// This shard's rows of a batch-first tensor.
    pub fn take<const D: usize>(&self, t: &Tensor<D>) -> Tensor<D> {
        let r = self.rows(t.dims()[0]);
        t.clone().narrow(0, r.start, r.len())
    }
}

/// Threads for the shards of a gradient: one single-threaded pool per concurrently running shard,
/// so each shard's matrix products stay on its own core.
pub struct GradShards {
    count: usize,
    pools: Vec<rayon::ThreadPool>,
}

impl std::fmt::Debug for GradShards {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "GradShards({} shards on {} threads)", self.count, self.pools.len().max(1))
    }
}

impl GradShards {
    /// `count` shards (at least 1), each on a thread of its own. (Not sized from rayon's global
    /// pool: asking its size would build it before a role sets its thread count.)
    pub fn new(count: usize) -> Self {
        Self::with_threads(count, count)
    }

    /// `count` shards on `threads` threads: with fewer threads than shards they run in turns,
    /// giving the same numbers.
    pub fn with_threads(count: usize, threads: usize) -> Self {
        let count = count.max(1);
        let threads = threads.clamp(1, count);
        let pools = if threads > 1 {
            (0..threads)
                .map(|i| {
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(1)
                        .thread_name(move |_| format!("grad-shard-{i}"))
                        .build()
                        .expect("a one-thread rayon pool")
                })
                .collect()
        } else {
            Vec::new()
        };
        GradShards { count, pools }
    }

    /// The number of shards a batch is cut into.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The shards of a batch of `rows` rows: `count` of them, fewer when the batch is smaller.
    pub fn shards_of(&self, rows: usize) -> Vec<Shard> {
        let count = self.count.min(rows.max(1));
        (0..count).map(|index| Shard { index, count }).collect()
    }

    /// The summed gradient of `loss(module, shard)` over the shards of a `rows`-row batch, and each
    /// shard's by-product in shard order. Each shard differentiates its own copy of `module`
    /// (`fork`: fresh autodiff leaves, so the shards' graphs never merge); `loss` must return the
    /// shard's weighted share of the loss ([`Shard::weight`]) and must not draw random numbers
    /// (draw them for the whole batch first: the order of draws across threads is not fixed).
    /// Other tracked modules a loss reads must be forked inside it, or used through `valid()`.
    pub fn grads<M, T, F>(&self, module: &M, rows: usize, loss: F) -> (GradientsParams, Vec<T>)
    where
        M: Module + Send,
        T: Send,
        F: Fn(&M, Shard) -> (Tensor<1>, T) + Sync,
    {
        let whole = || {
            let (l, out) = loss(module, Shard { index: 0, count: 1 });
            (GradientsParams::from_grads(l.backward(), module), vec![out])
        };
        let shards = self.shards_of(rows);
        if shards.len() == 1 {
            return whole();
        }
        let device = module_device(module);
        let run = |shard: Shard, copy: M| {
            let (l, out) = loss(&copy, shard);
            (GradientsParams::from_grads(l.backward(), &copy), out)
        };
        let results: Vec<(GradientsParams, T)> = if self.pools.is_empty() {
            shards.iter().map(|&s| run(s, module.clone().fork(&device))).collect()
        } else {
            let waves: Vec<&[Shard]> = shards.chunks(self.pools.len()).collect();
            let mut all = Vec::with_capacity(shards.len());
            for wave in waves {
                let copies: Vec<M> = wave.iter().map(|_| module.clone().fork(&device)).collect();
                let run = &run;
                let pools = &self.pools;
                let done: Vec<(GradientsParams, T)> = std::thread::scope(|scope| {
                    let handles: Vec<_> = wave
                        .iter()
                        .zip(copies)
                        .enumerate()
                        .map(|(i, (&s, copy))| scope.spawn(move || pools[i].install(|| run(s, copy))))
                        .collect();
                    handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
                });
                all.extend(done);
            }
            all
        };
        // Every shard differentiates the same parameters, so each must return as many gradients.
        // A shard short of some would be burn-autodiff losing steps to another thread's backward
        // (tracel-ai/burn#5573, seen with leaves reused after a backward; the forks here are fresh,
        // so it is not expected): the batch is then redone on this thread rather than stepped
        // with a gradient silently missing.
        let counts: Vec<usize> = results.iter().map(|(g, _)| g.len()).collect();
        if counts.iter().any(|&c| c != counts[0]) {
            LOST_GRADIENTS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            tracing::warn!(?counts, "a gradient shard came back short of parameters; the batch is redone on one thread");
            return whole();
        }
        let mut sum = GradientsAccumulator::<M>::new();
        let mut outs = Vec::with_capacity(results.len());
        for (g, out) in results {
            sum.accumulate(module, g);
            outs.push(out);
        }
        (sum.grads(), outs)
    }
}

/// The shards' weighted metrics (one array per shard, as [`GradShards::grads`] returns them), summed.
pub fn sum_parts<const K: usize>(parts: &[[f64; K]]) -> [f64; K] {
    parts.iter().fold([0.0; K], |acc, p| std::array::from_fn(|i| acc[i] + p[i]))
}

/// Moves `module`'s gradients out of `grads` (a gradient over several modules, e.g. a tuple's)
/// into their own, for that module's optimizer.
pub fn split_off<M: Module>(grads: &mut GradientsParams, module: &M) -> GradientsParams {
    struct Take<'a> {
        from: &'a mut GradientsParams,
        to: GradientsParams,
    }
    impl burn::module::ModuleVisitor for Take<'_> {
        fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<Tensor<D>>) {
            if let Some(g) = self.from.remove::<D>(param.id) {
                self.to.register::<D>(param.id, g);
            }
        }
    }
    let mut take = Take { from: grads, to: GradientsParams::new() };
    module.visit(&mut take);
    take.to
}

static LOST_GRADIENTS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Sharded gradients redone on one thread because a shard came back short of parameters, in this
/// process so far (0 unless burn-autodiff lost steps across threads).
pub fn redone_batches() -> usize {
    LOST_GRADIENTS.load(std::sync::atomic::Ordering::Relaxed)
}

/// The device a module's parameters live on (the first one found).
fn module_device<M: Module>(module: &M) -> Device {
    module.devices().into_iter().next().expect("a module with parameters")
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Param;
    use burn::nn::{Linear, LinearConfig};
    use burn::tensor::Distribution;

    #[test]
    fn shards_cover_the_rows_once_and_weigh_their_share() {
        for (n, count) in [(128, 2), (7, 3), (1024, 4), (5, 5)] {
            let shards: Vec<Shard> = (0..count).map(|index| Shard { index, count }).collect();
            let rows: Vec<usize> = shards.iter().flat_map(|s| s.rows(n)).collect();
            assert_eq!(rows, (0..n).collect::<Vec<_>>(), "{count} shards of {n}");
            let w: f64 = shards.iter().map(|s| s.weight(n)).sum();
            assert!((w - 1.0).abs() < 1e-12, "weights sum to {w}");
        }
        assert_eq!(GradShards::new(4).shards_of(3).len(), 3, "never an empty shard");
    }

    #[test]
    fn many_sharded_steps_never_lose_a_gradient() {
        // Concurrent forward and backward passes, one per thread, 300 times over: every shard
        // must come back with the gradients of all four parameters (two layers' weights and biases).
        let device = Device::flex().autodiff();
        device.seed(4);
        let (a, b) = (LinearConfig::new(16, 64).init(&device), LinearConfig::new(64, 3).init(&device));
        let net = (a, b);
        let x = Tensor::<2>::random([96, 16], Distribution::Normal(0.0, 1.0), &device);
        let pool = GradShards::new(2);
        for _ in 0..300 {
            let (grads, _) = pool.grads(&net, 96, |(a, b): &(Linear, Linear), s| {
                (b.forward(a.forward(s.take(&x)).tanh()).square().mean().mul_scalar(s.weight(96)), ())
            });
            assert_eq!(grads.len(), 4);
        }
        assert_eq!(redone_batches(), 0, "no shard came back short");
    }

    fn grad_of(pool: GradShards, layer: &Linear, x: &Tensor<2>) -> Vec<f32> {
        let (n, shards) = (x.dims()[0], pool.count());
        let (grads, outs) = pool.grads(layer, n, |m: &Linear, s| {
            let l = m.forward(s.take(x)).square().mean().mul_scalar(s.weight(n));
            (l, s.index)
        });
        assert_eq!(outs, (0..shards.min(n)).collect::<Vec<_>>(), "by-products in shard order");
        let w: Param<Tensor<2>> = layer.weight.clone();
        grads.get::<2>(w.id).expect("a gradient for the weight").into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn sharded_gradients_equal_the_whole_batch_gradient() {
        let device = Device::flex().autodiff();
        device.seed(3);
        let layer = LinearConfig::new(6, 5).init(&device);
        let x = Tensor::<2>::random([37, 6], Distribution::Normal(0.0, 1.0), &device);
        let whole = grad_of(GradShards::new(1), &layer, &x);
        for shards in [2, 3] {
            let split = grad_of(GradShards::new(shards), &layer, &x);
            for (a, b) in whole.iter().zip(&split) {
                assert!((a - b).abs() <= 1e-5 * a.abs().max(1.0), "{shards} shards: {b} vs {a}");
            }
        }
        // The same shard count gives the same bits, run together or in turns.
        assert_eq!(grad_of(GradShards::new(2), &layer, &x), grad_of(GradShards::with_threads(2, 1), &layer, &x));
    }
}

//! One meta-training iteration, the same for every algorithm: sample tasks → the algorithm's orders → publish → collect in episode order → observe → updates → log → the algorithm's after-iteration hook → checkpoint.

use std::time::Instant;

use rand::seq::SliceRandom;
use sisl_protocol::WorkOrder;

use crate::clock::IterationLog;
use crate::learner::Learner;

impl Learner {
    /// One meta-training iteration: collect, update, log.
    pub fn train_iteration(&mut self) -> anyhow::Result<()> {
        let (c, algo) = (&mut self.clock, &mut self.algo);
        let _span = tracing::info_span!("iteration", n = c.iteration + 1).entered();
        let n_train = c.train_tasks;
        let mut tasks: Vec<usize> = (0..n_train).collect();
        tasks.shuffle(&mut c.rng);
        tasks.truncate(match c.config.run.tasks_per_iteration {
            0 => n_train,
            k => k.min(n_train),
        });
        let episodes = algo.orders(c, tasks);
        let (policy_version, flat_version) = algo.publish(c)?;
        let (iteration, skill_version, refine_steps) = (c.iteration as u32 + 1, c.skill_version, algo.refine_steps());
        let order = WorkOrder { iteration, policy_version, skill_version, flat_version, refine_steps, episodes };
        let (collected, arrived) = c.collect_in_order(order)?;
        let results = algo.observe(c, arrived)?;
        let started = Instant::now();
        let (m, updates) = algo.update(c)?;
        let update_s = started.elapsed().as_secs_f64();
        c.iteration += 1;
        let log = IterationLog { updates, collected, update_s, beta: algo.beta() };
        c.log("train", c.iteration, &results, &m, log)?;
        algo.after_iteration(c)?;
        // After the refresh, so that a resumed run starts with the skills and π_h it had.
        if c.iteration.is_multiple_of(c.config.run.checkpoint_every) || c.iteration == c.config.run.iterations {
            self.checkpoint()?;
        }
        Ok(())
    }
}

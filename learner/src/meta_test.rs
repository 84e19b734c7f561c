//! Meta-test (Algorithm 2) on the unseen tasks: one loop over the algorithm's per-task agents (`TaskAgents`) — publish, one episode per task, fine-tune, log — then the final evaluation.

use std::time::Instant;

use crate::clock::IterationLog;
use crate::final_eval::{EvalPass, MEAN_SKILL_STREAM, TestOutcome, evaluate, final_eval};
use crate::learner::Learner;
use crate::test_agents::{publish_task_policies, test_order, work_order};

impl Learner {
    /// Runs meta-test on the configured test tasks and logs `phase = test` rows, then the final
    /// evaluation (`phase = eval`).
    pub fn meta_test(&mut self, test_tasks: usize) -> anyhow::Result<TestOutcome> {
        let mt = self.clock.config.meta_test.clone();
        let n_tasks = if mt.tasks == 0 { test_tasks } else { mt.tasks.min(test_tasks) };
        let c = &mut self.clock;
        let mut agents = self.algo.test_agents(c, n_tasks)?;
        let latents = agents.latents().to_vec();
        let service = agents.service();
        let beta = self.algo.beta();
        let mut final_return = 0.0;
        for it in 1..=mt.iterations {
            let _span = tracing::info_span!("meta_test_iteration", n = it).entered();
            let version = publish_task_policies(c, service, &agents.weights())?;
            let episodes = (0..n_tasks).map(|task| test_order(c, service, task, latents[task].clone(), true)).collect();
            let (collected, arrived) = c.collect_in_order(work_order(c, service, it as u32, version, episodes))?;
            let mut results = Vec::new();
            let mut new_rows = vec![0usize; n_tasks];
            for a in arrived {
                let task = a.result.task as usize;
                new_rows[task] += agents.observe(task, &a);
                results.push(a.result);
            }
            let started = Instant::now();
            let _fine_tune = tracing::info_span!("fine_tune").entered();
            let (m, updates) = agents.fine_tune(c, &new_rows)?;
            let update_s = started.elapsed().as_secs_f64();
            final_return = results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len().max(1) as f64;
            c.log("test", it, &results, &m, IterationLog { updates, collected, update_s, beta })?;
            drop(_fine_tune);
            if mt.deterministic_eval {
                // The release's score: the fine-tuned policies at each skill's mean, on seeds of
                // their own (the fine-tuning episodes are those of a run without it).
                let own_stream = Some(MEAN_SKILL_STREAM + it as u64);
                let (iteration, order_iteration) = (it, it as u32);
                let pass =
                    EvalPass { per_task: 1, stochastic: false, phase: "test_mean", iteration, order_iteration, own_stream, record: false };
                evaluate(c, service, (&agents.weights(), &latents), pass, beta)?;
            }
        }
        let (eval, eval_mean) = final_eval(c, service, (&agents.weights(), &latents), mt.iterations, beta)?;
        Ok(TestOutcome { final_return, eval, eval_mean })
    }
}

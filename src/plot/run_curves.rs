//! Learning-curve PNGs of a run directory: meta-training (returns, success, losses, KL coefficients), SISL's refinement loop (`B_on`'s return and length, π_h against π_imp, the update budgets) and meta-test (return and success per fine-tuning iteration).

use std::path::Path;

use sisl_config::metrics_csv::read_labeled;
use sisl_config::run_dir::{Pass, RunDir};

use crate::plot::curves::metrics_png;

/// Writes `plots/meta-train.png` and `plots/meta-test.png` from `metrics.csv` (and the same
/// from `metrics-meta-test.csv` when a meta-test was re-run), and `plots/sisl-loop.png` for a
/// SISL run.
pub fn learning_curves(run_dir: &Path) -> anyhow::Result<()> {
    let plots = run_dir.join("plots");
    let dir = RunDir::new(run_dir);
    for (pass, suffix) in [(Pass::Run, ""), (Pass::MetaTest, "-rerun")] {
        let Ok(m) = read_labeled(&dir.metrics(pass)) else { continue };
        std::fs::create_dir_all(&plots)?;
        let header = &m.header;
        let train: Vec<Vec<f64>> = m.labelled("train").map(<[f64]>::to_vec).collect();
        if !train.is_empty() {
            let groups: &[(&str, &[&str])] = &[
                ("return", &["return"]),
                ("success rate", &["success"]),
                ("critic loss", &["critic_loss"]),
                ("KL and λ", &["kl", "alpha"]),
                ("env steps/s", &["env_steps_per_s"]),
            ];
            metrics_png(&plots.join(format!("meta-train{suffix}.png")), "meta-training (train tasks)", header, &train, groups)?;
            let online = header.iter().position(|h| h == "online_return");
            if online.is_some_and(|k| train.iter().any(|r| r.get(k).is_some_and(|v| v.is_finite()))) {
                let groups: &[(&str, &[&str])] = &[
                    ("B_on: mean return of its online trajectories", &["online_return"]),
                    ("B_on: share of its transitions that are online", &["online_fraction"]),
                    ("B_on: their mean length (steps)", &["online_length"]),
                    ("success: π_h and π_imp episodes", &["success", "return_imp"]),
                    ("share of π_imp's rows from B_on", &["imp_online_share"]),
                    ("steps per iteration", &["updates", "imp_updates", "reward_updates", "refine_steps"]),
                ];
                let title = "SISL's loop (train tasks)";
                metrics_png(&plots.join(format!("sisl-loop{suffix}.png")), title, header, &train, groups)?;
            }
        }
        let test: Vec<Vec<f64>> = m.labelled("test").map(<[f64]>::to_vec).collect();
        if !test.is_empty() {
            let groups: &[(&str, &[&str])] = &[("return", &["return"]), ("success rate", &["success"]), ("KL", &["kl"])];
            metrics_png(&plots.join(format!("meta-test{suffix}.png")), "meta-test fine-tuning (unseen tasks)", header, &test, groups)?;
        }
    }
    Ok(())
}

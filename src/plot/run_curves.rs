//! Learning-curve PNGs of a run directory: meta-training (returns, success, losses, KL coefficients) and meta-test (return and success per fine-tuning iteration).

use std::path::Path;

use sisl_config::metrics_csv::read_labeled;
use sisl_config::run_dir::{Pass, RunDir};

use crate::plot::curves::metrics_png;

/// Writes `plots/meta-train.png` and `plots/meta-test.png` from `metrics.csv` (and the same
/// from `metrics-meta-test.csv` when a meta-test was re-run).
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
        }
        let test: Vec<Vec<f64>> = m.labelled("test").map(<[f64]>::to_vec).collect();
        if !test.is_empty() {
            let groups: &[(&str, &[&str])] = &[("return", &["return"]), ("success rate", &["success"]), ("KL", &["kl"])];
            metrics_png(&plots.join(format!("meta-test{suffix}.png")), "meta-test fine-tuning (unseen tasks)", header, &test, groups)?;
        }
    }
    Ok(())
}

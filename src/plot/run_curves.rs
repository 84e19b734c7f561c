//! Learning-curve PNGs of a run directory: meta-training (returns, success, losses, KL coefficients) and meta-test (return and success per fine-tuning iteration).

use std::path::Path;

use sisl_config::run_dir::{Pass, RunDir};

use crate::plot::curves::metrics_png;

/// Splits `metrics.csv` (first column the phase) into the numeric rows of one phase.
fn phase_rows(text: &str, phase: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap_or_default().split(',').skip(1).map(String::from).collect();
    let rows = lines
        .filter_map(|l| l.split_once(','))
        .filter(|(p, _)| *p == phase)
        .map(|(_, rest)| rest.split(',').map(|c| c.parse::<f64>().unwrap_or(f64::NAN)).collect())
        .collect();
    (header, rows)
}

/// Writes `plots/meta-train.png` and `plots/meta-test.png` from `metrics.csv` (and the same
/// from `metrics-meta-test.csv` when a meta-test was re-run).
pub fn learning_curves(run_dir: &Path) -> anyhow::Result<()> {
    let plots = run_dir.join("plots");
    let dir = RunDir::new(run_dir);
    for (pass, suffix) in [(Pass::Run, ""), (Pass::MetaTest, "-rerun")] {
        let Ok(text) = std::fs::read_to_string(dir.metrics(pass)) else { continue };
        std::fs::create_dir_all(&plots)?;
        let (header, train) = phase_rows(&text, "train");
        if !train.is_empty() {
            let groups: &[(&str, &[&str])] = &[
                ("return", &["return"]),
                ("success rate", &["success"]),
                ("critic loss", &["critic_loss"]),
                ("KL and λ", &["kl", "alpha"]),
                ("env steps/s", &["env_steps_per_s"]),
            ];
            metrics_png(&plots.join(format!("meta-train{suffix}.png")), "meta-training (train tasks)", &header, &train, groups)?;
        }
        let (header, test) = phase_rows(&text, "test");
        if !test.is_empty() {
            let groups: &[(&str, &[&str])] = &[("return", &["return"]), ("success rate", &["success"]), ("KL", &["kl"])];
            metrics_png(&plots.join(format!("meta-test{suffix}.png")), "meta-test fine-tuning (unseen tasks)", &header, &test, groups)?;
        }
    }
    Ok(())
}

//! `sisl report`'s reward-model table (App. F.5): R̂'s held-out MSE per dataset and SISL column, the paper's Kitchen numbers beside.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::report_paper::paper_reward_mse;
use crate::stats::mean_std;
use crate::sweep::split_column;

/// Dataset → (its world, column → each run's mean held-out MSE, NaN where unmeasured).
pub type HeldoutMse = BTreeMap<String, (String, BTreeMap<String, Vec<f64>>)>;

/// Writes the table where any SISL run measured R̂'s held-out error.
pub fn write_reward_model(table: &mut String, datasets: &[&String], columns: &[String], runs: &HeldoutMse) {
    let sisl: Vec<&String> = columns.iter().filter(|a| split_column(a).0 == "sisl").collect();
    let values = |d: &String, a: &String| -> Vec<f64> {
        runs.get(d).and_then(|(_, by)| by.get(a)).into_iter().flatten().copied().filter(|v| v.is_finite()).collect()
    };
    if !datasets.iter().any(|d| sisl.iter().any(|a| !values(d, a).is_empty())) {
        return;
    }
    table.push_str("\n# Reward model (App. F.5): R̂'s MSE on new π_imp transitions before it trains on them\n\n");
    table.push_str("Per run the mean over meta-training iterations; mean ± std over runs (n).\n\n");
    let names: Vec<&str> = sisl.iter().map(|a| a.as_str()).collect();
    let _ = writeln!(table, "| dataset | {} | paper |", names.join(" | "));
    let _ = writeln!(table, "|---|{}---|", "---|".repeat(sisl.len()));
    for d in datasets {
        let cells: Vec<String> = sisl
            .iter()
            .map(|a| match values(d, a) {
                v if v.is_empty() => "—".into(),
                v => {
                    let (m, s) = mean_std(&v);
                    format!("{} ± {} ({})", small(m), small(s), v.len())
                }
            })
            .collect();
        let world = runs.get(*d).map_or("maze2d", |(w, _)| w.as_str());
        let paper = paper_reward_mse(world, d).map_or("—".into(), small);
        let _ = writeln!(table, "| {d} | {} | {paper} |", cells.join(" | "));
    }
}

/// An error of any size with three significant digits: 0.00512 as `5.12e-3`, 0.0123 as `0.0123`.
fn small(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || x.abs() >= 0.01 { format!("{x:.4}") } else { format!("{x:.2e}") }
}

#[cfg(test)]
mod tests {
    use super::small;

    #[test]
    fn small_errors_keep_three_significant_digits() {
        assert_eq!(small(0.000_123_4), "1.23e-4");
        assert_eq!(small(0.005), "5.00e-3");
        assert_eq!(small(0.0123), "0.0123");
        assert_eq!(small(0.0), "0.0000");
    }
}

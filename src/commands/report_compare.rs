//! The report's method comparison: SISL's runs against each other method's on one dataset, with an exact one-sided permutation test, so "ahead" comes with how likely the gap is under no difference.

use std::fmt::Write as _;

use crate::stats::{mean_std, permutation_p, smallest_p};

/// SISL's and another method's runs on one dataset, on one measure both have.
pub struct Pair {
    /// The measure's name: the final evaluation where every run of both has one, else the final test return.
    pub label: &'static str,
    pub ours: Vec<f64>,
    pub theirs: Vec<f64>,
}

/// Appends the comparison of `reference` (SISL) with every other method per dataset: both means,
/// their difference, the exact one-sided p of "`reference` is ahead" and the smallest p these seed
/// counts allow. `pair(dataset, other)` gives both methods' values, `None` where one has no runs.
pub fn write_comparison(
    table: &mut String,
    datasets: &[&String],
    algos: &[String],
    reference: &str,
    pair: impl Fn(&str, &str) -> Option<Pair>,
) {
    let rows: Vec<(&String, &String, Pair)> = datasets
        .iter()
        .flat_map(|dataset| algos.iter().filter(|a| *a != reference).map(move |other| (*dataset, other)))
        .filter_map(|(dataset, other)| Some((dataset, other, pair(dataset, other)?)))
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(table, "\n# {reference} against each method (exact one-sided permutation test)\n");
    table.push_str(
        "p: the share of all re-labellings of the pooled runs into two groups of these sizes whose mean difference is at least \
         the observed one — how often a gap this large arises with no difference between the methods. It cannot go below \
         the last column's 1 / C(n + m, n): 1/20 = 0.05 with 3 runs each, 1/70 ≈ 0.014 with 4, 1/252 ≈ 0.004 with 5.\n\n",
    );
    let _ = writeln!(
        table,
        "| dataset | {reference} vs | measure | {reference} | other | difference | p ({reference} ahead) | smallest possible p |"
    );
    table.push_str("|---|---|---|---|---|---|---|---|\n");
    for (dataset, other, Pair { label, ours, theirs }) in &rows {
        let (m_ours, m_theirs) = (mean_std(ours).0, mean_std(theirs).0);
        let p = permutation_p(ours, theirs).map_or("—".into(), |p| format!("{p:.3}"));
        let _ = writeln!(
            table,
            "| {dataset} | {other} | {label} | {m_ours:.3} ({}) | {m_theirs:.3} ({}) | {:+.3} | {p} | {:.3} |",
            ours.len(),
            theirs.len(),
            m_ours - m_theirs,
            smallest_p(ours.len(), theirs.len()),
        );
    }
}

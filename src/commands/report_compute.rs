//! `sisl report`'s compute table (App. D): wall and CPU seconds per phase of each run, from its own records, and each column's meta-training overhead over SiMPL's.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use sisl_config::metrics_csv::LabeledRows;
use sisl_config::run_dir::RunDir;

use crate::launch::RunInfo;
use crate::stats::mean_std;

/// One run's compute, in seconds (NaN where a record is missing, e.g. runs older than the records).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compute {
    /// Skill pre-training's wall (the cached skills' `summary.json`, shared by every run on that data).
    pub pretrain_wall: f64,
    /// Meta-training's wall: the learner's clock at its last `train` row (0 for methods without).
    pub train_wall: f64,
    /// Meta-test's wall: from there to the last `test` row.
    pub test_wall: f64,
    /// The learner process's CPU in meta-training and in meta-test (its `cpu_s` column).
    pub train_learner_cpu: f64,
    pub test_learner_cpu: f64,
    /// SISL: the skill-trainer's CPU in its refinement (its `cpu_s` in `skills-online.csv` at the last
    /// iteration; since its last start in a resumed run); NaN for other methods.
    pub refine_cpu: f64,
    /// Every role process's CPU (learner, actors, skill-trainer) over the run and its resumes
    /// (`resources.csv`).
    pub roles_cpu: f64,
}

/// Reads a run's compute from its metrics, `resources.csv` and the skills it used (`run.json`).
pub fn read_compute(dir: &Path, metrics: &LabeledRows) -> Compute {
    let last = |label: &str, column: &str| metrics.series(label, column).last().copied();
    let (train_wall, train_cpu) = (last("train", "wall_s").unwrap_or(0.0), last("train", "cpu_s").unwrap_or(0.0));
    let test = |column: &str, at_train: f64| last("test", column).map_or(f64::NAN, |v| v - at_train);
    let roles_cpu = std::fs::read_to_string(RunDir::new(dir).resources()).ok().map_or(f64::NAN, |t| {
        t.lines().skip(1).filter(|l| !l.starts_with("meta-test,")).filter_map(|l| l.rsplit(',').next()?.parse::<f64>().ok()).sum()
    });
    let refine_cpu = sisl_config::metrics_csv::read(&RunDir::new(dir).skills_online())
        .ok()
        .and_then(|(header, rows)| Some(rows.last()?[header.iter().position(|h| h == "cpu_s")?]))
        .unwrap_or(f64::NAN);
    let pretrain_wall = RunInfo::read(&RunDir::new(dir))
        .ok()
        .and_then(|info| std::fs::read(info.skills.join("summary.json")).ok())
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|s| s["wall_seconds"].as_f64())
        .unwrap_or(f64::NAN);
    Compute {
        pretrain_wall,
        train_wall,
        test_wall: test("wall_s", train_wall),
        train_learner_cpu: train_cpu,
        test_learner_cpu: test("cpu_s", train_cpu),
        refine_cpu,
        roles_cpu,
    }
}

/// The compute table: per dataset and column the mean over runs of each phase, and the meta-training
/// wall's difference to SiMPL's on the same dataset (the paper: SISL +16.1 % on Kitchen's expert data).
pub fn write_compute(
    table: &mut String,
    datasets: &[&String],
    columns: &[String],
    runs: &BTreeMap<String, BTreeMap<String, Vec<Compute>>>,
) {
    table.push_str("\n# Compute (App. D): seconds per phase, mean over runs\n\n");
    table.push_str(
        "Wall seconds of skill pre-training (shared by every run on the same data and skill settings), meta-training and \
         meta-test; CPU seconds of the learner in meta-training and meta-test, of SISL's skill-trainer in its refinement, and of \
         every role process over the whole run \
         (learner, actors, skill-trainer: SISL's refinement runs there, beside meta-training). Δ: meta-training wall against \
         SiMPL's on the same dataset (the paper: SISL +16.1 % on Kitchen, expert data).\n\n",
    );
    table.push_str(
        "| dataset | algorithm | runs | pre-training wall | meta-train wall | meta-test wall | learner CPU, meta-train | learner CPU, meta-test | skill-trainer CPU, refinement | all roles' CPU | Δ meta-train wall vs SiMPL |\n",
    );
    table.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mean = |v: &[Compute], f: fn(&Compute) -> f64| {
        let x: Vec<f64> = v.iter().map(f).filter(|x| x.is_finite()).collect();
        if x.is_empty() { f64::NAN } else { mean_std(&x).0 }
    };
    let cell = |x: f64| match x {
        x if !x.is_finite() => "—".into(),
        x if x < 100.0 => format!("{x:.1}"),
        x => format!("{x:.0}"),
    };
    for dataset in datasets {
        let Some(by_column) = runs.get(*dataset) else { continue };
        let simpl = by_column.get("simpl").map(|v| mean(v, |c| c.train_wall)).filter(|w| *w > 0.0);
        for column in columns {
            let Some(v) = by_column.get(column).filter(|v| !v.is_empty()) else { continue };
            let train = mean(v, |c| c.train_wall);
            let delta = match simpl {
                Some(s) if column != "simpl" && train > 0.0 => format!("{:+.1} %", 100.0 * (train / s - 1.0)),
                _ => "—".into(),
            };
            let _ = writeln!(
                table,
                "| {dataset} | {column} | {} | {} | {} | {} | {} | {} | {} | {} | {delta} |",
                v.len(),
                cell(mean(v, |c| c.pretrain_wall)),
                cell(train),
                cell(mean(v, |c| c.test_wall)),
                cell(mean(v, |c| c.train_learner_cpu)),
                cell(mean(v, |c| c.test_learner_cpu)),
                cell(mean(v, |c| c.refine_cpu)),
                cell(mean(v, |c| c.roles_cpu)),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn compute(train_wall: f64) -> Compute {
        Compute {
            pretrain_wall: 60.0,
            train_wall,
            test_wall: 30.0,
            train_learner_cpu: 90.0,
            test_learner_cpu: 20.0,
            refine_cpu: f64::NAN,
            roles_cpu: f64::NAN,
        }
    }

    #[test]
    fn the_table_gives_each_columns_overhead_over_simpl() {
        let mut runs = BTreeMap::new();
        let by: BTreeMap<String, Vec<Compute>> =
            [("simpl".to_string(), vec![compute(100.0), compute(120.0)]), ("sisl".to_string(), vec![compute(127.6)])].into();
        runs.insert("0.3".to_string(), by);
        let mut t = String::new();
        let d = "0.3".to_string();
        write_compute(&mut t, &[&d], &["simpl".into(), "sisl".into()], &runs);
        assert!(t.contains("| 0.3 | simpl | 2 | 60.0 | 110 | 30.0 | 90.0 | 20.0 | — | — | — |"), "{t}");
        assert!(t.contains("| 0.3 | sisl | 1 | 60.0 | 128 | 30.0 | 90.0 | 20.0 | — | — | +16.0 % |"), "{t}");
    }
}

//! The paper's baselines on the same role binaries (smoke preset): SPiRL trains a fresh π_h per test task with no meta-training.

use crate::support::{assert_nothing_left, config, metrics_rows, run, stderr};

#[test]
fn spirl_skips_meta_training_and_trains_a_high_level_policy_per_test_task() {
    let tmp = tempfile::tempdir().unwrap();
    let run_dir = tmp.path().join("run");
    let cache = tmp.path().join("cache");
    let cfg = config("maze2d-smoke.toml");
    let args = ["run", cfg.to_str().unwrap(), "--algo", "spirl", "--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(metrics_rows(&run_dir, "metrics.csv", "train").is_empty(), "SPiRL does not meta-train");
    assert!(metrics_rows(&run_dir, "metrics.csv", "context").is_empty(), "SPiRL collects no context");
    let test = metrics_rows(&run_dir, "metrics.csv", "test");
    assert_eq!(test.len(), 3, "3 fine-tuning iterations");
    for r in &test {
        assert_eq!(r[1], 3.0, "one episode per test task");
        assert!(r[..18].iter().all(|v| v.is_finite()) && r[11] >= 1.0, "π_h updated every iteration: {r:?}");
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["iterations"], 0);
    let returns = std::fs::read_to_string(run_dir.join("returns.csv")).unwrap();
    // 3 iterations × 3 test tasks, and nothing else.
    assert_eq!(returns.lines().skip(1).filter(|l| l.starts_with("test,")).count(), 9, "{returns}");
    assert!(returns.lines().skip(1).all(|l| l.starts_with("test,")), "{returns}");
    assert_nothing_left(&run_dir);
    // `sisl meta-test` reruns it without a meta-training checkpoint.
    let out = run(&["meta-test", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(metrics_rows(&run_dir, "metrics-meta-test.csv", "test").len(), 3);
}

//! The paper's baselines on the same role binaries (smoke preset): SPiRL trains a fresh π_h per test task with no meta-training; SAC, SAC+RND and SAC+HER (given the goal) train a flat policy per test task with no skills and no offline data.

use crate::support::{MetricsRow, assert_final_eval, assert_nothing_left, config, metrics_rows, prepare_smoke, run, stderr};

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
        assert_eq!(r["episodes"], 3.0, "one episode per test task");
        // β is the task encoder's, and SPiRL has none.
        assert!(r["beta"].is_nan(), "no task encoder, no β: {r:?}");
        let finite = r.header_through("wall_s").filter(|(name, _)| *name != "beta").all(|(_, v)| v.is_finite());
        assert!(finite && r["updates"] >= 1.0, "π_h updated every iteration: {r:?}");
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["iterations"], 0);
    let returns = std::fs::read_to_string(run_dir.join("returns.csv")).unwrap();
    // 3 iterations × 3 test tasks, each followed by its mean-skill episode per task, the final
    // evaluation's 2 episodes per task sampled and at the mean, and nothing else.
    let phase = |p: &str| returns.lines().skip(1).filter(|l| l.starts_with(p)).count();
    assert_eq!([phase("test,"), phase("test_mean,"), phase("eval,3,"), phase("eval_mean,3,")], [9, 9, 6, 6], "{returns}");
    assert_eq!(returns.lines().skip(1).count(), 30, "{returns}");
    assert_final_eval(&run_dir, "metrics.csv", "summary.json");
    assert_nothing_left(&run_dir);
    // `sisl meta-test` reruns it without a meta-training checkpoint.
    let out = run(&["meta-test", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(metrics_rows(&run_dir, "metrics-meta-test.csv", "test").len(), 3);
}

/// Runs `algo` on the smoke preset into `tmp`/run with an empty cache, which it must leave empty
/// (no offline data, no skills); returns the run directory.
fn run_without_data(algo: &str, tmp: &std::path::Path) -> std::path::PathBuf {
    let run_dir = tmp.join("run");
    let cache = tmp.join("cache");
    let cfg = config("maze2d-smoke.toml");
    let args = ["run", cfg.to_str().unwrap(), "--algo", algo, "--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!cache.exists(), "{algo} needs no offline data and no skills");
    run_dir
}

/// Runs SAC or SAC+RND; returns the run directory's test rows.
fn flat_baseline(algo: &str, tmp: &std::path::Path) -> Vec<MetricsRow> {
    let run_dir = run_without_data(algo, tmp);
    let log = std::fs::read_to_string(run_dir.join("run.log")).unwrap_or_default();
    assert!(!log.contains("[skill-trainer]"), "no skill-trainer runs for {algo}: {log}");
    assert!(metrics_rows(&run_dir, "metrics.csv", "train").is_empty(), "{algo} does not meta-train");
    let returns = std::fs::read_to_string(run_dir.join("returns.csv")).unwrap();
    let episodes: Vec<&str> = returns.lines().skip(1).collect();
    // 3 iterations × 3 test tasks, each followed by one episode per task at the policy's mean,
    // then 2 evaluation episodes per task sampled and 2 at the mean, nothing else.
    assert_eq!(episodes.len(), 9 + 9 + 6 + 6, "{returns}");
    assert!(episodes.iter().all(|l| l.ends_with(",imp")), "flat-policy episodes only: {returns}");
    let phases: Vec<&str> = episodes.iter().map(|l| l.split(',').next().unwrap()).collect();
    let want: Vec<&str> = ["test", "test_mean"].repeat(3).iter().flat_map(|p| [*p; 3]).chain(["eval"; 6]).chain(["eval_mean"; 6]).collect();
    assert_eq!(phases, want, "{returns}");
    assert_final_eval(&run_dir, "metrics.csv", "summary.json");
    assert_nothing_left(&run_dir);
    let rows = metrics_rows(&run_dir, "metrics.csv", "test");
    assert_eq!(rows.len(), 3, "3 fine-tuning iterations");
    for r in &rows {
        assert_eq!(r["episodes"], 3.0, "one episode per test task: {r:?}");
        assert!(r["return"].is_finite() && r["critic_loss"].is_finite() && r["q_mean"].is_finite(), "return, critic loss and Q: {r:?}");
        // Episodes of at most 200 steps, 0.5 updates per 10 steps: 1 to 10 updates per task and iteration.
        assert!((3.0..=30.0).contains(&r["updates"]), "updates: {r:?}");
        assert_eq!(r["updates"], r["imp_updates"], "imp_updates equals updates: {r:?}");
    }
    rows
}

#[test]
fn sac_trains_a_flat_policy_per_test_task_without_skills_or_data() {
    let tmp = tempfile::tempdir().unwrap();
    let rows = flat_baseline("sac", tmp.path());
    // No RND: its loss and the intrinsic reward stay zero.
    assert!(rows.iter().all(|r| r["rnd_loss"] == 0.0 && r["intrinsic_reward"] == 0.0), "{rows:?}");
}

#[test]
fn sac_rnd_adds_the_exploration_bonus() {
    let tmp = tempfile::tempdir().unwrap();
    let rows = flat_baseline("sac-rnd", tmp.path());
    assert!(rows.iter().all(|r| r["rnd_loss"] > 0.0 && r["intrinsic_reward"] > 0.0), "RND trains and pays a bonus: {rows:?}");
    // `sisl meta-test` reruns it from scratch.
    let run_dir = tmp.path().join("run");
    let out = run(&["meta-test", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(metrics_rows(&run_dir, "metrics-meta-test.csv", "test").len(), 3);
}

#[test]
fn sac_her_trains_a_goal_conditioned_policy_per_test_task_and_refuses_the_kitchen() {
    let tmp = tempfile::tempdir().unwrap();
    let rows = flat_baseline("sac-her", tmp.path());
    assert!(rows.iter().all(|r| r["rnd_loss"] == 0.0), "no RND: {rows:?}");
    // The kitchen has no goal position to give or relabel: one line, exit 2, nothing written.
    let out_dir = tmp.path().join("kitchen");
    let cfg = config("kitchen-smoke.toml");
    let out = run(&["run", cfg.to_str().unwrap(), "--algo", "sac-her", "--out", out_dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("needs a goal-reaching world (maze2d, antmaze)") && stderr(&out).trim().lines().count() == 1,
        "{}",
        stderr(&out)
    );
    assert!(!out_dir.exists());
}

#[test]
fn a_prepared_sac_run_needs_no_skill_trainer_container() {
    let tmp = tempfile::tempdir().unwrap();
    let (pointer, _) = prepare_smoke(tmp.path(), "sac", &[]);
    let cache = tmp.path().join("cache");
    // docker compose starts every service: the skill-trainer's exits 0 at once.
    let out = run(&["role", "skill-trainer", pointer.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("uses no skills: no skill-trainer needed"), "{}", stderr(&out));
    assert!(!cache.exists(), "no dataset or skills were made");
}

/// Runs a PEARL variant on the smoke preset: meta-training rows, context rows and test rows.
fn pearl(algo: &str, tmp: &std::path::Path) -> (Vec<MetricsRow>, Vec<MetricsRow>) {
    let run_dir = run_without_data(algo, tmp);
    let returns = std::fs::read_to_string(run_dir.join("returns.csv")).unwrap();
    assert!(returns.lines().skip(1).all(|l| l.ends_with(",imp")), "flat-policy episodes only: {returns}");
    // 4 iterations × 4 tasks × (prior-e, posterior-e), then 3 tasks × 2 context episodes, then 3 × 3
    // test episodes and as many at the policy's mean, and 3 × 2 evaluation episodes, sampled and at the mean.
    assert_eq!(returns.lines().skip(1).count(), 32 + 6 + 9 + 9 + 6 + 6, "{returns}");
    let train = metrics_rows(&run_dir, "metrics.csv", "train");
    assert_eq!(train.len(), 4, "4 meta-training iterations");
    for r in &train {
        assert_eq!(r["episodes"], 8.0, "two episodes per sampled task: {r:?}");
        // 8 episodes × 200 steps = 160 H_s-blocks: 64 · 160 / (4 · 64) = 40 updates, as SiMPL's π_h gets.
        assert!(
            r["updates"] >= 1.0 && r["updates"] <= 40.0 && r["encoder_kl"].is_finite() && r["critic_loss"].is_finite(),
            "updates, encoder KL, critic: {r:?}"
        );
    }
    assert!(train.last().unwrap()["encoder_kl"] != train[0]["encoder_kl"], "the task encoder trains");
    assert_eq!(metrics_rows(&run_dir, "metrics.csv", "context").len(), 1);
    let test = metrics_rows(&run_dir, "metrics.csv", "test");
    assert_eq!(test.len(), 3);
    assert!(test.iter().all(|r| r["episodes"] == 3.0 && r["updates"] >= 3.0), "{test:?}");
    assert_final_eval(&run_dir, "metrics.csv", "summary.json");
    assert_nothing_left(&run_dir);
    (train, test)
}

#[test]
fn pearl_meta_trains_a_flat_policy_on_task_latents_and_fine_tunes_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (train, _) = pearl("pearl", tmp.path());
    assert!(train.iter().all(|r| r["rnd_loss"] == 0.0), "no RND: {train:?}");
    // `sisl meta-test` reruns meta-test from the checkpoint of the flat policy and the encoder.
    let run_dir = tmp.path().join("run");
    assert!(run_dir.join("checkpoints/learner/state.json").exists());
    let out = run(&["meta-test", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(metrics_rows(&run_dir, "metrics-meta-test.csv", "test").len(), 3);
}

#[test]
fn pearl_rnd_trains_its_exploration_bonus_in_meta_training_and_at_test() {
    let tmp = tempfile::tempdir().unwrap();
    let (train, test) = pearl("pearl-rnd", tmp.path());
    assert!(
        train.iter().chain(&test).all(|r| r["rnd_loss"] > 0.0 && r["intrinsic_reward"] > 0.0),
        "RND trains and pays a bonus: {train:?} {test:?}"
    );
}

//! Each SISL ablation flag changes what it names, on the smoke preset (`no_imp` is checked beside the full SISL run in run.rs).

use std::path::Path;

use crate::support::{MetricsRow, csv_rows, metrics_rows, sisl_smoke_ablated as ablated};

/// The skill-trainer's refinement rows: β, Ḡ_on, Ḡ_off and the windows taken from B_on per iteration.
fn refinement(run_dir: &Path) -> Vec<MetricsRow> {
    let rows = csv_rows(run_dir, "skills-online.csv");
    assert_eq!(rows.len(), 4, "one refinement row per iteration");
    rows
}

#[test]
fn each_sisl_ablation_changes_what_it_names() {
    let tmp = tempfile::tempdir().unwrap();

    // no_rnd: δ_int = 0, so RND neither trains nor pays a bonus, while π_imp still trains.
    let (dir, _) = ablated(tmp.path(), "no_rnd");
    let train = metrics_rows(&dir, "metrics.csv", "train");
    assert!(train.iter().all(|r| r["rnd_loss"] == 0.0 && r["intrinsic_reward"] == 0.0 && r["imp_updates"] >= 1.0), "{train:?}");

    // no_offline: β = 1 and no window from B_off, not even through the offline episodes B_on
    // starts from: a row either trained on online windows only or, with no online trajectory
    // yet, took no step (NaN loss, the step count unchanged).
    let (dir, _) = ablated(tmp.path(), "no_offline");
    let rows = refinement(&dir);
    assert!(rows.iter().all(|r| r["beta"] == 1.0 && r["offline_windows"] == 0.0), "{rows:?}");
    assert!(rows.iter().all(|r| r["online_windows"] > 0.0 || r["loss"].is_nan()), "{rows:?}");
    let untrained = rows.iter().take_while(|r| r["online_windows"] == 0.0).collect::<Vec<_>>();
    assert!(untrained.iter().all(|r| r["step"] == 0.0), "steps before any online window: {rows:?}");

    // no_online: β = 0, no window from B_on.
    let (dir, _) = ablated(tmp.path(), "no_online");
    let rows = refinement(&dir);
    assert!(rows.iter().all(|r| r["beta"] == 0.0 && r["online_windows"] == 0.0), "{rows:?}");

    // uniform_offline: no relabelling, so Ḡ_off stays at the offline episodes' starting priority 1
    // (the full run in run.rs checks that relabelling moves it).
    let (dir, _) = ablated(tmp.path(), "uniform_offline");
    let rows = refinement(&dir);
    assert!(rows.iter().all(|r| r["offline_return"] == 1.0), "{rows:?}");
    // Neither it nor no_offline trains R̂ (the paper's compute table: they "do not perform reward
    // model training"); the full SISL run does (learner/tests/clock.rs).
    for ablation in ["uniform_offline", "no_offline"] {
        let train = metrics_rows(&tmp.path().join(ablation), "metrics.csv", "train");
        assert!(train.iter().all(|r| r["reward_updates"] == 0.0), "{ablation}: {train:?}");
    }

    // no_reinit: the refresh after iteration 2 swaps the skills and keeps π_h.
    let (dir, log) = ablated(tmp.path(), "no_reinit");
    assert!(log.contains("learner: skills v2 after iteration 2; π_h, Q_h, λ and their buffers kept (no_reinit)"), "{log}");
    assert!(!log.contains("re-initialised"), "{log}");
    let train = metrics_rows(&dir, "metrics.csv", "train");
    assert_eq!(train.iter().map(|r| r["skill_version"]).collect::<Vec<_>>(), vec![1.0, 1.0, 2.0, 2.0], "skill versions");
}

//! `sisl dataset`: files that round-trip through the project's reader, reproducible bytes, presets, and no file left by a killed run.

use std::time::Duration;

use sisl_envs::dataset::OfflineDataset;

use crate::support::{config, entries, run, sisl, stderr};

fn generate(out: &std::path::Path, extra: &[&str]) -> OfflineDataset {
    let cfg = config("maze2d.toml");
    let mut args = vec!["dataset", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "sisl dataset failed: {}", stderr(&o));
    OfflineDataset::read_npz(out).expect("the written dataset reads back")
}

#[test]
fn dataset_round_trips_with_its_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.npz");
    let ds = generate(&out, &["--noise", "0.5", "--transitions", "4001", "--seed", "3"]);
    assert_eq!(ds.len(), 4001);
    assert_eq!((ds.obs_dim, ds.act_dim), (4, 2));
    assert!(ds.actions.iter().all(|a| (-1.0..=1.0).contains(a)));
    let m = &ds.metadata;
    assert_eq!(m["world"], "maze2d");
    assert_eq!(m["noise"]["kind"], "gaussian");
    assert_eq!(m["noise"]["sigma"], 0.5);
    assert_eq!(m["seed"], 3);
    assert_eq!(m["transitions"], 4001);
    assert_eq!(m["episodes"].as_u64().unwrap() as usize, ds.episodes().len());
    assert_eq!(m["sisl_version"], env!("CARGO_PKG_VERSION"));
    assert!(m["oracle"]["success_rate"].as_f64().unwrap() > 0.5);
    // The budget is split evenly: 4001 = 40·100 + 1, so each pair's rows end an episode.
    let ends: Vec<usize> = ds.episodes().iter().map(|r| r.end).collect();
    assert!(ends.contains(&101) && ends.contains(&201), "pair 0 holds 101 rows, pair 1 the next 100");
    assert!(ds.terminals.iter().any(|&t| t), "some episodes reach the goal");
    assert_eq!(entries(dir.path()), vec!["d.npz"], "no temporary file is left");
}

#[test]
fn same_seed_gives_same_bytes_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, c) = (dir.path().join("a.npz"), dir.path().join("b.npz"), dir.path().join("c.npz"));
    generate(&a, &["--preset", "1.5", "--transitions", "6000", "--threads", "1"]);
    generate(&b, &["--preset", "1.5", "--transitions", "6000", "--threads", "3"]);
    generate(&c, &["--preset", "1.5", "--transitions", "6000", "--seed", "1"]);
    let bytes = |p: &std::path::Path| std::fs::read(p).unwrap();
    assert_eq!(bytes(&a), bytes(&b));
    assert_ne!(bytes(&a), bytes(&c));
}

#[test]
fn presets_set_noise_and_flags_override_them() {
    let dir = tempfile::tempdir().unwrap();
    let expert = generate(&dir.path().join("e.npz"), &["--preset", "expert", "--transitions", "800"]);
    assert_eq!(expert.metadata["noise"]["sigma"], 0.1);
    let over = generate(&dir.path().join("o.npz"), &["--preset", "expert", "--noise", "1.0", "--transitions", "800"]);
    assert_eq!(over.metadata["noise"]["sigma"], 1.0);
    let inject = generate(&dir.path().join("i.npz"), &["--preset", "inject-0.5", "--transitions", "800"]);
    assert_eq!(inject.metadata["noise"]["kind"], "inject");
    assert_eq!(inject.metadata["noise"]["probability"], 0.5);
}

#[test]
fn full_random_injection_is_uniform_noise() {
    let dir = tempfile::tempdir().unwrap();
    let ds = generate(&dir.path().join("r.npz"), &["--inject", "1.0", "--transitions", "20000"]);
    let mean = ds.actions.iter().map(|&a| a as f64).sum::<f64>() / ds.actions.len() as f64;
    let var = ds.actions.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>() / ds.actions.len() as f64;
    assert!(mean.abs() < 0.02, "mean {mean}");
    assert!((var - 1.0 / 3.0).abs() < 0.02, "variance {var} of U(-1, 1) should be 1/3");
}

#[test]
fn an_expert_prefix_is_data_of_lower_quality_than_its_expert() {
    let dir = tempfile::tempdir().unwrap();
    // 5,000 rows per pair, so most episodes that turn random (up to 2,000 steps) still end inside the budget.
    let expert = generate(&dir.path().join("e.npz"), &["--noise", "0.1", "--transitions", "200000"]);
    let prefix = generate(&dir.path().join("p.npz"), &["--expert-prefix", "0.1", "--transitions", "200000"]);
    assert_eq!(prefix.metadata["noise"], serde_json::json!({"kind": "expert_prefix", "sigma": 0.1}));
    let (e, p) = (&expert.metadata["oracle"], &prefix.metadata["oracle"]);
    let rate = |o: &serde_json::Value, k: &str| o[k].as_f64().unwrap();
    // Maze2D pays 1 at the goal: the mean return is the success rate. An expert handing over to random
    // actions at a step uniform in 0..=2000 reaches the goal (~300 steps) mostly when the hand-over comes
    // after it: ~85 % of the episodes.
    assert!((rate(e, "mean_return") - rate(e, "success_rate")).abs() < 1e-9, "{e}");
    assert!(rate(e, "success_rate") > 0.95, "{e}");
    assert!(rate(p, "success_rate") > 0.5 && rate(p, "success_rate") < rate(e, "success_rate") - 0.05, "{p} vs {e}");
    assert!(rate(p, "mean_episode_length") > rate(e, "mean_episode_length") + 50.0, "{p} vs {e}");
    // Random actions jump from step to step (E|u − u'| = 2/3 for U(−1, 1)); the noisy expert's barely move.
    let jump = |d: &OfflineDataset| {
        let (mut sum, mut n) = (0.0, 0);
        for ep in d.episodes() {
            for t in ep.start + 1..ep.end {
                sum += (0..2).map(|k| (d.actions[t * 2 + k] - d.actions[(t - 1) * 2 + k]).abs() as f64).sum::<f64>() / 2.0;
                n += 1;
            }
        }
        sum / n as f64
    };
    assert!(jump(&prefix) > jump(&expert) + 0.1, "{} vs {}", jump(&prefix), jump(&expert));
}

#[test]
fn a_killed_run_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("big.npz");
    let cfg = config("maze2d.toml");
    let mut child = sisl()
        .args(["dataset", cfg.to_str().unwrap(), "--noise", "0.5", "--transitions", "50000000", "--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    assert!(child.try_wait().unwrap().is_none(), "50M transitions take longer than 0.7 s");
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(entries(dir.path()).is_empty(), "left behind: {:?}", entries(dir.path()));
}

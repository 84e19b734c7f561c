//! The wire is untrusted: a rogue publisher on a running SISL run's trajectory service (another run's episodes, NaNs, impossible lengths and flags, a forged episode under an id the learner is waiting for, unknown ids) is counted and dropped by the learner and the skill-trainer, and a SISL run ends with the same returns and online buffers as an undisturbed one.

use std::path::Path;
use std::process::Stdio;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use sisl_config::role::RoleSetup;
use sisl_protocol::{MAX_ACTORS, TrajectoryHeader, TrajectoryPublisher};

use crate::support::{config, run_id, sisl, stderr};

/// Publishes bad trajectories on the run's trajectory service until `stop`; returns how many.
fn rogue(run_dir: &Path, stop: Arc<AtomicBool>) -> u64 {
    let setup = RoleSetup::load(&run_dir.join("config.toml"), &run_id(run_dir)).unwrap();
    let (dims, hash) = (setup.dims, setup.names.run().hash());
    let mut publisher = TrajectoryPublisher::new(&setup.names.trajectories(), dims, MAX_ACTORS, 4).unwrap();
    let mut sent = 0u64;
    while !stop.load(Ordering::SeqCst) {
        for (k, case) in ["other run", "nan", "empty", "too long", "flags", "forged task", "unknown id"].iter().enumerate() {
            let mut w = publisher.begin().unwrap();
            let len = 20;
            for t in 0..len {
                w.row(t).fill(if *case == "nan" { f32::NAN } else { 0.1 });
            }
            let mut h = TrajectoryHeader { run: hash, episode: 1 + (sent % 64), len: len as u32, ret: 0.0, ..Default::default() };
            match *case {
                "other run" => h.run = hash ^ 1,
                "empty" => h.len = 0,
                "too long" => h.len = dims.max_steps as u32 + 1,
                "flags" => h.terminated = 7,
                // A valid-looking episode under an id the learner may be waiting for, for a task that does not exist.
                "forged task" => h.task = 9_999,
                "unknown id" => h.episode = u64::MAX - k as u64,
                _ => {}
            }
            publisher.send(w, h).unwrap();
            sent += 1;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    sent
}

/// Runs the smoke preset with `algo` for 10 iterations into `dir`, under attack when `attack`.
fn smoke_run(algo: &str, dir: &Path, cache: &Path, attack: bool) {
    let cfg = config("maze2d-smoke.toml");
    let args = ["run", cfg.to_str().unwrap(), "--algo", algo, "--set", "run.iterations=10", "--out", dir.to_str().unwrap()];
    let child = sisl().args(args).args(["--cache", cache.to_str().unwrap()]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let sender = attack.then(|| {
        let started = Instant::now();
        while !dir.join("metrics.csv").exists() {
            assert!(started.elapsed() < Duration::from_secs(120), "the run did not start");
            std::thread::sleep(Duration::from_millis(10));
        }
        let (dir, stop) = (dir.to_path_buf(), stop.clone());
        std::thread::spawn(move || rogue(&dir, stop))
    });
    let out = child.wait_with_output().unwrap();
    stop.store(true, Ordering::SeqCst);
    assert!(out.status.success(), "{}", stderr(&out));
    if let Some(sender) = sender {
        let sent = sender.join().unwrap();
        assert!(sent > 100, "only {sent} rogue trajectories");
        let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
        assert!(summary["rejected_trajectories"].as_u64().unwrap() > 0, "{summary}");
    }
}

#[test]
fn garbage_on_the_trajectory_service_does_not_disturb_a_run() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    // SISL runs are reproducible (the skill-trainer's online buffers and R̂ change only at
    // iteration boundaries): the attacked run has the undisturbed one's returns.
    let (reference, attacked) = (tmp.path().join("reference"), tmp.path().join("attacked"));
    smoke_run("sisl", &reference, &cache, false);
    smoke_run("sisl", &attacked, &cache, true);
    let returns = |d: &Path| std::fs::read_to_string(d.join("returns.csv")).unwrap();
    assert_eq!(returns(&attacked), returns(&reference), "the rogue publisher changed the run");
    // The learner and the skill-trainer took the same episodes into B_on, those of the undisturbed run.
    let ids = |d: &Path, f: &str| -> Vec<Vec<u64>> { serde_json::from_slice(&std::fs::read(d.join(f)).unwrap()).unwrap() };
    assert!(ids(&attacked, "online-learner.json").iter().map(Vec::len).sum::<usize>() > 0);
    assert_eq!(ids(&attacked, "online-learner.json"), ids(&attacked, "online-skill-trainer.json"), "the two copies of B_on differ");
    assert_eq!(ids(&attacked, "online-skill-trainer.json"), ids(&reference, "online-skill-trainer.json"));
}

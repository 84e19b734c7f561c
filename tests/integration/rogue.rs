//! The wire is untrusted: a rogue publisher on a running run's trajectory service (another run's episodes, NaNs, impossible lengths and flags, a forged episode under an id the learner is waiting for, unknown ids) is counted and dropped, and the run ends with the same returns as an undisturbed one.

use std::path::Path;
use std::process::Stdio;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use sisl_config::role::RoleSetup;
use sisl_protocol::{MAX_ACTORS, TrajectoryHeader, TrajectoryPublisher};

use crate::support::{config, run, run_id, sisl, stderr};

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

#[test]
fn garbage_on_the_trajectory_service_does_not_disturb_a_run() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let cfg = config("maze2d-smoke.toml");
    let args = |dir: &Path| {
        ["run", cfg.to_str().unwrap(), "--set", "run.iterations=10", "--out", dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()]
            .map(String::from)
    };
    let reference = tmp.path().join("reference");
    let o = run(&args(&reference).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));

    let attacked = tmp.path().join("attacked");
    let child = sisl().args(args(&attacked)).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let started = Instant::now();
    while !attacked.join("metrics.csv").exists() {
        assert!(started.elapsed() < Duration::from_secs(120), "the run did not start");
        std::thread::sleep(Duration::from_millis(10));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let sender = {
        let (dir, stop) = (attacked.clone(), stop.clone());
        std::thread::spawn(move || rogue(&dir, stop))
    };
    let out = child.wait_with_output().unwrap();
    stop.store(true, Ordering::SeqCst);
    let sent = sender.join().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(sent > 100, "only {sent} rogue trajectories");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(attacked.join("summary.json")).unwrap()).unwrap();
    assert!(summary["rejected_trajectories"].as_u64().unwrap() > 0, "{summary}");
    let returns = |d: &Path| std::fs::read_to_string(d.join("returns.csv")).unwrap();
    assert_eq!(returns(&attacked), returns(&reference), "the rogue publisher changed the run");
}

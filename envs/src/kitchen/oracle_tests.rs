//! The scripted oracle's tests: each subtask from the reset pose, and whole offline tasks under the experts' action noise.

use std::sync::Arc;

use super::*;
use crate::expert::Expert;
use crate::{Env, NoiseModel, TaskSet};
use sisl_core::rng::seeded;

/// The default kitchen; a measurement may set `SISL_KITCHEN_SOLVER_ITERATIONS`.
fn world() -> Arc<KitchenWorld> {
    let configs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut config = KitchenConfig::default();
    if let Ok(n) = std::env::var("SISL_KITCHEN_SOLVER_ITERATIONS") {
        config.solver_iterations = n.parse().expect("SISL_KITCHEN_SOLVER_ITERATIONS is a count");
    }
    KitchenWorld::load(&config, &configs).unwrap()
}

/// One episode of the oracle under Gaussian action noise `sigma`: the step at which each subtask was
/// credited.
pub(super) fn episode(w: &Arc<KitchenWorld>, set: TaskSet, task: usize, seed: u64, sigma: f64) -> Vec<usize> {
    let mut env = Kitchen::new(w.clone());
    let mut oracle = KitchenOracle::new(w.clone());
    let mut rng = seeded(seed, 99);
    let noise = NoiseModel::gaussian(sigma).unwrap();
    env.reset(set, task, seed).unwrap();
    oracle.begin(set, task, env.observation(), &mut rng).unwrap();
    let mut credited = vec![];
    let mut a = [0.0f32; 9];
    let trace = std::env::var("SISL_KITCHEN_TRACE").is_ok();
    // Each step's true state, servo targets and next state, for bench/kitchen_replay.py to step in MuJoCo.
    let mut record = std::env::var("SISL_KITCHEN_RECORD").ok().map(|p| std::fs::File::create(p).expect("the record file can be created"));
    loop {
        let (q, v) = env.simulator_state().unwrap();
        oracle.observe_state(&q, &v);
        oracle.act(env.observation(), &mut a);
        if sigma > 0.0 {
            noise.apply(&mut a, &[-1.0; 9], &[1.0; 9], &mut rng);
        }
        let before = record.is_some().then_some((q, v));
        let s = env.step(&a);
        if let (Some(file), Some((q, v))) = (record.as_mut(), before) {
            use std::io::Write;
            let row = serde_json::json!({"t": env.elapsed_steps(), "qpos": q, "qvel": v, "ctrl": env.sim().servo_targets(), "next_qpos": env.sim().qpos()});
            writeln!(file, "{row}").expect("the record file is writable");
        }
        for _ in 0..s.reward as usize {
            credited.push(env.elapsed_steps());
        }
        if trace && env.elapsed_steps().is_multiple_of(5) {
            let q = env.sim().qpos();
            let ee = env.sim().site_position("end_effector").unwrap();
            let m = &w.model;
            let name = |g: usize| format!("{}/{}", m.bodies.get(m.geoms[g].body as usize).map_or("", |b| b.name.as_str()), m.geoms[g].name);
            let touching: Vec<String> = env.sim().contacts().into_iter().map(|(a, b)| format!("{}~{}", name(a), name(b))).collect();
            println!(
                "  t {:>3} {:?} hand {:.3?} held {:?} objects {:.2?}",
                env.elapsed_steps(),
                oracle.progress(),
                ee,
                env.sim().held(),
                &q[9..26]
            );
            println!("        touching {touching:?}");
            println!("        q {:.3?} obs {:.3?}", &env.sim().robot_qpos()[..7], &env.observation()[..7]);
            let tip = env.sim().grip_point().unwrap();
            let near: Vec<(String, f64)> = crate::kitchen::physics::GRASPABLE
                .iter()
                .map(|g| {
                    let p = env.sim().site_position(g.site).unwrap();
                    (g.site.to_string(), ((tip.x - p[0]).powi(2) + (tip.y - p[1]).powi(2) + (tip.z - p[2]).powi(2)).sqrt())
                })
                .collect();
            println!("        fingers {:.3?} tips from handles {near:.3?}", &env.sim().robot_qpos()[7..]);
        }
        if s.done() {
            break;
        }
    }
    credited
}

/// A world whose training list is one task per subtask, that subtask first.
fn each_subtask_first(w: &KitchenWorld) -> Arc<KitchenWorld> {
    let mut custom = w.clone();
    let n = custom.model.subtasks.len();
    custom.tasks.train = (0..n).map(|k| KitchenTask { subtasks: std::array::from_fn(|i| (k + i) % n) }).collect();
    Arc::new(custom)
}

/// Each subtask first, from the reset pose, three noise seeds at σ = 0.05. What the oracle does today
/// (docs/kitchen.md): every subtask every time within 120 steps.
#[test]
fn the_oracle_solves_each_subtask_from_the_reset_pose() {
    let w = each_subtask_first(&world());
    let only: Option<String> = std::env::var("SISL_KITCHEN_SUBTASK").ok();
    let mut failed = vec![];
    for k in 0..w.model.subtasks.len() {
        let name = w.model.subtasks[k].name.clone();
        if only.as_ref().is_some_and(|o| o != &name) {
            continue;
        }
        let firsts: Vec<Option<usize>> = (0..3).map(|seed| episode(&w, TaskSet::Train, k, seed, 0.05).first().copied()).collect();
        println!("{name}: first credit at {firsts:?}");
        if !firsts.iter().all(|t| t.is_some_and(|t| t <= 120)) {
            failed.push((name, firsts));
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

/// The slide door right after the hinge door, from the reset pose, three noise seeds at σ = 0.05: the open
/// door and its handle stand where the slide's push needs the arm (docs/kitchen.md: the oracle's Cartesian
/// way in). Both credited, the slide within 80 steps of the hinge door.
#[test]
fn the_oracle_opens_the_slide_door_after_the_hinge_door() {
    let w = world();
    let index = |name: &str| w.model.subtasks.iter().position(|t| t.name == name).expect("a kitchen subtask");
    let (hinge, slide) = (index("hinge cabinet"), index("slide cabinet"));
    let rest: Vec<usize> = (0..w.model.subtasks.len()).filter(|&k| k != hinge && k != slide).collect();
    let mut custom = (*w).clone();
    custom.tasks.train = vec![KitchenTask { subtasks: [hinge, slide, rest[0], rest[1]] }];
    let w = Arc::new(custom);
    let credits: Vec<Vec<usize>> = (0..3).map(|seed| episode(&w, TaskSet::Train, 0, seed, 0.05)).collect();
    println!("hinge door, then the slide: credited at {credits:?}");
    for c in &credits {
        assert!(c.len() >= 2 && c[1] <= c[0] + 80, "the slide after the hinge door: credited at {c:?}");
    }
}

/// Where the oracle's plans put the hand (a diagnostic: `--ignored --nocapture`).
#[test]
#[ignore = "a diagnostic print"]
fn print_the_planned_starts() {
    let w = world();
    let oracle = KitchenOracle::new(w.clone());
    for (k, t) in w.model.subtasks.iter().enumerate() {
        let q = oracle.planned_start(k);
        let arm = ArmKinematics::new(&w.model);
        let at = arm.end_effector(&q).translation;
        println!("{}: q {:.3?} hand {:.3?}", t.name, q, [at.x, at.y, at.z]);
        println!("   at the handle {:.3?}", oracle.planned_grasp(k));
    }
}

/// The oracle on every offline task (`SISL_KITCHEN_SEEDS` noise seeds each, σ = `SISL_KITCHEN_SIGMA`, 0.05): how many of
/// the four subtasks each episode completes within 280 steps, and each subtask's rate where it was
/// attempted (a measurement: `--ignored --nocapture`).
#[test]
#[ignore = "a measurement, ~1 min per seed"]
fn measure_the_oracle_on_the_offline_tasks() {
    let w = world();
    let seeds: u64 = std::env::var("SISL_KITCHEN_SEEDS").map_or(2, |s| s.parse().unwrap());
    let sigma: f64 = std::env::var("SISL_KITCHEN_SIGMA").map_or(0.05, |s| s.parse().unwrap());
    let n = w.model.subtasks.len();
    let (mut tried, mut solved) = (vec![0usize; n], vec![0usize; n]);
    let mut full = 0;
    let mut returns = vec![];
    let only: Option<usize> = std::env::var("SISL_KITCHEN_TASK").ok().map(|s| s.parse().unwrap());
    // The episodes over every core (each is deterministic in its task and seed), reported in order.
    let jobs: Vec<(usize, u64)> =
        (0..w.tasks.offline.len()).filter(|t| only.is_none_or(|o| o == *t)).flat_map(|t| (0..seeds).map(move |s| (t, s))).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut results: Vec<(usize, u64, Vec<usize>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = vec![];
                    while let Some(&(task, seed)) = jobs.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed)) {
                        mine.push((task, seed, episode(&w, TaskSet::Offline, task, seed, sigma)));
                    }
                    mine
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("an episode panicked")).collect()
    });
    results.sort_by_key(|r| (r.0, r.1));
    for (task, seed, credited) in results {
        let t = w.tasks.offline[task];
        // Subtask i was attempted when the ones before it were done.
        for (i, &k) in t.subtasks.iter().enumerate() {
            if i <= credited.len() {
                tried[k] += 1;
                solved[k] += usize::from(i < credited.len());
            }
        }
        full += usize::from(credited.len() == 4);
        returns.push(credited.len());
        println!("task {task:>2} seed {seed}: {} of 4 at {credited:?}", credited.len());
    }
    let episodes = returns.len();
    println!(
        "σ = {sigma}: all four within 280 steps: {full} of {episodes}; mean return {:.2}",
        returns.iter().sum::<usize>() as f64 / episodes as f64
    );
    for k in 0..n {
        println!("  {:<14} {:>3} of {:>3} attempted", w.model.subtasks[k].name, solved[k], tried[k]);
    }
}

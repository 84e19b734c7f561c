use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::*;
use sisl_core::rng::seeded;

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

fn world() -> Arc<AntMazeWorld> {
    AntMazeWorld::load(&AntMazeConfig::default(), &configs()).unwrap()
}

#[test]
fn the_model_is_the_compiled_d4rl_ant() {
    let w = world();
    assert_eq!(w.model.bodies.len(), 13);
    let mass: f64 = w.model.bodies.iter().map(|b| b.mass).sum();
    assert!((mass - 0.9114).abs() < 1e-3, "{mass}");
    // The XML writes degrees; the compiled ranges are radians.
    assert!((w.model.joints[1].range[1] - 30f64.to_radians()).abs() < 1e-12);
    // Actuator 0 drives hip_4 (qpos 13), actuator 2 hip_1 (qpos 7).
    assert_eq!(w.drives, [13, 14, 7, 8, 9, 10, 11, 12]);
    let angles: Vec<f64> = w.legs.iter().map(|l| l.angle.to_degrees().rem_euclid(360.0).round()).collect();
    assert_eq!(angles, vec![45.0, 135.0, 225.0, 315.0]);
    assert_eq!(w.legs.map(|l| l.ankle_sign), [1.0, -1.0, -1.0, 1.0]);
    assert_eq!(w.dt, 0.1);
}

#[test]
fn cells_and_walls_follow_d4rl_coordinates() {
    let w = world();
    assert_eq!(w.frame.centre([1, 1]), [0.0, 0.0]);
    assert_eq!(w.frame.centre([5, 5]), [16.0, 16.0]);
    assert_eq!(w.frame.centre([2, 3]), [8.0, 4.0]);
    assert_eq!(w.frame.cell_of([8.0 + 1.9, 4.0 - 1.9]), [2, 3]);
    assert_eq!(w.frame.cell_of([-1.9, -1.9]), [1, 1]);
    // Every wall cell's centre is inside exactly one box; every free cell's centre in none.
    for r in 0..w.layout.rows() as i64 {
        for c in 0..w.layout.cols() as i64 {
            let p = w.frame.centre([r, c]);
            let inside =
                w.walls.iter().filter(|b| (p[0] - b.centre[0]).abs() < b.half[0] && (p[1] - b.centre[1]).abs() < b.half[1]).count();
            assert_eq!(inside, usize::from(!w.layout.is_free(r, c)), "cell ({r}, {c})");
        }
    }
    assert!(w.walls.iter().all(|b| b.centre[2] == 1.0 && b.half[2] == 1.0));
}

#[test]
fn reset_noise_and_observation_layout_match_d4rl() {
    let w = world();
    let mut env = AntMaze::new(w.clone());
    env.reset(TaskSet::Train, 0, 7).unwrap();
    let obs = env.observation().to_vec();
    assert_eq!(obs.len(), 29);
    assert!((obs[0] - 16.0).abs() <= 0.1 && (obs[1] - 16.0).abs() <= 0.1, "{obs:?}");
    assert!((obs[2] - 0.75).abs() <= 0.1);
    let qnorm: f32 = obs[3..7].iter().map(|v| v * v).sum();
    assert!((qnorm - 1.0).abs() < 1e-6);
    assert!(obs[7..15].iter().all(|q| q.abs() <= 0.1));
    // qvel ~ N(0, 0.1²): over many resets its spread is about 0.1.
    let mut sum2 = 0.0;
    let mut n = 0.0;
    for seed in 0..50 {
        let (_, qvel) = w.reset_state([5, 5], seed);
        sum2 += qvel.iter().map(|v| v * v).sum::<f64>();
        n += qvel.len() as f64;
    }
    let std = (sum2 / n).sqrt();
    assert!((std - 0.1).abs() < 0.015, "{std}");
    // The exact state round-trips through the multibody's coordinates.
    let (qpos, qvel) = w.reset_state([5, 5], 3);
    env.set_state(&qpos, &qvel);
    let (q2, v2) = env.state();
    for (a, b) in qpos.iter().zip(&q2).chain(qvel.iter().zip(&v2)) {
        assert!((a - b).abs() < 1e-9, "{qpos:?} {q2:?} {qvel:?} {v2:?}");
    }
}

#[test]
fn the_world_is_deterministic_per_task_and_seed() {
    let w = world();
    let run = |seed: u64| {
        let mut env = AntMaze::new(w.clone());
        env.reset(TaskSet::Offline, 3, seed).unwrap();
        let mut out = Vec::new();
        for k in 0..30 {
            let a: Vec<f32> = (0..8).map(|i| ((k * 8 + i) as f32 * 0.37).sin()).collect();
            env.step(&a);
            out.extend_from_slice(env.observation());
        }
        out
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn the_bodies_drawn_follow_a_state_just_set_as_they_do_a_stepped_one() {
    let w = world();
    let mut env = AntMaze::new(w.clone());
    env.reset(TaskSet::Offline, 3, 1).unwrap();
    for k in 0..20 {
        let a: Vec<f32> = (0..8).map(|i| ((k * 8 + i) as f32 * 0.37).sin()).collect();
        env.step(&a);
    }
    let (obs, stepped) = (env.observation().to_vec(), env.sim().shapes());
    // Another env, never stepped, put into that state from the observation alone.
    let mut replay = AntMaze::new(w);
    replay.reset(TaskSet::Offline, 0, 0).unwrap();
    replay.set_from_observation(&obs).unwrap();
    let set = replay.sim().shapes();
    assert_eq!(set.len(), stepped.len());
    let torso = set[0].0;
    assert!((0..3).all(|i| (torso[i] - obs[i] as f64).abs() < 1e-6), "the torso sphere at the torso: {torso:?} vs {:?}", &obs[..3]);
    for (a, b) in set.iter().zip(&stepped) {
        let d = (0..3).map(|i| (a.0[i] - b.0[i]).abs().max((a.1[i] - b.1[i]).abs())).fold(0.0, f64::max);
        assert!(d < 1e-5, "a shape {d} m from where the stepped world has it (f32 observation)");
    }
}

#[test]
fn a_positive_action_turns_its_hinge_positively() {
    let w = world();
    let mut env = AntMaze::new(w.clone());
    for m in 0..8 {
        let (qpos, qvel) = w.reset_state([5, 5], 0);
        let mut qpos = qpos;
        qpos[7..15].copy_from_slice(&[0.0, 0.87, 0.0, -0.87, 0.0, -0.87, 0.0, 0.87]);
        env.set_state(&qpos, &[0.0; NV]);
        let before = env.state().0[w.drives[m]];
        let mut a = [0.0f32; 8];
        a[m] = 0.5;
        env.step(&a);
        let after = env.state().0[w.drives[m]];
        assert!(after > before + 0.01, "actuator {m}: {before} → {after}");
        let _ = qvel;
    }
}

#[test]
fn dropped_from_qpos0_the_ant_lands_standing_near_mujocos_height() {
    let w = world();
    let mut env = AntMaze::new(w.clone());
    let mut qpos = [0.0; NQ];
    qpos.copy_from_slice(&w.model.qpos0);
    (qpos[0], qpos[1]) = (16.0, 16.0);
    env.set_state(&qpos, &[0.0; NV]);
    for _ in 0..10 {
        env.step(&[0.0; 8]);
    }
    let (q, _) = env.state();
    // MuJoCo 3.1.4 on the same model after 1 s (bench/antmaze_vs_mujoco.py): torso z 0.591, ankles
    // ±1.097 rad, thrown there by the soft limits from qpos0's 0 (outside [30°, 70°]). MuJoCo's soft
    // friction then lets the feet creep apart (z 0.52 at 5 s); rapier's Coulomb friction holds them.
    assert!((q[2] - 0.591).abs() < 0.03, "torso z {}", q[2]);
    for (k, sign) in [(8, 1.0), (10, -1.0), (12, -1.0), (14, 1.0)] {
        assert!((sign * q[k] - 1.097).abs() < 0.15, "ankle qpos {k}: {}", q[k]);
    }
}

#[test]
fn bad_settings_and_files_are_one_line_errors() {
    let dir = configs();
    let load = |c: AntMazeConfig| AntMazeWorld::load(&c, &dir).map(|_| ()).unwrap_err().to_string();
    let mut c = AntMazeConfig::default();
    c.physics.substeps = 0;
    assert!(load(c).contains("antmaze.physics.substeps"));
    let c = AntMazeConfig { start: [0, 0], ..AntMazeConfig::default() };
    assert!(load(c).contains("antmaze.start"));
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("goals.csv"), "row,col\n2,3\n").unwrap();
    let c = AntMazeConfig { train_goals: tmp.path().join("goals.csv").display().to_string(), ..AntMazeConfig::default() };
    let e = load(c);
    assert!(e.contains("goal cell (2, 3) is not a free cell"), "{e}");
    std::fs::write(tmp.path().join("model.json"), "{\"source\": 1}").unwrap();
    let c = AntMazeConfig { model: tmp.path().join("model.json").display().to_string(), ..AntMazeConfig::default() };
    let e = load(c);
    assert!(e.contains("model.json") && !e.contains('\n'), "{e}");
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// On demand: one step from MuJoCo's own states (`bench/antmaze_vs_mujoco.py --reference F`),
/// with the error of the torso position and joint angles, as the README reports them.
#[test]
#[ignore = "needs SISL_ANT_REFERENCE=F.npz written by bench/antmaze_vs_mujoco.py --reference F.npz"]
fn one_step_error_against_mujoco_transitions() {
    use crate::dataset::npz::NpzReader;
    let path = std::env::var("SISL_ANT_REFERENCE").expect("SISL_ANT_REFERENCE names the reference .npz");
    let mut npz = NpzReader::open(Path::new(&path)).unwrap();
    let (shape, obs) = npz.f32("observations").unwrap();
    let (_, act) = npz.f32("actions").unwrap();
    let (_, next) = npz.f32("next_observations").unwrap();
    let (_, contact) = npz.f32("contact").unwrap();
    let mut config = AntMazeConfig::default();
    if let Ok(text) = std::env::var("SISL_ANT_PHYSICS") {
        config.physics = toml::from_str(&text).expect("SISL_ANT_PHYSICS is a [antmaze.physics] table");
    }
    let w = AntMazeWorld::load(&config, &configs()).unwrap();
    let mut env = AntMaze::new(w.clone());
    let mut errors = [(Vec::new(), Vec::new(), Vec::new()), (Vec::new(), Vec::new(), Vec::new())];
    for k in 0..shape[0] {
        let o = &obs[k * 29..(k + 1) * 29];
        let (mut qpos, mut qvel) = ([0.0; NQ], [0.0; NV]);
        for (q, x) in qpos.iter_mut().zip(&o[..15]).chain(qvel.iter_mut().zip(&o[15..])) {
            *q = *x as f64;
        }
        env.set_state(&qpos, &qvel);
        env.step(&act[k * 8..(k + 1) * 8]);
        let (q, v) = env.state();
        let n = &next[k * 29..(k + 1) * 29];
        let e = &mut errors[usize::from(contact[k] > 0.5)];
        e.0.push((0..3).map(|i| (q[i] - n[i] as f64).powi(2)).sum::<f64>().sqrt());
        e.1.push((7..15).map(|i| (q[i] - n[i] as f64).abs()).fold(0.0, f64::max));
        e.2.push((0..14).map(|i| (v[i] - n[15 + i] as f64).abs()).fold(0.0, f64::max));
    }
    println!("{} MuJoCo transitions, {:?}", shape[0], w.config.physics);
    let mut medians = Vec::new();
    for (name, (pos, joint, vel)) in ["in the air", "touching"].iter().zip(errors.iter_mut()) {
        if pos.is_empty() {
            continue;
        }
        let (pm, p95) = (percentile(pos, 0.5), percentile(pos, 0.95));
        let (jm, j95) = (percentile(joint, 0.5), percentile(joint, 0.95));
        let (vm, v95) = (percentile(vel, 0.5), percentile(vel, 0.95));
        println!(
            "{name:>10} {:>5}: torso position |Δ| median {pm:.2e} p95 {p95:.2e} m; joint angles max|Δ| median {jm:.2e} p95 {j95:.2e} rad; qvel max|Δ| median {vm:.2e} p95 {v95:.2e}",
            pos.len()
        );
        medians.push((pm, jm));
    }
    assert!(
        medians.iter().all(|(p, j)| *p < 0.0125 && *j < 0.016),
        "one-step error grew past what the defaults give (10.9 mm, 0.014 rad touching)"
    );
}

/// On demand: prints one step from a state and action given as 29 + 8 numbers in SISL_ANT_PROBE.
#[test]
#[ignore = "a debugging probe: SISL_ANT_PROBE='29 observation values, then 8 actions'"]
fn probe_one_step() {
    let v: Vec<f64> = std::env::var("SISL_ANT_PROBE").unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
    let mut config = AntMazeConfig::default();
    if let Ok(text) = std::env::var("SISL_ANT_PHYSICS") {
        config.physics = toml::from_str(&text).expect("SISL_ANT_PHYSICS is a [antmaze.physics] table");
    }
    let w = AntMazeWorld::load(&config, &configs()).unwrap();
    let mut env = AntMaze::new(w.clone());
    let (mut qpos, mut qvel) = ([0.0; NQ], [0.0; NV]);
    qpos.copy_from_slice(&v[..15]);
    qvel.copy_from_slice(&v[15..29]);
    env.set_state(&qpos, &qvel);
    let a: Vec<f32> = v[29..37].iter().map(|x| *x as f32).collect();
    for _ in 0..std::env::var("SISL_ANT_PROBE_STEPS").map_or(1, |s| s.parse().unwrap()) {
        env.step(&a);
    }
    let (q, v) = env.state();
    println!("qpos {:?}\nqvel {:?}", q.map(|x| (x * 1e4).round() / 1e4), v.map(|x| (x * 1e4).round() / 1e4));
}

/// Runs the oracle once on each offline pair under N(0, σ²) action noise; (successes, mean length, flips).
fn oracle_on_pairs(w: &Arc<AntMazeWorld>, noise: f64, pairs: usize) -> (usize, f64, usize) {
    use crate::expert::Expert;
    use rand_distr::Distribution;
    let mut env = AntMaze::new(w.clone());
    let mut expert = AntMazeExpert::new(w.clone());
    let (mut wins, mut steps, mut flips) = (0, 0, 0);
    let normal = rand_distr::Normal::new(0.0, noise.max(1e-12)).unwrap();
    for pair in 0..pairs.min(w.tasks.offline.len()) {
        let mut rng = seeded(pair as u64, 9);
        env.reset(TaskSet::Offline, pair, pair as u64).unwrap();
        expert.begin(TaskSet::Offline, pair, env.observation(), &mut rng).unwrap();
        let mut a = [0f32; 8];
        loop {
            expert.act(env.observation(), &mut a);
            for x in a.iter_mut() {
                *x = (*x as f64 + if noise > 0.0 { normal.sample(&mut rng) } else { 0.0 }).clamp(-1.0, 1.0) as f32;
            }
            let s = env.step(&a);
            if s.done() {
                wins += usize::from(s.terminated);
                steps += env.elapsed_steps();
                flips += usize::from(!s.terminated && env.observation()[2] < 0.35);
                break;
            }
        }
    }
    (wins, steps as f64 / pairs as f64, flips)
}

/// On demand: the oracle's success on the 50 offline pairs, with gait overrides in SISL_ANT_GAIT.
#[test]
#[ignore = "slow (50 episodes of up to 1000 steps): the oracle's success per σ, for tuning"]
fn oracle_success_on_the_offline_pairs() {
    let mut config = AntMazeConfig::default();
    if let Ok(text) = std::env::var("SISL_ANT_GAIT") {
        config.oracle = toml::from_str(&text).expect("SISL_ANT_GAIT is a [antmaze.oracle] table");
    }
    let w = AntMazeWorld::load(&config, &configs()).unwrap();
    let pairs = std::env::var("SISL_ANT_PAIRS").map_or(50, |s| s.parse().unwrap());
    for noise in std::env::var("SISL_ANT_NOISE").unwrap_or("0.1".into()).split(',').map(|s| s.parse::<f64>().unwrap()) {
        let (wins, mean, flips) = oracle_on_pairs(&w, noise, pairs);
        println!("σ {noise}: {wins}/{pairs} pairs, mean length {mean:.0}, flipped {flips}; {:?}", w.config.oracle);
    }
}

#[test]
fn the_gait_oracle_reaches_the_nearest_offline_goal_without_noise() {
    let w = world();
    let nearest = (0..w.tasks.offline.len())
        .min_by_key(|&i| crate::grid::plan_path(&w.layout, w.tasks.offline[i].start, w.tasks.offline[i].goal, 0.99).unwrap().len())
        .unwrap();
    let mut env = AntMaze::new(w.clone());
    let mut expert = AntMazeExpert::new(w.clone());
    use crate::expert::Expert;
    env.reset(TaskSet::Offline, nearest, 1).unwrap();
    expert.begin(TaskSet::Offline, nearest, env.observation(), &mut seeded(1, 0)).unwrap();
    let mut a = [0f32; 8];
    let reached = (0..1000).any(|_| {
        expert.act(env.observation(), &mut a);
        env.step(&a).terminated
    });
    let o = env.observation();
    assert!(reached, "pair {nearest}: ended at ({}, {}), z {}", o[0], o[1], o[2]);
}

#[test]
fn the_gait_oracle_solves_most_offline_pairs_at_the_expert_noise() {
    // σ = 0.1 on all 50 pairs, one episode each; 50/50 when the defaults were chosen (docs/antmaze.md),
    // the issue asks for 85 %.
    let (wins, mean, _) = oracle_on_pairs(&world(), 0.1, 50);
    assert!(wins >= 43, "{wins}/50 (mean length {mean:.0})");
}

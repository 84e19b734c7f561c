//! Tests of the Maze2D world against MuJoCo's update rule, the walls, the task semantics and the oracle.

use std::path::Path;
use std::sync::Arc;

use rand::RngExt;

use super::physics::free_space_step;
use super::*;
use crate::NoiseModel;
use sisl_core::rng::seeded;

fn world() -> Arc<Maze2dWorld> {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    Maze2dWorld::load(&Maze2dConfig::default(), &configs).expect("configs/maze2d loads")
}

/// Signed distance from a point to the nearest wall box (negative inside a wall).
fn wall_distance(world: &Maze2dWorld, p: [f64; 2]) -> f64 {
    let off = world.config.coordinate_offset;
    world
        .walls
        .iter()
        .map(|b| {
            let (cx, cy) = (b.row as f64 + (b.rows as f64 - 1.0) / 2.0 - off, b.col as f64 + (b.cols as f64 - 1.0) / 2.0 - off);
            let (hx, hy) = (b.rows as f64 / 2.0, b.cols as f64 / 2.0);
            let (dx, dy) = ((p[0] - cx).abs() - hx, (p[1] - cy).abs() - hy);
            let outside = (dx.max(0.0).powi(2) + dy.max(0.0).powi(2)).sqrt();
            outside + dx.max(dy).min(0.0)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn mass_is_the_sphere_of_density_1000() {
    let w = world();
    let env = Maze2d::new(w.clone());
    assert!((env.sim.mass() - w.config.mass()).abs() < 1e-9);
    assert!((w.config.mass() - 4.18879).abs() < 1e-5);
}

#[test]
fn free_space_steps_match_mujoco_euler_update() {
    let w = world();
    let mut env = Maze2d::new(w.clone());
    let mut rng = seeded(7, 0);
    let mut checked = 0;
    // Cell (10, 10) has free cells around it; stay well away from every wall.
    for episode in 0..50 {
        env.set_state([10.0, 10.0], [rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0)]);
        for _ in 0..20 {
            let (p, v) = (env.position(), env.velocity());
            let a = [rng.random_range(-1.2f32..1.2), rng.random_range(-1.2f32..1.2)];
            let clipped = [a[0].clamp(-1.0, 1.0) as f64, a[1].clamp(-1.0, 1.0) as f64];
            let (p_ref, v_ref) = free_space_step(&w.config, p, v, clipped);
            if wall_distance(&w, p) < 0.5 || wall_distance(&w, p_ref) < 0.5 {
                break;
            }
            env.step(&a);
            for k in 0..2 {
                assert!((env.position()[k] - p_ref[k]).abs() < 1e-9, "episode {episode}: position {:?} vs {p_ref:?}", env.position());
                assert!((env.velocity()[k] - v_ref[k]).abs() < 1e-9, "episode {episode}: velocity {:?} vs {v_ref:?}", env.velocity());
            }
            checked += 1;
        }
    }
    assert!(checked > 200, "only {checked} free steps were checked");
}

#[test]
fn a_step_that_stops_short_of_a_wall_is_free_and_the_next_one_hits_it_inelastically() {
    let w = world();
    let mut env = Maze2d::new(w.clone());
    // 0.067 from the wall face at x = 4.3 (cell (4, 5) is a wall), closing at ~4 per second.
    let (p, v, a) = ([4.4672203, 5.163107], [-3.9148912, 0.6148751], [-1.0f32, 0.1390961]);
    assert!((wall_distance(&w, p) - 0.1672).abs() < 1e-3);
    env.set_state(p, v);
    env.step(&a);
    let (p_ref, v_ref) = free_space_step(&w.config, p, v, [a[0] as f64, a[1] as f64]);
    for k in 0..2 {
        assert!(
            (env.position()[k] - p_ref[k]).abs() < 1e-9 && (env.velocity()[k] - v_ref[k]).abs() < 1e-9,
            "{:?} {:?}",
            env.position(),
            env.velocity()
        );
    }
    env.step(&a);
    let gap = wall_distance(&w, env.position()) - w.config.ball_radius;
    assert!(gap.abs() < 1e-3, "the ball rests on the wall face, gap {gap}");
    assert!(env.velocity()[0].abs() < 1e-6, "the normal velocity is absorbed: {:?}", env.velocity());
    assert!(env.velocity()[1] > 0.6, "the tangential velocity stays (frictionless): {:?}", env.velocity());
}

#[test]
fn velocity_is_clipped_before_the_step() {
    let w = world();
    let mut env = Maze2d::new(w.clone());
    env.set_state([10.0, 10.0], [50.0, -50.0]);
    env.step(&[0.0, 0.0]);
    let (_, v_ref) = free_space_step(&w.config, [10.0, 10.0], [5.0, -5.0], [0.0, 0.0]);
    assert!((env.velocity()[0] - v_ref[0]).abs() < 1e-9 && (env.velocity()[1] - v_ref[1]).abs() < 1e-9);
}

#[test]
fn random_actions_never_leave_the_ball_inside_a_wall() {
    let w = world();
    let mut env = Maze2d::new(w.clone());
    let mut rng = seeded(11, 0);
    let r = w.config.ball_radius;
    let mut worst = f64::INFINITY;
    let mut episode = 0;
    env.reset(TaskSet::Train, 0, 0).unwrap();
    for _ in 0..100_000 {
        // Bang-bang actions drive the ball into walls at full speed.
        let a = [if rng.random::<bool>() { 1.0 } else { -1.0 }, rng.random_range(-1.0f32..=1.0)];
        let s = env.step(&a);
        let p = env.position();
        let d = wall_distance(&w, p);
        worst = worst.min(d);
        assert!(d > 0.0, "ball centre {p:?} is inside a wall");
        if s.done() {
            episode += 1;
            env.reset(TaskSet::Train, episode % 40, episode as u64).unwrap();
        }
    }
    eprintln!("deepest wall penetration over 1e5 bang-bang steps: {:.5}", (r - worst).max(0.0));
    assert!(worst > r - 0.001, "the ball penetrated a wall by {:.4} (radius {r})", r - worst);
}

#[test]
fn success_terminates_with_reward_one() {
    let w = world();
    let mut env = Maze2d::new(w.clone());
    env.reset(TaskSet::Train, 0, 3).unwrap();
    let goal = w.task(TaskSet::Train, 0).unwrap().goal;
    // Put the ball 1.05 from the goal, moving toward it: it arrives within a few steps.
    let g = [goal[0] as f64, goal[1] as f64];
    let start = [g[0], g[1] + 1.05];
    let clear = w.layout.is_free(goal[0], goal[1] + 1);
    let start = if clear { start } else { [g[0] + 1.05, g[1]] };
    let dir = [(g[0] - start[0]) / 1.05, (g[1] - start[1]) / 1.05];
    env.set_state(start, [dir[0] * 2.0, dir[1] * 2.0]);
    let first = env.step(&[0.0, 0.0]);
    assert_eq!((first.reward, first.terminated), (0.0, false), "1.05 - 0.02 is still outside the radius");
    let mut s = first;
    for _ in 0..10 {
        s = env.step(&[dir[0] as f32, dir[1] as f32]);
        if s.terminated {
            break;
        }
    }
    assert!(s.terminated && !s.truncated && s.reward == 1.0, "{s:?}");
}

#[test]
fn time_limit_truncates_without_reward() {
    let w = world();
    let mut env = Maze2d::new(w.clone());
    env.reset(TaskSet::Test, 1, 0).unwrap();
    for t in 1..=w.config.max_steps {
        let s = env.step(&[0.0, 0.0]);
        assert_eq!(s.reward, 0.0);
        assert!(!s.terminated);
        assert_eq!(s.truncated, t == w.config.max_steps, "step {t}");
    }
    assert_eq!(env.elapsed_steps(), w.config.max_steps);
}

#[test]
fn start_noise_stays_in_its_bounds() {
    let w = world();
    let mut env = Maze2d::new(w.clone());
    for seed in 0..200 {
        env.reset(TaskSet::Train, 5, seed).unwrap();
        let o = env.observation();
        assert!((o[0] - 10.0).abs() <= 0.1 && (o[1] - 10.0).abs() <= 0.1, "{o:?}");
        assert!(o[2].abs() < 0.6 && o[3].abs() < 0.6);
    }
}

#[test]
fn episodes_are_deterministic_per_seed_whatever_ran_before() {
    let w = world();
    let run = |env: &mut Maze2d, seed: u64| -> Vec<f32> {
        env.reset(TaskSet::Offline, 3, seed).unwrap();
        let mut rng = seeded(seed, 99);
        let mut trace = env.observation().to_vec();
        for _ in 0..500 {
            env.step(&[rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)]);
            trace.extend_from_slice(env.observation());
        }
        trace
    };
    let fresh = run(&mut Maze2d::new(w.clone()), 5);
    let mut used = Maze2d::new(w.clone());
    run(&mut used, 6);
    assert_eq!(run(&mut used, 5), fresh);
    assert_ne!(run(&mut used, 6), fresh);
}

#[test]
fn out_of_range_task_is_an_error() {
    let mut env = Maze2d::new(world());
    let err = env.reset(TaskSet::Test, 10, 0).unwrap_err().to_string();
    assert!(err.contains("test set has 10 tasks"), "{err}");
}

/// Runs the noiseless oracle on a task; returns the steps it took to reach the goal.
fn oracle_episode(w: &Arc<Maze2dWorld>, set: TaskSet, task: usize, seed: u64) -> Option<usize> {
    let mut env = Maze2d::new(w.clone());
    let mut expert = Maze2dExpert::new(w.clone());
    let mut rng = seeded(seed, task as u64);
    env.reset(set, task, seed).unwrap();
    expert.begin(set, task, env.observation(), &mut rng).unwrap();
    let noise = NoiseModel::gaussian(0.0).unwrap();
    let mut a = [0.0f32; 2];
    loop {
        expert.act(env.observation(), &mut a);
        noise.apply(&mut a, &[-1.0; 2], &[1.0; 2], &mut rng);
        let s = env.step(&a);
        if s.terminated {
            return Some(env.elapsed_steps());
        }
        if s.truncated {
            return None;
        }
    }
}

#[test]
fn oracle_solves_every_offline_pair_and_every_train_and_test_goal() {
    let w = world();
    for set in [TaskSet::Offline, TaskSet::Train, TaskSet::Test] {
        for task in 0..w.tasks.get(set).len() {
            for seed in 0..2 {
                assert!(oracle_episode(&w, set, task, seed).is_some(), "{} task {task} seed {seed} not solved", set.name());
            }
        }
    }
}

#[test]
fn unreachable_task_is_rejected_when_the_world_loads() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| std::fs::write(dir.path().join(name), text).unwrap();
    // Two pockets separated by a wall: (1, 4) cannot be reached from (1, 1).
    write("layout.txt", "#######\n#OO#OO#\n#######\n");
    write("train.csv", "row,col\n1,2\n1,4\n");
    write("test.csv", "row,col\n1,2\n");
    write("pairs.csv", "start_row,start_col,goal_row,goal_col\n1,1,1,2\n");
    let cfg = Maze2dConfig {
        layout: "layout.txt".into(),
        train_goals: "train.csv".into(),
        test_goals: "test.csv".into(),
        offline_pairs: "pairs.csv".into(),
        start: [1, 1],
        ..Maze2dConfig::default()
    };
    let err = Maze2dWorld::load(&cfg, dir.path()).unwrap_err().to_string();
    assert!(err.contains("train.csv") && err.contains("(1, 4) cannot be reached"), "{err}");
    write("train.csv", "row,col\n1,2\n");
    assert!(Maze2dWorld::load(&cfg, dir.path()).is_ok());
}

#[test]
fn the_shipped_layout_merges_into_few_wall_boxes() {
    let w = world();
    let cells = w.layout.wall_grid().iter().filter(|c| **c).count();
    eprintln!("{cells} wall cells in {} boxes", w.walls.len());
    assert!(w.walls.len() * 2 < cells);
}

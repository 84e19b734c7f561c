//! Tests of the office: the arm's reset pose, the observation index by index, determinism, the task lists' refusals, the ordered reward, the drawer and the grasp, and the expert completing tasks.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rapier3d_f64::prelude::*;
use sisl_core::rng::seeded;

use super::arm::{RESET_Q, WidowX, euler_deg};
use super::env::*;
use super::physics::OfficeSim;
use super::scene::*;
use super::tasks::{Organiser, Subtask, parse};
use super::*;
use crate::expert::Expert;
use crate::{Env, EnvError, TaskSet};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

fn world() -> Arc<OfficeWorld> {
    OfficeWorld::load(&OfficeConfig::default(), &configs()).unwrap()
}

/// Runs the expert on `task` of `set` from `seed`; the env's reward per step.
fn expert_episode(world: &Arc<OfficeWorld>, set: TaskSet, task: usize, seed: u64) -> Vec<f32> {
    let mut env = Office::new(world.clone());
    let mut expert = OfficeExpert::new(world.clone());
    env.reset(set, task, seed).unwrap();
    expert.begin(set, task, env.observation(), &mut seeded(seed, 1)).unwrap();
    let mut rewards = Vec::new();
    let mut a = [0.0f32; ACT_DIM];
    loop {
        expert.act(env.observation(), &mut a);
        let s = env.step(&a);
        rewards.push(s.reward);
        if s.done() {
            return rewards;
        }
    }
}

#[test]
fn the_arm_starts_where_roboverse_puts_it() {
    let ee = WidowX::new().end_effector(&RESET_Q);
    let p = ee.translation;
    // FK of the URDF at the reset joints (reference/worlds-proto/office/fk2.py): (0.600, −0.155, −0.173).
    assert!((p - Vector::new(0.600, -0.155, -0.173)).length() < 1e-3, "{p:?}");
    let e = euler_deg(ee.rotation);
    assert!((e[0] - 90.0).abs() < 0.2 && e[1].abs() < 0.2 && e[2].abs() < 0.2, "the gripper points down: {e:?}");
    // The fingers open along world x, pointing down.
    let f = WidowX::new().fingers(&RESET_Q);
    assert!((f.rotation * Vector::Y - Vector::X).length() < 0.01 && (f.rotation * Vector::X + Vector::Z).length() < 0.01);
}

#[test]
fn ik_reaches_a_target_in_the_workspace() {
    let arm = WidowX::new();
    let start = arm.end_effector(&RESET_Q);
    for target in [Vector::new(0.45, -0.2, -0.34), Vector::new(0.75, -0.12, -0.3), Vector::new(0.26, -0.2, -0.15)] {
        let q = arm.solve(&RESET_Q, target, start.rotation);
        let reached = arm.end_effector(&q);
        assert!((reached.translation - target).length() < 2e-3, "{target:?}: {:?}", reached.translation);
        assert!(reached.rotation.angle_between(start.rotation) < 0.02);
    }
}

#[test]
fn the_observation_layout_at_reset() {
    let w = world();
    let mut env = Office::new(w.clone());
    env.reset(TaskSet::Train, 0, 3).unwrap();
    let o = env.observation().to_vec();
    assert_eq!(o.len(), OBS_DIM);
    for i in 0..7 {
        let (x, y, z) = (o[7 * i] as f64, o[7 * i + 1] as f64, o[7 * i + 2] as f64);
        let in_area = SPAWN_AREAS.iter().any(|(lo, hi, _)| (lo[0]..=hi[0]).contains(&x) && (lo[1]..=hi[1]).contains(&y));
        assert!(in_area, "object {i} at ({x}, {y}) is in a spawn area");
        assert!((z - (DESK_TOP - object_bounds(i).0[2])).abs() < 5e-3, "object {i} rests on the desk: {z}");
        // Spawned turned π about z, quaternion (0, 0, ±1, 0); the shed settles tipped 16° off its nub.
        assert!(o[7 * i + 5].abs() > 0.98, "object {i}'s quaternion {:?}", &o[7 * i + 3..7 * i + 7]);
    }
    let handle: Vec<f32> = o[OBS_HANDLE..OBS_HANDLE + 3].to_vec();
    assert!((handle[0] - 0.22).abs() < 1e-3 && handle[1].abs() < 1e-3 && (handle[2] + 0.357).abs() < 1e-3, "{handle:?}");
    assert!((o[OBS_EE] - 0.6).abs() < 1e-3 && (o[OBS_EE + 1] + 0.155).abs() < 1e-3 && (o[OBS_EE + 2] + 0.173).abs() < 1e-3);
    let q = &o[OBS_EE + 3..OBS_EE + 7];
    assert!((q[0] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-3 && (q[3] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-3, "{q:?}");
    assert_eq!((o[OBS_FINGERS], o[OBS_FINGERS + 1], o[OBS_GRIPPER_OPEN]), (0.036, -0.036, 1.0));
    assert_eq!(o[OBS_DESK..OBS_DESK + 3], [0.42, -0.4, -0.42]);
    assert_eq!(o[OBS_DESK + 7..OBS_DESK + 10], [0.07, -0.37, -0.4]);
    for (k, v) in o.iter().enumerate() {
        assert!(w.spec.obs_low[k] <= *v && *v <= w.spec.obs_high[k], "entry {k} = {v} within its bounds");
    }
}

#[test]
fn episodes_are_deterministic_per_task_and_seed() {
    let w = world();
    let run = |seed| {
        let mut env = Office::new(w.clone());
        env.reset(TaskSet::Train, 4, seed).unwrap();
        let mut out = env.observation().to_vec();
        for t in 0..40 {
            let a: Vec<f32> = (0..ACT_DIM).map(|k| ((t * 7 + k * 3) % 11) as f32 / 5.0 - 1.0).collect();
            env.step(&a);
            out.extend_from_slice(env.observation());
        }
        out
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6), "the seed moves the objects");
}

#[test]
fn task_lists_refuse_bad_rows() {
    let path = Path::new("t.csv");
    let head = "subtask1,subtask2,subtask3\n";
    let err = |body: &str| match parse(&format!("{head}{body}\n"), path) {
        Err(EnvError::Malformed { message, .. }) => message,
        other => panic!("{body}: {other:?}"),
    };
    assert!(err("stapler:tray,shed1:container,pepsi1:drawer").contains("unknown object 'stapler'"));
    assert!(err("eraser1:bin,shed1:container,pepsi1:drawer").contains("unknown organiser 'bin'"));
    assert!(err("eraser1:tray,eraser1:container,pepsi1:drawer").contains("'eraser1' appears twice"));
    assert!(err("eraser1:drawer,shed1:drawer,pepsi1:tray").contains("more than one drawer"));
    assert!(err("eraser1:tray,shed1:container").contains("2 subtasks"));
    assert!(err("eraser1-tray,shed1:container,pepsi1:drawer").contains("not object:organiser"));
    let ok = parse(&format!("{head}shed2:drawer,eraser1:container,pepsi2:tray\n"), path).unwrap();
    assert_eq!(ok[0].pairs, [(5, Organiser::Drawer), (0, Organiser::Container), (6, Organiser::Tray)]);
    assert_eq!(
        ok[0].subtasks(),
        [
            Subtask::DrawerOpen,
            Subtask::Pick(5),
            Subtask::Place(5, Organiser::Drawer),
            Subtask::DrawerClosed,
            Subtask::Pick(0),
            Subtask::Place(0, Organiser::Container),
            Subtask::Pick(6),
            Subtask::Place(6, Organiser::Tray),
        ]
    );
    let w = world();
    assert_eq!((w.tasks.train.len(), w.tasks.test.len(), w.tasks.offline.len()), (25, 10, 50));
    assert!(w.tasks.offline.iter().all(|t| t.subtasks().len() == 8), "every listed task is worth 8");
}

#[test]
fn a_later_subtask_done_first_pays_nothing() {
    // The eraser starts inside the tray: its Place is done, but its Pick comes first.
    let mut xy = spawn_positions(&mut seeded(1, 2));
    xy[0] = target_point(Organiser::Tray);
    let w = world();
    let mut env = Office::new(w.clone());
    env.reset(TaskSet::Train, 0, 1).unwrap();
    let sim = OfficeSim::new(&xy);
    let mut obs = env.observation().to_vec();
    let p = sim.object(0).translation;
    obs[..3].copy_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
    assert!(subtask_done(&obs, Subtask::Place(0, Organiser::Tray)));
    assert!(!subtask_done(&obs, Subtask::Pick(0)));
    assert!(subtask_done(&obs, Subtask::DrawerClosed), "the drawer starts closed");
    assert!(!subtask_done(&obs, Subtask::DrawerOpen));
    // In order: a task whose first pair is (eraser1, tray) pays nothing for the placed eraser.
    let task = OfficeTask { pairs: [(0, Organiser::Tray), (1, Organiser::Container), (5, Organiser::Drawer)] };
    assert_eq!(credited_along(&task, &[&obs, &obs, &obs]), [0, 0, 0]);
    let mut lifted = obs.clone();
    lifted[2] = -0.25;
    lifted[..2].copy_from_slice(&obs[OBS_EE..OBS_EE + 2]);
    // Lifted then put down in the tray: Pick, then Place, one per step.
    assert_eq!(credited_along(&task, &[&obs, &lifted, &obs, &obs]), [0, 1, 2, 2]);
}

#[test]
fn the_expert_completes_tasks_and_each_subtask_pays_once() {
    let w = world();
    let mut complete = 0;
    for task in 0..8 {
        let rewards = expert_episode(&w, TaskSet::Offline, task, 0);
        assert!(rewards.iter().all(|&r| r == 0.0 || r == 1.0), "one subtask per step at most");
        let total: f32 = rewards.iter().sum();
        assert!(total <= 8.0 && rewards.len() <= 300);
        assert!(total >= 2.0, "offline task {task}: the expert gets at least one pick and place (or the drawer) done, got {total}");
        complete += usize::from(total == 8.0);
    }
    // docs/office.md: the expert completes a third of the offline episodes under σ 0.05 (the issue asks
    // for 90 %); without noise, 1 of these 8.
    assert!(complete >= 1, "{complete} of 8 offline tasks complete");
}

/// Left alone, the objects stay within a centimetre of where they settled: the bottles' hulls are
/// faceted as PyBullet's are (perfect cylinders rolled off the desk from the slightest touch).
#[test]
fn untouched_objects_stay_put() {
    let w = world();
    for seed in 0..4 {
        let mut env = Office::new(w.clone());
        env.reset(TaskSet::Train, 0, seed).unwrap();
        let start = env.observation().to_vec();
        for _ in 0..100 {
            env.step(&[0.0; ACT_DIM]);
        }
        let end = env.observation();
        for i in 0..7 {
            let moved = (0..3).map(|k| (end[7 * i + k] - start[7 * i + k]).powi(2)).sum::<f32>().sqrt();
            assert!(moved < 0.01, "seed {seed}: object {i} ({}) moved {moved} m on its own", object_hull(i).name);
        }
    }
}

/// A rendered check of the expert's drawer: open, then closed again by the policies in order.
#[test]
fn the_expert_opens_and_closes_the_drawer() {
    let w = world();
    // Offline task 0 ends with its drawer pair (gatorade → drawer), completed from seed 0.
    let rewards = expert_episode(&w, TaskSet::Offline, 0, 0);
    assert_eq!(rewards.iter().sum::<f32>(), 8.0, "offline task 0 from seed 0 is completed");
}

/// Prints an expert episode step by step (`SISL_OFFICE_TASK`, `SISL_OFFICE_SEED`): what a failure is traced with.
#[test]
#[ignore = "a trace for debugging the expert, not a check"]
fn trace_the_expert() {
    let w = world();
    let task: usize = std::env::var("SISL_OFFICE_TASK").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
    let seed: u64 = std::env::var("SISL_OFFICE_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(11);
    let sigma: f64 = std::env::var("SISL_OFFICE_SIGMA").ok().and_then(|s| s.parse().ok()).unwrap_or(0.05);
    let mut env = Office::new(w.clone());
    let mut expert = OfficeExpert::new(w.clone());
    let mut rng = seeded(seed, task as u64);
    env.reset(TaskSet::Offline, task, seed).unwrap();
    expert.begin(TaskSet::Offline, task, env.observation(), &mut rng).unwrap();
    let mut noise = crate::NoiseModel::gaussian(sigma).unwrap().episode(300, &mut rng);
    eprintln!("task {:?}", w.tasks.offline[task].pairs);
    let mut a = [0.0f32; ACT_DIM];
    let mut last = env.observation().to_vec();
    for t in 0..300 {
        for i in 0..7 {
            let moved = (0..3).map(|k| (env.observation()[7 * i + k] - last[7 * i + k]).powi(2)).sum::<f32>().sqrt();
            if moved > 0.005 {
                eprintln!("    object {i} moved {moved:.3} m to {:?}", &env.observation()[7 * i..7 * i + 3]);
            }
        }
        last = env.observation().to_vec();
        expert.act(env.observation(), &mut a);
        noise.apply(&mut a, &w.spec.act_low, &w.spec.act_high, &mut rng);
        let s = env.step(&a);
        let o = env.observation();
        eprintln!(
            "{t:3} a [{}] ee ({:.3} {:.3} {:.3}) fingers {:.4} open {} held {:?} drawer {:.2} r {} next {:?} obj {:?}",
            a.iter().map(|x| format!("{x:5.2}")).collect::<Vec<_>>().join(" "),
            o[OBS_EE],
            o[OBS_EE + 1],
            o[OBS_EE + 2],
            o[OBS_FINGERS],
            o[OBS_GRIPPER_OPEN],
            env.sim().held(),
            drawer_opening(o),
            s.reward,
            env.remaining().first(),
            env.remaining().iter().find_map(|s| match s {
                Subtask::Pick(i) | Subtask::Place(i, _) =>
                    Some((*i, (0..3).map(|k| (o[7 * i + k] * 1000.0).round() / 1000.0).collect::<Vec<_>>())),
                _ => None,
            })
        );
        if s.done() {
            break;
        }
    }
}

/// The expert on every offline task from `SISL_OFFICE_SEEDS` seeds (default 2), under σ
/// `SISL_OFFICE_SIGMA` (default 0.05): complete episodes, mean return, and per subtask kind.
#[test]
#[ignore = "a measurement (seconds), not a check: docs/office.md"]
fn measure_the_expert_on_the_offline_tasks() {
    use crate::NoiseModel;
    let w = world();
    let seeds: u64 = std::env::var("SISL_OFFICE_SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(2);
    let sigma: f64 = std::env::var("SISL_OFFICE_SIGMA").ok().and_then(|s| s.parse().ok()).unwrap_or(0.05);
    let noise = NoiseModel::gaussian(sigma).unwrap();
    let (mut complete, mut total, mut episodes, mut ran_out, mut steps) = (0, 0.0, 0, 0, 0);
    // The end effector's height at each close of the gripper for a pick, and after that step.
    let (mut close_z, mut after_z) = (Vec::new(), Vec::new());
    for task in 0..w.tasks.offline.len() {
        for seed in 0..seeds {
            let mut env = Office::new(w.clone());
            let mut expert = OfficeExpert::new(w.clone());
            let mut rng = seeded(seed, task as u64);
            env.reset(TaskSet::Offline, task, seed).unwrap();
            expert.begin(TaskSet::Offline, task, env.observation(), &mut rng).unwrap();
            let mut episode_noise = noise.episode(300, &mut rng);
            let (mut a, mut ret) = ([0.0f32; ACT_DIM], 0.0);
            loop {
                expert.act(env.observation(), &mut a);
                if expert.discard_episode() {
                    ran_out += 1;
                }
                episode_noise.apply(&mut a, &w.spec.act_low, &w.spec.act_high, &mut rng);
                let obs = env.observation();
                let closing = obs[OBS_GRIPPER_OPEN] > 0.5 && a[6] < -0.5 && matches!(env.remaining().first(), Some(Subtask::Pick(_)));
                let z = obs[OBS_EE + 2];
                let s = env.step(&a);
                ret += s.reward;
                if closing {
                    close_z.push(z);
                    after_z.push(env.observation()[OBS_EE + 2]);
                }
                if s.done() || expert.discard_episode() {
                    break;
                }
            }
            episodes += 1;
            total += ret;
            steps += env.elapsed_steps();
            if ret == 8.0 {
                complete += 1;
            } else {
                eprintln!("task {task} seed {seed}: {ret} of 8 in {} steps, stuck at {:?}", env.elapsed_steps(), env.remaining().first());
            }
        }
    }
    eprintln!(
        "σ {sigma}: {complete}/{episodes} complete, mean return {:.2}, {ran_out} ran out, mean length {:.0}",
        total / episodes as f32,
        steps as f64 / episodes as f64
    );
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
    };
    eprintln!(
        "{} closes for a pick: the end effector's z at the close, median {:.4}, after it {:.4}",
        close_z.len(),
        median(&mut close_z),
        median(&mut after_z)
    );
}

/// The end effector under `bench/office_vs_pybullet.py`'s action sequences, against PyBullet's
/// (`SISL_OFFICE_REFERENCE=F.json`), for the configured joint acceleration and a sweep around it.
#[test]
#[ignore = "needs the PyBullet reference file: docs/office.md"]
fn against_pybullet() {
    let Ok(path) = std::env::var("SISL_OFFICE_REFERENCE") else {
        panic!("set SISL_OFFICE_REFERENCE to bench/office_vs_pybullet.py's output")
    };
    let reference: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let default = OfficeConfig::default().joint_acceleration;
    let sweep: Vec<Option<[f64; 6]>> = match std::env::var("SISL_OFFICE_ACCELERATION").ok().and_then(|s| s.parse::<f64>().ok()) {
        Some(a) => vec![Some([a; 6])],
        None => vec![default, None, Some([100.0; 6])],
    };
    for acceleration in sweep {
        let config = OfficeConfig { joint_acceleration: acceleration, ..OfficeConfig::default() };
        let w = OfficeWorld::load(&config, &configs()).unwrap();
        let (mut sum, mut n, mut worst) = (0.0, 0, 0.0f64);
        for seq in reference["sequences"].as_array().unwrap() {
            let action: Vec<f32> = seq["action"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
            let mut env = Office::new(w.clone());
            env.reset(TaskSet::Train, 0, 0).unwrap();
            for (t, e) in seq["ee"].as_array().unwrap().iter().enumerate().skip(1) {
                env.step(&action);
                let o = env.observation();
                let d: f64 = (0..3).map(|k| (o[OBS_EE + k] as f64 - e[k].as_f64().unwrap()).powi(2)).sum::<f64>().sqrt();
                if t <= 10 {
                    (sum, n, worst) = (sum + d * d, n + 1, worst.max(d));
                }
                if std::env::var("SISL_OFFICE_VERBOSE").is_ok() && matches!(t, 1 | 2 | 3 | 5 | 10 | 25) {
                    let e0 = &seq["ee"][0];
                    let ours: Vec<String> = (0..3).map(|k| format!("{:.4}", o[OBS_EE + k] as f64 - e0[k].as_f64().unwrap())).collect();
                    let theirs: Vec<String> = (0..3).map(|k| format!("{:.4}", e[k].as_f64().unwrap() - e0[k].as_f64().unwrap())).collect();
                    eprintln!("  {} step {t}: ours [{}] pybullet [{}]", seq["name"], ours.join(" "), theirs.join(" "));
                }
            }
        }
        eprintln!(
            "joint acceleration {acceleration:?}: end effector vs PyBullet over the first 10 steps: rms {:.4} m, max {:.4} m",
            (sum / n as f64).sqrt(),
            worst
        );
        // roboverse's DrawerOpen from the reset pose: offline task 1 begins with the drawer.
        let (mut env, mut expert) = (Office::new(w.clone()), OfficeExpert::new(w.clone()));
        env.reset(TaskSet::Offline, 1, 0).unwrap();
        expert.begin(TaskSet::Offline, 1, env.observation(), &mut seeded(0, 0)).unwrap();
        let theirs = reference["drawer_open"].as_array().unwrap();
        let mut a = [0.0f32; ACT_DIM];
        let mut opened = None;
        for t in 0..60 {
            expert.act(env.observation(), &mut a);
            env.step(&a);
            let o = env.observation();
            if opened.is_none() && drawer_opening(o) > DRAWER_OPENED {
                opened = Some(t + 1);
            }
            if std::env::var("SISL_OFFICE_VERBOSE").is_ok() && t < theirs.len() {
                let r = &theirs[t];
                eprintln!(
                    "  drawer step {t}: ours ee z {:.3} opening {:.2}, pybullet ee z {:.3} opening {:.2}",
                    o[OBS_EE + 2],
                    drawer_opening(o),
                    r[2].as_f64().unwrap(),
                    r[3].as_f64().unwrap()
                );
            }
        }
        let theirs_open = theirs.iter().position(|r| r[3].as_f64().unwrap() > DRAWER_OPENED).map(|t| t + 1);
        eprintln!("  DrawerOpen opens the drawer after {opened:?} steps (PyBullet: {theirs_open:?})");
    }
}

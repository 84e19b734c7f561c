use std::path::{Path, PathBuf};

use super::*;

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/kitchen/kitchen-model.json")
}

#[test]
fn the_model_is_the_compiled_d4rl_kitchen() {
    let m = KitchenModel::load(&model_path()).unwrap();
    assert_eq!((m.nq, m.nv, m.timestep, m.frame_skip, m.integrator.as_str()), (30, 29, 0.002, 40, "Euler"));
    // The arm: seven hinges on a chain of links from the base, then the two finger slides.
    let arm: Vec<&str> = m.joints[..9].iter().map(|j| j.name.as_str()).collect();
    assert_eq!(arm[0], "panda0_joint1");
    assert_eq!(arm[8], "panda0_finger_joint2");
    assert!(m.joints[..7].iter().all(|j| j.kind == "hinge" && j.axis == [0.0, 0.0, 1.0]));
    assert!(m.joints[7..9].iter().all(|j| j.kind == "slide" && j.armature == 5.0 && j.range == [0.0, 0.04]));
    for w in m.joints[..8].windows(2) {
        assert_eq!(m.bodies[w[1].body as usize].parent, w[0].body, "{} hangs from {}", w[1].name, w[0].name);
    }
    // The position servos of the original (kp, force limits) in the action's order.
    let kp: Vec<f64> = m.actuators.iter().map(|a| a.kp).collect();
    assert_eq!(kp, [870.0, 870.0, 870.0, 870.0, 120.0, 120.0, 120.0, 500.0, 500.0]);
    assert_eq!((m.actuators[0].forcerange, m.actuators[6].forcerange), ([-87.0, 87.0], [-12.0, 12.0]));
    // knob_i = 174 · burner_i, lightswitch = 14 · light.
    let coupled: Vec<(&str, &str, f64)> =
        m.couplings.iter().map(|c| (m.joints[c.joint].name.as_str(), m.joints[c.follows].name.as_str(), c.polycoef[1])).collect();
    assert_eq!(coupled[1], ("knob_Joint_2", "burner_Joint_2", 174.0));
    assert_eq!(coupled[4], ("lightswitch_joint", "light_joint", 14.0));
    // The doors' friction loss and the burners' springs; the kettle's free joint last (qpos 23–29).
    assert_eq!(m.joint("microjoint").unwrap().1.frictionloss, 2.0);
    assert_eq!(m.joint("burner_Joint_2").unwrap().1.stiffness, 1.0);
    assert_eq!(m.joints.last().map(|j| (j.kind.as_str(), j.qpos_adr)), Some(("free", 23)));
    // The reset pose starts joint 2 on its limit; the noise is 0.01 on the robot, 0.0005 on the kettle's z.
    assert!((m.init_qpos[1] - -1.76848573).abs() < 1e-9 && (m.init_qpos[25] - 1.61944683).abs() < 1e-9);
    assert!((m.obs_noise_amplitude[0] - 0.01).abs() < 1e-12 && (m.obs_noise_amplitude[25] - 0.0005).abs() < 1e-12);
    assert_eq!(m.servo_target_bounds[5], [0.0, 3.8]);
    // Collision: the arm's convex meshes, the fingers' capsules; the handle sites.
    assert_eq!(m.meshes.len(), 9);
    assert!(m.geoms.iter().any(|g| g.mesh.as_deref() == Some("hand_col")));
    for site in ["end_effector", "knob2_site", "knob4_site", "light_site", "slide_site", "hinge_site2", "microhandle_site", "kettle_site"] {
        assert!(m.site(site).is_some(), "{site}");
    }
}

#[test]
fn a_malformed_model_is_one_line_naming_the_file_and_the_fault() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(model_path()).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["init_qpos"].as_array_mut().unwrap().pop();
    let path = dir.path().join("kitchen.json");
    std::fs::write(&path, value.to_string()).unwrap();
    let err = KitchenModel::load(&path).unwrap_err().to_string();
    assert!(err.contains("kitchen.json") && err.contains("init_qpos has 29 entries, not 30") && !err.contains('\n'), "{err}");
    value["actuators"][3]["joint"] = 4.into();
    std::fs::write(&path, value.to_string()).unwrap();
    assert!(KitchenModel::load(&path).is_err());
}

pub(super) fn model() -> KitchenModel {
    KitchenModel::load(&model_path()).unwrap()
}

#[test]
fn the_arm_starts_at_the_reset_pose_and_its_servos_pull_toward_their_targets() {
    let m = model();
    let mut sim = KitchenSim::new(&m, 40);
    let q0 = sim.robot_qpos();
    for (q, want) in q0.iter().zip(&m.init_qpos) {
        assert!((q - want).abs() < 1e-9, "{q0:?}");
    }
    assert_eq!(sim.robot_qvel(), [0.0; 9]);
    // A target 0.1 rad above joint 1 and a closing finger (the reset pose opens it to 0.048, past its
    // 0.04 range): both move that way, the rest stay near.
    let mut target = q0;
    target[0] += 0.1;
    target[7] = 0.02;
    sim.set_servo_targets(&target);
    sim.step();
    let q = sim.robot_qpos();
    // Damping 100 against kp 870: a time constant of 0.115 s, so about half the way in 0.08 s.
    assert!(q[0] - q0[0] > 0.03 && q[0] - q0[0] < 0.07, "joint 1 moved {}", q[0] - q0[0]);
    assert!(q[7] < 0.04, "the finger closed: {} → {}", q0[7], q[7]);
    assert!((q[3] - q0[3]).abs() < 0.05, "joint 4 held near its target: {}", q[3] - q0[3]);
}

/// sisl's kitchen stepped from each state of `SISL_KITCHEN_REFERENCE` (written by
/// `bench/kitchen_vs_mujoco.py --reference`) with the recorded servo targets, against MuJoCo's next state.
#[test]
#[ignore = "needs SISL_KITCHEN_REFERENCE=F.npz written by bench/kitchen_vs_mujoco.py --reference F.npz"]
fn one_step_error_against_mujoco_transitions() {
    use crate::dataset::npz::NpzReader;
    use crate::kitchen::physics::{NQ, NV};
    let path = std::env::var("SISL_KITCHEN_REFERENCE").expect("SISL_KITCHEN_REFERENCE");
    let substeps: usize = std::env::var("SISL_KITCHEN_SUBSTEPS").map_or(40, |s| s.parse().unwrap());
    let iterations: usize =
        std::env::var("SISL_KITCHEN_SOLVER_ITERATIONS").map_or(crate::kitchen::physics::SOLVER_ITERATIONS, |s| s.parse().unwrap());
    let mut npz = NpzReader::open(Path::new(&path)).unwrap();
    let mut arr = |name: &str| npz.f32(name).unwrap().1;
    let (q, v, ctrl, nq, kind) = (arr("qpos"), arr("qvel"), arr("ctrl"), arr("next_qpos"), arr("kind"));
    let m = model();
    let mut sim = KitchenSim::new(&m, substeps).with_solver_iterations(iterations);
    let row = |x: &[f32], k: usize, n: usize| -> Vec<f64> { x[k * n..(k + 1) * n].iter().map(|v| *v as f64).collect() };
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    for (label, which) in [("arm moving", 0.0), ("objects moving", 1.0)] {
        let (mut arm, mut kettle, mut per_dof, mut count) = (vec![], vec![], [0.0f64; 23], 0.0);
        for k in (0..kind.len()).filter(|&k| kind[k] == which) {
            let (qk, vk) = (row(&q, k, NQ), row(&v, k, NV));
            sim.set_state(&qk.clone().try_into().unwrap(), &vk.try_into().unwrap());
            sim.set_servo_targets(&row(&ctrl, k, 9).try_into().unwrap());
            sim.step();
            let (got, want) = (sim.qpos(), row(&nq, k, NQ));
            let err: Vec<f64> = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).collect();
            for (p, e) in per_dof.iter_mut().zip(&err) {
                *p += e;
            }
            count += 1.0;
            arm.push(err[..7].iter().copied().fold(0.0, f64::max));
            kettle.push((23..26).map(|i| err[i] * err[i]).sum::<f64>().sqrt());
            if std::env::var("SISL_KITCHEN_TRACE").is_ok() && k < 60 {
                println!("row {k:>3}: {:?}", (9..23).map(|i| ((got[i] - want[i]) * 1e4).round() / 1e4).collect::<Vec<_>>());
            }
        }
        let pct = |v: &mut Vec<f64>, p: f64| {
            v.sort_by(f64::total_cmp);
            v[((v.len() - 1) as f64 * p).round() as usize]
        };
        println!("{label}: {} MuJoCo transitions, {substeps} substeps", arm.len());
        println!("  arm joints max |Δ|: median {:.2e} p95 {:.2e} rad", pct(&mut arm, 0.5), pct(&mut arm, 0.95));
        println!("  kettle position |Δ|: median {:.2e} p95 {:.2e} m", pct(&mut kettle, 0.5), pct(&mut kettle, 0.95));
        let mean: Vec<String> = (7..23).map(|i| format!("{} {:.1e}", names[i], per_dof[i] / count)).collect();
        println!("  mean |Δ| per DoF: {}", mean.join(", "));
    }
}

#[test]
fn the_kettle_rests_on_the_stove_and_a_turned_knob_drives_its_burner() {
    use crate::kitchen::physics::{NQ, NV};
    let m = model();
    let mut sim = KitchenSim::new(&m, 40);
    let q0 = sim.qpos();
    let hold: [f64; 9] = std::array::from_fn(|i| q0[i]);
    sim.set_servo_targets(&hold);
    for _ in 0..10 {
        sim.step();
    }
    let q = sim.qpos();
    let moved = (23..26).map(|i| (q[i] - q0[i]).powi(2)).sum::<f64>().sqrt();
    assert!(moved < 0.003, "the kettle moved {moved} m in 0.8 s at rest (free fall: 3 m)");
    // Knob 2 (qpos 11) turned at −2 rad/s: damping 2 on armature 0.001 stops it within a millisecond or
    // so (a few mrad; MuJoCo's the same to 1e-5), and the burner (qpos 12) follows at 1/174 of it.
    let (mut qpos, mut qvel) = ([0.0; NQ], [0.0; NV]);
    qpos.copy_from_slice(&q);
    qvel[11] = -2.0;
    qvel[12] = -2.0 / 174.0;
    sim.set_state(&qpos, &qvel);
    sim.step();
    let q = sim.qpos();
    assert!(q[11] < q0[11] - 0.002, "the knob turned: {} → {}", q0[11], q[11]);
    assert!((q[12] - q[11] / 174.0).abs() < 1e-4, "burner {} against knob/174 {}", q[12], q[11] / 174.0);
    assert!(q[11] > -1.6, "inside its range: {}", q[11]);
}

fn task_files() -> crate::grid::tasks::TaskFiles<'static> {
    crate::grid::tasks::TaskFiles { train: "kitchen/train-tasks.csv", test: "kitchen/test-tasks.csv", offline: "kitchen/offline-tasks.csv" }
}

#[test]
fn the_task_lists_are_the_papers_and_bad_ones_are_one_line() {
    let m = model();
    let configs = model_path().parent().unwrap().parent().unwrap().to_path_buf();
    let tasks = KitchenTasks::load(&configs, &task_files(), &m).unwrap();
    assert_eq!((tasks.train.len(), tasks.test.len(), tasks.offline.len()), (25, 10, 25));
    let names = |t: &KitchenTask| t.subtasks.map(|k| m.subtasks[k].name.clone());
    assert_eq!(names(&tasks.test[0]), ["microwave", "bottom burner", "light switch", "top burner"]);
    assert_eq!(m.completion_threshold, 0.3);
    let dir = tempfile::tempdir().unwrap();
    let header = "subtask1,subtask2,subtask3,subtask4\n";
    for (text, needle) in [
        (format!("{header}microwave,kettle,toaster,light switch\n"), "line 2: unknown subtask 'toaster'"),
        (format!("{header}microwave,kettle,microwave,light switch\n"), "line 2: subtask 'microwave' appears twice"),
        (format!("{header}microwave,kettle\n"), "line 2: 2 subtasks, a task has 4"),
        ("a,b,c,d\nmicrowave,kettle,top burner,light switch\n".to_string(), "the header must be subtask1"),
    ] {
        std::fs::write(dir.path().join("t.csv"), &text).unwrap();
        let files = crate::grid::tasks::TaskFiles { train: "t.csv", test: "t.csv", offline: "t.csv" };
        let err = KitchenTasks::load(dir.path(), &files, &m).unwrap_err().to_string();
        assert!(err.contains(needle) && err.contains("t.csv") && !err.contains('\n'), "{err}");
    }
}

#[test]
fn a_later_subtask_done_first_is_credited_only_with_the_earlier_ones() {
    let m = model();
    let at = |name: &str| m.subtask(name).unwrap();
    let task = KitchenTask { subtasks: [at("microwave"), at("kettle"), at("bottom burner"), at("light switch")] };
    let mut obs: Vec<f32> = m.init_qpos.iter().map(|q| *q as f32).collect();
    let finish = |obs: &mut Vec<f32>, name: &str| {
        let t = &m.subtasks[at(name)];
        for (&i, g) in t.indices.iter().zip(&t.goal) {
            obs[i] = *g as f32;
        }
    };
    let mut credit = OrderedCredit::new(&task);
    assert_eq!(credit.credit(&m, &obs), 0, "nothing done at the reset state");
    // The light switch (4th) done first: no credit while the microwave (1st) is not.
    finish(&mut obs, "light switch");
    assert_eq!(credit.credit(&m, &obs), 0);
    finish(&mut obs, "microwave");
    assert_eq!(credit.credit(&m, &obs), 1, "the microwave alone: the kettle is not done");
    finish(&mut obs, "kettle");
    finish(&mut obs, "bottom burner");
    assert_eq!(credit.credit(&m, &obs), 3, "kettle, burner and the waiting light switch at once");
    assert!(credit.finished());
    // Within the distance counts, beyond it does not (the microwave's goal is −0.75, the distance 0.3).
    assert!(OrderedCredit::done_in(&m, at("microwave"), &{
        let mut o = obs.clone();
        o[22] = -0.46;
        o
    }));
    assert!(!OrderedCredit::done_in(&m, at("microwave"), &{
        let mut o = obs.clone();
        o[22] = -0.44;
        o
    }));
}

pub(super) fn world() -> std::sync::Arc<KitchenWorld> {
    let configs = model_path().parent().unwrap().parent().unwrap().to_path_buf();
    KitchenWorld::load(&KitchenConfig::default(), &configs).unwrap()
}

#[test]
fn the_observation_at_reset_is_the_noisy_reset_pose_then_simpls_constant_goal() {
    use crate::{Env, TaskSet};
    let w = world();
    let mut env = Kitchen::new(w.clone());
    env.reset(TaskSet::Test, 3, 7).unwrap();
    let obs = env.observation().to_vec();
    assert_eq!((obs.len(), env.spec().act_dim, env.spec().max_steps), (60, 9, 280));
    for (i, o) in obs.iter().take(30).enumerate() {
        let amp = w.model.obs_noise_amplitude[i] as f32;
        assert!((o - w.model.init_qpos[i] as f32).abs() <= amp + 1e-6, "entry {i}: {o} vs {}", w.model.init_qpos[i]);
    }
    assert!((0..9).any(|i| (obs[i] - w.model.init_qpos[i] as f32).abs() > 1e-4), "the robot's entries are noisy");
    // The goal half: microwave, kettle, bottom burner and light switch at their completed values, zeros elsewhere.
    let mut goal = [0.0f32; 30];
    for (i, g) in
        [(11, -0.88), (12, -0.01), (17, -0.69), (18, -0.05), (22, -0.75), (23, -0.23), (24, 0.75), (25, 1.62), (26, 0.99), (29, -0.06)]
    {
        goal[i] = g;
    }
    assert_eq!(&obs[30..], &goal);
    for (i, ((o, lo), hi)) in obs.iter().zip(&env.spec().obs_low).zip(&env.spec().obs_high).enumerate() {
        assert!(lo <= o && o <= hi, "entry {i}: {o} outside [{lo}, {hi}]");
    }
    assert_eq!(env.remaining().len(), 4);
    let mut other = Kitchen::new(w);
    assert!(other.set_from_observation(&obs).unwrap_err().to_string().contains("not the simulator's state"));
}

#[test]
fn the_kitchen_is_deterministic_per_task_and_seed_and_zero_action_lets_the_arm_sag() {
    use crate::{Env, TaskSet};
    let w = world();
    let run = |seed: u64| {
        let mut env = Kitchen::new(w.clone());
        env.reset(TaskSet::Offline, 2, seed).unwrap();
        let mut out = env.observation().to_vec();
        for _ in 0..12 {
            let s = env.step(&[0.0; 9]);
            assert!(!s.done() && s.reward == 0.0);
            out.extend_from_slice(env.observation());
        }
        (out, env.sim().robot_qpos())
    };
    let (a, q) = run(5);
    assert_eq!(a, run(5).0);
    assert_ne!(a, run(6).0);
    // D4RL's servo target is re-based on every new, noisy observation: a zero action does not hold
    // the arm (in MuJoCo the hand sags 12 cm in 20 steps).
    let drift = (0..7).map(|i| (q[i] - w.model.init_qpos[i]).abs()).fold(0.0, f64::max);
    assert!(drift > 0.005, "the arm held to {drift} rad");
}

#[test]
fn bad_kitchen_settings_are_one_line() {
    let configs = model_path().parent().unwrap().parent().unwrap().to_path_buf();
    for (cfg, needle) in [
        (KitchenConfig { substeps: 0, ..KitchenConfig::default() }, "kitchen.substeps"),
        (KitchenConfig { observation_goal: vec!["toaster".into()], ..KitchenConfig::default() }, "unknown subtask 'toaster'"),
        (KitchenConfig { action_scale: f64::NAN, ..KitchenConfig::default() }, "kitchen.action_scale"),
    ] {
        let err = KitchenWorld::load(&cfg, &configs).unwrap_err().to_string();
        assert!(err.contains(needle) && !err.contains('\n'), "{err}");
    }
}

#[test]
fn the_end_effector_and_the_handles_are_where_mujoco_puts_them_at_reset() {
    let sim = KitchenSim::new(&model(), 40);
    // mj_forward at the reset state (WORLDS.md §2.3–2.4).
    for (site, want) in [
        ("end_effector", [-0.4319, 0.1189, 2.0246]),
        ("knob2_site", [-0.256, 0.640, 2.226]),
        ("slide_site", [-0.1085, 0.607, 2.60]),
        ("microhandle_site", [-0.6419, 0.4926, 1.792]),
        ("kettle_site", [-0.2728, 0.3483, 1.8784]),
    ] {
        let at = sim.site_position(site).unwrap();
        let d = (0..3).map(|i| (at[i] - want[i]).powi(2)).sum::<f64>().sqrt();
        assert!(d < 2e-3, "{site} at {at:?}, MuJoCo {want:?}");
    }
    assert!(sim.site_position("toaster").is_none());
}

/// Under zero actions D4RL's servo target follows the noisy, sagging observation: in MuJoCo the hand
/// moves 13.0 cm in 20 steps and the arm's joints drift 0.25 rad (means over 20 noise draws,
/// `bench/kitchen_vs_mujoco.py --sag`).
#[test]
fn under_zero_actions_the_arm_sags_as_far_as_in_mujoco() {
    use crate::{Env, TaskSet};
    let w = world();
    let (mut moved, mut drift) = (0.0, 0.0);
    let draws = 6;
    for seed in 0..draws {
        let mut env = Kitchen::new(w.clone());
        env.reset(TaskSet::Train, 0, seed).unwrap();
        let start = env.sim().site_position("end_effector").unwrap();
        for _ in 0..20 {
            env.step(&[0.0; 9]);
        }
        let end = env.sim().site_position("end_effector").unwrap();
        moved += (0..3).map(|i| (end[i] - start[i]).powi(2)).sum::<f64>().sqrt() / draws as f64;
        let q = env.sim().robot_qpos();
        drift += (0..7).map(|i| (q[i] - w.model.init_qpos[i]).abs()).fold(0.0, f64::max) / draws as f64;
    }
    println!("zero action, 20 steps: end effector moved {:.1} cm, joints drifted {drift:.3} rad", moved * 100.0);
    assert!((0.08..0.18).contains(&moved), "the hand moved {moved} m (MuJoCo 0.130)");
    assert!((0.15..0.35).contains(&drift), "the joints drifted {drift} rad (MuJoCo 0.252)");
}

/// The hard stops behind the soft limits: a finger and the light switch's lever driven fast into
/// their limits stop within a hundredth of their range past them (the soft limit alone, solved apart
/// from the contacts, let a push drive the closed finger 1.6 cm past its limit, where MuJoCo's gives 1 mm).
#[test]
fn a_dof_driven_into_its_limit_stops_within_its_hard_stop() {
    let m = model();
    for (dof, rate) in [(8usize, -1.0), (17, 3.0), (22, 3.0)] {
        let mut sim = KitchenSim::new(&m, 40);
        let mut q: [f64; 30] = std::array::from_fn(|i| m.init_qpos[i]);
        let mut v = [0.0; 29];
        let [lo, hi] = m.joints[dof].range;
        q[dof] = if rate < 0.0 { lo } else { hi };
        v[dof] = rate;
        // (the light follows its switch: light = switch / 14)
        if dof == 17 {
            (q[18], v[18]) = (q[17] / 14.0, rate / 14.0);
        }
        sim.set_state(&q, &v);
        let mut worst: f64 = 0.0;
        for _ in 0..5 {
            sim.step();
            let x = sim.qpos()[dof];
            worst = worst.max(lo - x).max(x - hi);
        }
        println!("{}: {:.2e} past its limit at worst", m.joints[dof].name, worst);
        assert!(worst <= 0.0101 * (hi - lo), "{}: {worst} past its limit", m.joints[dof].name);
    }
}

//! The arm against the physics: its kinematics and gravity torques against the rapier multibody, IK to every handle, and a scripted reach that opens the slide cabinet through the env's own actions.

use super::tests::{model, world};
use super::*;

#[test]
fn the_arms_kinematics_agree_with_the_physics_and_reach_every_handle() {
    let m = model();
    let arm = ArmKinematics::new(&m);
    let mut sim = KitchenSim::new(&m, 40);
    // Forward kinematics against rapier's multibody at a few joint configurations.
    for k in 0..4 {
        let q: [f64; 9] = std::array::from_fn(|i| if i < 7 { m.init_qpos[i] + 0.3 * ((k * 7 + i) as f64).sin() } else { 0.02 });
        sim.set_robot_state(&q, &[0.0; 9]);
        let want = sim.site_position("end_effector").unwrap();
        let got = arm.end_effector(&std::array::from_fn(|i| q[i])).translation;
        let d = (0..3).map(|i| (got[i] - want[i]).powi(2)).sum::<f64>().sqrt();
        assert!(d < 1e-9, "configuration {k}: FK {got:?} against the physics {want:?}");
    }
    // IK with the reset hand orientation to each handle, from the reset pose: WORLDS.md measured all
    // reachable (error < 1e-4 m, the kettle's handle 3 mm).
    let q0: [f64; 7] = std::array::from_fn(|i| m.init_qpos[i]);
    let hand = arm.end_effector(&q0).rotation;
    let reset = KitchenSim::new(&m, 40);
    for site in ["knob2_site", "knob4_site", "light_site", "slide_site", "hinge_site2", "microhandle_site", "kettle_site"] {
        let at = reset.site_position(site).unwrap();
        let target = rapier3d_f64::prelude::Vector::new(at[0], at[1], at[2]);
        let r = arm.solve(&q0, target, Some(hand), 0.3, 0.0, 1e-5, 400);
        println!("{site}: {:.1e} m, {:.1e} rad after {} iterations", r.position_error, r.rotation_error, r.iterations);
        assert!(r.position_error < 4e-3 && r.rotation_error < 0.02, "{site}: {r:?}");
        assert!(r.q.iter().zip(&m.joints).all(|(q, j)| q >= &j.range[0] && q <= &j.range[1]), "{site}: inside the limits");
    }
}

/// The arm's gravity torques from the kinematics (what the oracle's servo targets cancel) hold it still
/// in the physics: a servo aimed past each pose by `servo_sag` keeps it within 2 mrad, one aimed at the
/// pose itself lets it sag several times as far. (MuJoCo's `qfrc_bias` at the reset pose: joint 2
/// 16.4 N·m, joint 3 −22.5, joint 4 −6.7, against 16.4, −22.5, −6.7 here.)
#[test]
fn the_arms_gravity_torques_hold_it_still_in_the_physics() {
    let m = model();
    let arm = ArmKinematics::new(&m);
    let reset: [f64; 7] = std::array::from_fn(|i| m.init_qpos[i]);
    let tau = arm.gravity_torques(&reset);
    println!("gravity at reset: {tau:.3?}");
    for (k, want) in [(1, -16.357), (2, 22.484), (3, 6.749)] {
        assert!((tau[k] - want).abs() < 0.05 * want.abs(), "joint {}: {} N·m against MuJoCo's {want}", k + 1, tau[k]);
    }
    let drift = |q: &[f64; 7], compensate: bool| {
        let mut sim = KitchenSim::new(&m, 40);
        let full: [f64; 9] = std::array::from_fn(|i| if i < 7 { q[i] } else { 0.02 });
        sim.set_robot_state(&full, &[0.0; 9]);
        let sag = if compensate { arm.servo_sag(q) } else { [0.0; 7] };
        sim.set_servo_targets(&std::array::from_fn(|i| if i < 7 { q[i] - sag[i] } else { 0.02 }));
        for _ in 0..10 {
            sim.step();
        }
        let now = sim.robot_qpos();
        (0..7).map(|i| (now[i] - q[i]).abs()).fold(0.0, f64::max)
    };
    for k in 0..3 {
        let q: [f64; 7] = std::array::from_fn(|i| arm.rest()[i] + 0.25 * ((k * 7 + i) as f64).cos());
        let (held, sagged) = (drift(&q, true), drift(&q, false));
        println!("configuration {k}: {held:.2e} rad compensated, {sagged:.2e} rad not");
        assert!(held < 2e-3 && sagged > 4.0 * held, "configuration {k}: {held} rad compensated, {sagged} not");
    }
}

/// The design's first evidence (WORLDS.md §2.7): three waypoints by the slide door's handle, the hand
/// held at its reset orientation, fingers closed, open the slide cabinet in MuJoCo in 48–96 steps. The
/// same push through sisl's env and contacts.
#[test]
fn a_scripted_push_opens_the_slide_cabinet_through_the_envs_own_actions() {
    use crate::kitchen::reach::{ReachConfig, reach_action};
    use crate::{Env, TaskSet};
    use rapier3d_f64::prelude::Vector;
    let mut custom = (*world()).clone();
    let at = |n: &str| custom.model.subtask(n).unwrap();
    // No listed task starts with the slide cabinet: one that does.
    custom.tasks.train = vec![KitchenTask { subtasks: [at("slide cabinet"), at("microwave"), at("kettle"), at("light switch")] }];
    let w = std::sync::Arc::new(custom);
    let arm = ArmKinematics::new(&w.model);
    let task = 0;
    let mut results = vec![];
    for seed in 0..3 {
        let mut env = Kitchen::new(w.clone());
        env.reset(TaskSet::Train, task, seed).unwrap();
        let h = env.sim().site_position("slide_site").unwrap();
        let handle = Vector::new(h[0], h[1], h[2]);
        let waypoints =
            [handle + Vector::new(-0.06, -0.12, 0.0), handle + Vector::new(-0.06, 0.0, 0.0), handle + Vector::new(0.25, 0.0, 0.0)];
        let q0: [f64; 7] = std::array::from_fn(|i| w.model.init_qpos[i]);
        let hand = arm.end_effector(&q0).rotation;
        let (mut stage, mut solved_at) = (0, None);
        for t in 0..150 {
            let q = env.sim().robot_qpos();
            let q7: [f64; 7] = std::array::from_fn(|i| q[i]);
            let at = arm.end_effector(&q7).translation;
            if stage < waypoints.len() - 1 && (at - waypoints[stage]).length() < 0.02 {
                stage += 1;
            }
            let observed: [f64; 9] = std::array::from_fn(|i| env.observation()[i] as f64);
            let cfg = ReachConfig { max_step: if stage + 1 < waypoints.len() { 0.05 } else { 0.03 }, ..ReachConfig::default() };
            let a = reach_action(&arm, &cfg, &q7, &observed, waypoints[stage], hand, 0.0);
            if std::env::var("SISL_KITCHEN_TRACE").is_ok() && t % 10 == 0 {
                println!(
                    "  t {t}: stage {stage}, hand {:.3?} → {:.3?}, {:.3} m, q {:.3?}",
                    [at.x, at.y, at.z],
                    waypoints[stage],
                    (at - waypoints[stage]).length(),
                    &q7
                );
            }
            let s = env.step(&a);
            if s.reward > 0.0 && solved_at.is_none() {
                solved_at = Some(t + 1);
                break;
            }
        }
        println!("seed {seed}: slide {:.3} m, stage {stage}, solved at {solved_at:?}", env.sim().qpos()[19]);
        results.push(solved_at);
    }
    assert!(results.iter().all(|r| r.is_some_and(|t| t <= 150)), "{results:?}");
}

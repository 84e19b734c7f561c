//! The clock in-process: a fake transport plays the actors (a deterministic synthetic episode per order), so an iteration, its orders, buffers, updates and metrics rows, and meta-test are tested without iceoryx2 or other processes.
//!
//! Its own test binary: burn's device random stream is the process's, and the unit tests of the
//! learner draw from it on other threads.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Duration;

use rand::RngExt;
use sisl_config::metrics_csv::{MetricsCsv, read_labeled};
use sisl_config::role::RoleSetup;
use sisl_core::rng::seeded;
use sisl_envs::TaskSet;
use sisl_nets::SkillModel;
use sisl_protocol::{EpisodeSet, PROTOCOL_VERSION, PolicyKind, TrajectoryDims, TrajectoryHeader, TrajectoryView, WorkOrder};

use sisl_learner::io::Collected;
use sisl_learner::report::columns;
use sisl_learner::transport::{Transport, WireCounts};
use sisl_learner::{Learner, LearnerSetup};

/// Actors in the same process: every ordered episode arrives at once, made from its seed.
struct FakeActors {
    dims: TrajectoryDims,
    policy_version: u64,
    flat_version: u64,
    skill_version: u64,
    /// Every work order, as sent.
    orders: std::rc::Rc<std::cell::RefCell<Vec<WorkOrder>>>,
}

impl FakeActors {
    /// A `2 · H_s`-step episode of `o` drawn from its seed; tasks of even index reach their goal
    /// at the last step (reward 1, a true terminal).
    fn episode(&self, o: &sisl_protocol::EpisodeOrder, order: &WorkOrder) -> (TrajectoryHeader, Vec<f32>) {
        let d = self.dims;
        let len = (2 * d.horizon).min(d.max_steps);
        let mut rng = seeded(o.seed, 7);
        let mut payload = vec![0.0f32; d.capacity()];
        let success = o.task.is_multiple_of(2);
        for t in 0..len {
            let row = &mut payload[t * d.row()..(t + 1) * d.row()];
            for x in &mut row[..d.state + d.action] {
                *x = rng.random_range(-1.0..1.0);
            }
            let last = success && t == len - 1;
            row[d.state + d.action] = if last { 1.0 } else { 0.0 };
            row[d.state + d.action + 1] = if last { 1.0 } else { 0.0 };
        }
        for x in &mut payload[len * d.row()..len * d.row() + d.state] {
            *x = rng.random_range(-1.0..1.0);
        }
        for x in &mut payload[d.skill_offset()..d.skill_offset() + d.skills(len) * d.z] {
            *x = rng.random_range(-1.0..1.0);
        }
        let flat = o.policy == PolicyKind::Flat;
        let header = TrajectoryHeader {
            protocol: PROTOCOL_VERSION,
            actor: o.actor,
            seq: o.episode,
            run: 0,
            episode: o.episode,
            iteration: order.iteration,
            task: o.task,
            task_set: o.task_set as u32,
            policy: o.policy as u32,
            policy_version: if flat { order.flat_version } else { order.policy_version },
            skill_version: order.skill_version,
            len: len as u32,
            terminated: success as u32,
            ret: if success { 1.0 } else { 0.0 },
            state_dim: d.state as u16,
            action_dim: d.action as u16,
            z_dim: d.z as u16,
            horizon: d.horizon as u16,
        };
        (header, payload)
    }
}

impl Transport for FakeActors {
    /// The same weights under the next version (a refresh's "refined" skills).
    fn wait_for_skills(&mut self, template: SkillModel, _timeout: Duration) -> anyhow::Result<(SkillModel, u64)> {
        self.skill_version += 1;
        Ok((template, self.skill_version))
    }

    fn wait_for_actors(&mut self, _actors: usize, _timeout: Duration) -> anyhow::Result<()> {
        Ok(())
    }

    fn discover_actors(&mut self, _timeout: Duration, _settle: Duration) -> anyhow::Result<usize> {
        Ok(1)
    }

    fn publish_policy(&mut self, _step: u64, _slot: u32, _bytes: &[u8]) -> anyhow::Result<u64> {
        self.policy_version += 1;
        Ok(self.policy_version)
    }

    fn publish_flat(&mut self, _step: u64, _slot: u32, _bytes: &[u8]) -> anyhow::Result<u64> {
        self.flat_version += 1;
        Ok(self.flat_version)
    }

    fn publish_reward_model(&mut self, step: u64, _bytes: &[u8]) -> anyhow::Result<u64> {
        Ok(step)
    }

    fn request_refresh(&mut self, _iteration: u32) -> anyhow::Result<()> {
        Ok(())
    }

    fn live_actors(&self) -> BTreeSet<u32> {
        BTreeSet::from([0])
    }

    fn run_order(
        &mut self,
        order: WorkOrder,
        _timeout: Duration,
        on_episode: &mut dyn FnMut(&TrajectoryView),
    ) -> anyhow::Result<Collected> {
        let mut env_steps = 0;
        // Backwards: the clock must put them in episode-id order itself.
        for o in order.episodes.iter().rev() {
            let (header, payload) = self.episode(o, &order);
            env_steps += header.len as usize;
            on_episode(&TrajectoryView { header: &header, payload: &payload, dims: self.dims });
        }
        self.orders.borrow_mut().push(order);
        Ok(Collected { env_steps, seconds: 1e-3, policy_lag: 0.0 })
    }

    fn policy_version(&self) -> u64 {
        self.policy_version
    }

    fn counts(&self) -> WireCounts {
        WireCounts::default()
    }

    fn stop(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

type Orders = std::rc::Rc<std::cell::RefCell<Vec<WorkOrder>>>;

/// burn's device random stream is the process's: one learner at a time, as in a run (one learner
/// per process), so a seed gives the same draws.
static ONE_LEARNER: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A learner on the smoke preset (with `overrides`) over the fake transport, writing into `dir`.
fn learner(overrides: &[&str], dir: &std::path::Path) -> (Learner, Orders, usize) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs/maze2d-smoke.toml");
    let mut overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    // The world's data files stay where the config is (as `sisl run` records it).
    let configs = std::fs::canonicalize(path.parent().unwrap()).unwrap();
    overrides.push(format!("base_dir={:?}", configs.display().to_string()));
    let config = sisl_config::Config::load_with_overrides(&path, &overrides).unwrap();
    std::fs::write(dir.join("config.toml"), &config.text).unwrap();
    let setup = RoleSetup::load(&dir.join("config.toml"), "clocktest").unwrap();
    let (config, dims) = (setup.config, setup.dims);
    let skills = config.skills.model.clone().for_dims(dims.state, dims.action).init(&config.run.device.training());
    let orders = Orders::default();
    let io = FakeActors { dims, policy_version: 0, flat_version: 0, skill_version: 1, orders: orders.clone() };
    let mut returns = std::fs::File::create(dir.join("returns.csv")).unwrap();
    std::io::Write::write_all(&mut returns, b"phase,iteration,task,return,success,policy\n").unwrap();
    let test_tasks = setup.world.num_tasks(TaskSet::Test);
    let l = Learner::new(LearnerSetup {
        train_tasks: setup.world.num_tasks(TaskSet::Train),
        skills,
        skill_version: 1,
        io: Box::new(io),
        actors: 1,
        run_dir: dir.to_path_buf(),
        metrics: MetricsCsv::create(&dir.join("metrics.csv"), &columns()).unwrap(),
        returns,
        config,
        dims,
    });
    (l, orders, test_tasks)
}

/// The metrics rows without the timing columns.
fn untimed(dir: &std::path::Path) -> Vec<(String, Vec<u64>)> {
    let m = read_labeled(&dir.join("metrics.csv")).unwrap();
    let timing: Vec<usize> = m.header.iter().enumerate().filter(|(_, h)| h.ends_with("_s")).map(|(i, _)| i).collect();
    m.rows
        .iter()
        .map(|(p, v)| (p.clone(), v.iter().enumerate().filter(|(i, _)| !timing.contains(i)).map(|(_, x)| x.to_bits()).collect()))
        .collect()
}

#[test]
fn a_simpl_iteration_orders_collects_in_id_order_updates_and_logs_then_meta_test_runs() {
    let _one = ONE_LEARNER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let (mut l, orders, test_tasks) = learner(&[], dir.path());
    l.connect_actors(1).unwrap();
    l.train_iteration().unwrap();
    l.train_iteration().unwrap();
    {
        let orders = orders.borrow();
        assert_eq!(orders.len(), 2);
        for (i, o) in orders.iter().enumerate() {
            assert_eq!(o.iteration as usize, i + 1);
            // 4 tasks per iteration, a prior-e and a posterior-e episode each, in task order.
            assert_eq!(o.episodes.len(), 8);
            assert!(o.episodes.iter().all(|e| e.policy == PolicyKind::High && e.task_set == EpisodeSet::Train));
            let tasks: Vec<u32> = o.episodes.iter().map(|e| e.task).collect();
            assert!(tasks.windows(2).all(|w| w[0] <= w[1]) && tasks.chunks(2).all(|p| p[0] == p[1]), "{tasks:?}");
        }
        let ids: BTreeSet<u64> = orders.iter().flat_map(|o| o.episodes.iter().map(|e| e.episode)).collect();
        assert_eq!(ids, (1..=16).collect());
    }
    assert_eq!((l.clock.iteration, l.clock.episodes), (2, 16));
    let m = read_labeled(&dir.path().join("metrics.csv")).unwrap();
    let updates: f64 = m.series("train", "updates").iter().sum();
    assert!(updates >= 2.0 && l.clock.updates as f64 == updates, "{updates} updates logged, {} done", l.clock.updates);
    assert!(m.series("train", "critic_loss").iter().all(|v| v.is_finite()));
    assert!(m.series("train", "return_imp").iter().all(|v| v.is_nan()), "no flat policy in SiMPL");
    // Even tasks succeed in the fake: the logged return is their share.
    let o = orders.borrow()[1].clone();
    let share = o.episodes.iter().filter(|e| e.task.is_multiple_of(2)).count() as f64 / o.episodes.len() as f64;
    assert_eq!(m.series("train", "return")[1], share);

    let outcome = l.meta_test(test_tasks).unwrap();
    let m = read_labeled(&dir.path().join("metrics.csv")).unwrap();
    assert_eq!((m.labelled("context").count(), m.labelled("test").count(), m.labelled("eval").count()), (1, 3, 1));
    // Test tasks 0 and 2 of 3 succeed.
    assert!((outcome.final_return - 2.0 / 3.0).abs() < 1e-9, "{outcome:?}");
    let test_orders: Vec<WorkOrder> = orders.borrow()[2..].to_vec();
    assert!(test_orders.iter().flat_map(|o| &o.episodes).all(|e| e.task_set == EpisodeSet::Test));
}

#[test]
fn the_same_seed_gives_the_same_orders_and_metrics_and_sisl_splits_its_tasks() {
    let _one = ONE_LEARNER.lock().unwrap_or_else(|e| e.into_inner());
    let run = |overrides: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let (mut l, orders, _) = learner(overrides, dir.path());
        l.connect_actors(1).unwrap();
        l.train_iteration().unwrap();
        l.train_iteration().unwrap();
        let orders = orders.borrow().clone();
        (orders, untimed(dir.path()), dir)
    };
    let (a, ma, _da) = run(&[]);
    let (b, mb, _db) = run(&[]);
    assert_eq!(a, b, "orders: episodes, seeds and latents");
    assert_eq!(ma, mb, "metrics rows, timing columns aside");
    let (c, _, _) = run(&["run.seed=5"]);
    assert_ne!(a, c, "another seed, other draws");

    // SISL's fairness rule: of 4 tasks, 2 run π_h (two episodes each), 2 run π_imp (one each).
    let (sisl, m, dir) = run(&["run.algo=\"sisl\"", "sisl.online_start=\"empty\""]);
    for o in &sisl {
        let flat: Vec<_> = o.episodes.iter().filter(|e| e.policy == PolicyKind::Flat).collect();
        assert_eq!((o.episodes.len(), flat.len()), (6, 2));
        assert!(o.flat_version > 0, "π_imp was published before the order");
    }
    let rows = read_labeled(&dir.path().join("metrics.csv")).unwrap();
    assert!(rows.series("train", "imp_updates").iter().all(|v| *v >= 1.0), "π_imp trained every iteration");
    assert!(rows.series("train", "online_size").iter().all(|v| v.is_finite()));
    assert_eq!(m.len(), 2);
    // K_iter = 2: the refresh after iteration 2 swapped in skill version 2.
    assert_eq!(rows.series("train", "skill_version"), [1.0, 1.0]);
    assert_eq!(sisl[1].skill_version, 1);
}

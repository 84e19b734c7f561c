//! The clock in-process: a fake transport plays the actors (`fake_actors`: a deterministic synthetic episode per order), so an iteration, its orders, buffers, updates and metrics rows, and meta-test are tested without iceoryx2 or other processes.
//!
//! Its own test binary: burn's device random stream is the process's, and the unit tests of the
//! learner draw from it on other threads.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test

mod fake_actors;

use std::collections::BTreeSet;
use std::path::PathBuf;

use sisl_config::metrics_csv::{MetricsCsv, read_labeled};
use sisl_config::role::RoleSetup;
use sisl_envs::TaskSet;
use sisl_protocol::{EpisodeSet, PolicyKind, WorkOrder};

use fake_actors::{FakeActors, Orders};
use sisl_learner::report::columns;
use sisl_learner::{Learner, LearnerSetup};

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
        test_goals: (0..test_tasks).filter_map(|t| setup.world.goal(TaskSet::Test, t).unwrap()).collect(),
        skills,
        skill_version: 1,
        io: Box::new(io),
        actors: 1,
        run_dir: dir.to_path_buf(),
        pass: sisl_config::run_dir::Pass::Run,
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
    // The two iterations' orders, then the refresh's warm-up (tested below).
    assert_eq!(sisl.len(), 3);
    for o in &sisl[..2] {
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

/// Two SISL iterations (K_iter = 2 in the smoke preset: the refresh follows the second) with `overrides`.
fn sisl_run(overrides: &[&str]) -> (Orders, sisl_config::metrics_csv::LabeledRows, Learner, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let mut all = vec!["run.algo=\"sisl\"", "sisl.online_start=\"empty\""];
    all.extend_from_slice(overrides);
    let (mut l, orders, _) = learner(&all, dir.path());
    l.connect_actors(1).unwrap();
    l.train_iteration().unwrap();
    l.train_iteration().unwrap();
    let rows = read_labeled(&dir.path().join("metrics.csv")).unwrap();
    (orders, rows, l, dir)
}

#[test]
fn sisl_offers_posterior_and_imp_episodes_to_b_on_budgets_by_pi_h_and_replays_b_on_in_pi_imp() {
    let _one = ONE_LEARNER.lock().unwrap_or_else(|e| e.into_inner());
    let (orders, rows, l, _dir) = sisl_run(&[]);
    let orders = orders.borrow().clone();
    // Per π_h task a prior-e then a posterior-e episode, then the π_imp ones: only the prior-e
    // episodes stay out of B_on (the intake of Algorithm 1).
    for o in &orders[..2] {
        let online: Vec<bool> = o.episodes.iter().map(|e| e.online).collect();
        assert_eq!(online, [false, true, false, true, true, true], "{:?}", o.episodes);
    }
    // The paper's budget: π_imp and R̂ take π_h's updates, and the next order carries them as
    // the refinement's steps (the first order, before any budget is earned, the configured 20).
    let (updates, imp, reward) =
        (rows.series("train", "updates"), rows.series("train", "imp_updates"), rows.series("train", "reward_updates"));
    assert_eq!(imp, updates);
    assert_eq!(reward[1], updates[1]);
    assert_eq!(reward[0], updates[0] + 50.0, "R̂'s pre-training (50 in the smoke preset) comes first");
    assert_eq!(rows.series("train", "refine_steps"), updates);
    assert_eq!((orders[0].refine_steps, orders[1].refine_steps), (20, updates[0] as u32));
    // Even tasks succeed in the fake: after the first iteration B_on holds online successes and
    // π_imp's second update draws from it; the online return is the successes' share.
    let share = rows.series("train", "imp_online_share");
    assert!(share[1] > 0.0 && share[1] < 1.0, "{share:?}");
    assert!(rows.series("train", "online_return").iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(rows.series("train", "online_length")[1] > 0.0);
    // B_on started empty here: every transition it holds is an online one.
    assert_eq!(rows.series("train", "online_fraction"), [1.0, 1.0]);
    // After the second iteration: the refresh, then the warm-up, one posterior episode per
    // training task, none offered to B_on, under the refined skills.
    assert_eq!(orders.len(), 3);
    let warm = &orders[2];
    assert_eq!((warm.iteration, warm.episodes.len()), (2, l.clock.train_tasks));
    assert!(warm.episodes.iter().all(|e| e.policy == PolicyKind::High && !e.online && e.task_set == EpisodeSet::Train));
    assert_eq!(warm.skill_version, 2);
    let logged: f64 = updates.iter().sum();
    assert!(l.clock.updates as f64 > logged, "the warm-up's updates: {} done, {logged} logged", l.clock.updates);

    // Each switch changes what it names.
    let (_, fixed, _, _d) = sisl_run(&["sisl.budget=\"fixed\"", "sisl.refresh_warmup=false"]);
    assert_ne!(fixed.series("train", "imp_updates"), fixed.series("train", "updates"));
    assert_eq!(fixed.series("train", "refine_steps"), [20.0, 20.0]);
    assert_eq!(fixed.series("train", "reward_updates")[1], 4.0, "reward_updates of the smoke preset");
    let (_, release, _, _d) = sisl_run(&["sisl.budget=\"release\"", "sisl.refresh_warmup=false"]);
    // 5 · ⌊(π_imp + posterior transitions) / H / tasks_per_update⌋: 2 π_imp + 2 posterior
    // episodes of 20 steps, H = 10, 2 tasks per update: 5 · ⌊80 / 10 / 2⌋ = 20.
    assert_eq!(release.series("train", "imp_updates"), [20.0, 20.0]);
    let (_, no_replay, _, _d) = sisl_run(&["sisl.imp.replay_online=false", "sisl.refresh_warmup=false"]);
    assert_eq!(no_replay.series("train", "imp_online_share"), [0.0, 0.0]);
    let (all_orders, _, _, _d) = sisl_run(&["sisl.online_intake=\"all\"", "sisl.refresh_warmup=false"]);
    let all_orders = all_orders.borrow();
    assert!(all_orders.iter().flat_map(|o| &o.episodes).all(|e| e.online));
    assert_eq!(all_orders.len(), 2, "no warm-up order");
}

#[test]
fn a_sisl_refresh_keeps_pi_h_buffers_unless_told_and_meta_test_scores_at_the_mean_skill() {
    let _one = ONE_LEARNER.lock().unwrap_or_else(|e| e.into_inner());
    let buffers = |d: &tempfile::TempDir| std::fs::metadata(d.path().join("checkpoints/learner/buffers.bin")).unwrap().len();
    // Without the warm-up, the checkpoint after the refresh holds π_h's buffers as they were, or
    // empty RL buffers (the encoder's stay) when a refresh clears them.
    let (_, _, _, kept) = sisl_run(&["sisl.refresh_warmup=false"]);
    let (_, _, _, cleared) = sisl_run(&["sisl.refresh_warmup=false", "sisl.refresh_keeps_buffers=false"]);
    assert!(buffers(&kept) > buffers(&cleared), "{} vs {}", buffers(&kept), buffers(&cleared));

    let (orders, _, mut l, dir) = sisl_run(&[]);
    let before = orders.borrow().len();
    let outcome = l.meta_test(3).unwrap();
    let m = read_labeled(&dir.path().join("metrics.csv")).unwrap();
    // 3 fine-tuning iterations in the smoke preset, each followed by its mean-skill episodes.
    let counts = ["test", "test_mean", "eval", "eval_mean"].map(|p| m.labelled(p).count());
    assert_eq!(counts, [3, 3, 1, 1]);
    // Context episodes, then per iteration a sampled order and a mean-skill one, then the two
    // final evaluations; the mean-skill orders sample nothing.
    let test_orders = orders.borrow()[before..].to_vec();
    assert_eq!(test_orders.len(), 1 + 2 * 3 + 2);
    let sampled: Vec<bool> = test_orders[1..].iter().map(|o| o.episodes.iter().all(|e| e.stochastic)).collect();
    assert_eq!(sampled, [true, false, true, false, true, false, true, false]);
    assert!(test_orders[1..].iter().all(|o| o.episodes.iter().all(|e| e.stochastic) || o.episodes.iter().all(|e| !e.stochastic)));
    let (eval, mean) = (outcome.eval.unwrap(), outcome.eval_mean.unwrap());
    assert_eq!((eval.episodes, mean.episodes), (6, 6), "eval_episodes = 2 per task");
    // Each final pass recorded its first episode of every task, observations and outcome.
    for pass in ["eval", "eval_mean"] {
        let rec = sisl_envs::dataset::RecordedEpisodes::read(&dir.path().join(format!("episodes/{pass}.npz"))).unwrap();
        assert_eq!((rec.world.as_str(), rec.pass.as_str(), rec.algo.as_str(), rec.iteration), ("maze2d", pass, "sisl", 3));
        let tasks: Vec<usize> = rec.episodes.iter().map(|(info, _)| info.task).collect();
        assert_eq!(tasks, [0, 1, 2]);
        for (info, obs) in &rec.episodes {
            assert_eq!(
                (info.steps, info.success, info.ret),
                (2 * l.clock.dims.horizon, info.task % 2 == 0, if info.task % 2 == 0 { 1.0 } else { 0.0 })
            );
            assert_eq!(obs.len(), (info.steps + 1) * rec.obs_dim);
            assert!(obs.iter().all(|x| (-1.0..1.0).contains(x)) && obs.iter().any(|x| *x != 0.0), "the actors' states");
        }
    }
    assert!(!dir.path().join("episodes/test_mean.npz").exists(), "fine-tuning passes are not recorded");
    // Without it, none; and the sampled episodes (context, fine-tuning, final) are the same ones:
    // the mean-skill episodes draw their seeds from a stream of their own.
    let (orders, _, mut l, _dir) = sisl_run(&["meta_test.deterministic_eval=false"]);
    let before = orders.borrow().len();
    assert!(l.meta_test(3).unwrap().eval_mean.is_none());
    let without = orders.borrow()[before..].to_vec();
    assert!(without.iter().flat_map(|o| &o.episodes).all(|e| e.stochastic));
    let seeds = |o: &[&WorkOrder]| -> Vec<u64> { o.iter().flat_map(|o| o.episodes.iter().map(|e| e.seed)).collect() };
    let sampled_with: Vec<&WorkOrder> = test_orders.iter().filter(|o| o.episodes.iter().all(|e| e.stochastic)).collect();
    assert_eq!(seeds(&sampled_with), seeds(&without.iter().collect::<Vec<_>>()));
}

#[test]
fn the_release_settings_of_the_encoder_rnd_and_activations_change_what_they_name() {
    let _one = ONE_LEARNER.lock().unwrap_or_else(|e| e.into_inner());
    let file = |d: &tempfile::TempDir, name: &str| d.path().join("checkpoints/learner").join(name);
    // Finite numbers only: a NaN would make every comparison below unequal.
    let series = |rows: &sisl_config::metrics_csv::LabeledRows, name: &str| -> Vec<f64> {
        let v = rows.series("train", name);
        assert!(v.iter().all(|x| x.is_finite()), "{name}: {v:?}");
        v
    };
    let (_, base, l, release) = sisl_run(&[]);
    // β_e: one per training task (the release) in the checkpoint, or one for all of them.
    let betas = |d: &tempfile::TempDir| -> usize {
        let state: serde_json::Value = serde_json::from_slice(&std::fs::read(file(d, "state.json")).unwrap()).unwrap();
        state["beta"].as_array().expect("β_e is a list").len()
    };
    let (_, _, _, shared) = sisl_run(&["high_level.encoder_kl_per_task=false"]);
    assert_eq!((betas(&release), betas(&shared)), (l.clock.train_tasks, 1));
    // RND per task: its networks see s′ normalised per task ⊕ the task one-hot, so they are wider
    // than the unconditioned ones on s′ alone; the bonus differs.
    let (_, plain, _, plain_dir) = sisl_run(&["sisl.imp.rnd.per_task=false"]);
    let size = |d: &tempfile::TempDir| std::fs::metadata(file(d, "imp-rnd.bpk")).unwrap().len();
    assert!(size(&release) > size(&plain_dir), "{} vs {}", size(&release), size(&plain_dir));
    assert_ne!(series(&base, "intrinsic_reward"), series(&plain, "intrinsic_reward"));
    // The predictor trains on its first batch and then every 2,000th (none more in two
    // iterations): its weights are those of one step, unlike a predictor trained every update.
    let (_, every, _, every_dir) = sisl_run(&["sisl.imp.rnd.train_every=1"]);
    assert_ne!(std::fs::read(file(&release, "imp-rnd.bpk")).unwrap(), std::fs::read(file(&every_dir, "imp-rnd.bpk")).unwrap());
    assert_ne!(series(&base, "rnd_loss"), series(&every, "rnd_loss"));
    // The bonus from the pass without dropout: another bonus, the same predictor's loss.
    let (_, no_dropout, _, _d) = sisl_run(&["sisl.imp.rnd.bonus_dropout=false"]);
    assert_ne!(series(&base, "intrinsic_reward"), series(&no_dropout, "intrinsic_reward"));
    // ReLU (the release) or LeakyReLU, network by network: the same shapes, other values.
    let (_, leaky, _, leaky_dir) = sisl_run(&["high_level.net.activation=\"leaky_relu\""]);
    assert_eq!(size(&release), size(&leaky_dir));
    assert_ne!(series(&base, "q_mean"), series(&leaky, "q_mean"));
    for (key, column) in [
        ("high_level.encoder.activation", "encoder_kl"),
        ("sisl.imp.net.activation", "imp_critic_loss"),
        ("sisl.reward_model.activation", "reward_mse"),
        ("sisl.imp.rnd.activation", "intrinsic_reward"),
    ] {
        let (_, leaky, _, _d) = sisl_run(&[&format!("{key}=\"leaky_relu\"")]);
        assert_ne!(series(&base, column), series(&leaky, column), "{key}");
    }
    // A rollout's posterior latent from a random context (the release) or the newest one: the
    // second iteration's latents differ (the first encodes nothing: no context yet).
    let (sampled, _, _, _d) = sisl_run(&[]);
    let (newest, _, _, _d) = sisl_run(&["high_level.rollout_context=\"newest\""]);
    let latents = |o: &Orders, k: usize| -> Vec<Vec<f32>> { o.borrow()[k].episodes.iter().map(|e| e.latent.clone()).collect() };
    assert_eq!(latents(&sampled, 0), latents(&newest, 0));
    assert_ne!(latents(&sampled, 1), latents(&newest, 1));
}

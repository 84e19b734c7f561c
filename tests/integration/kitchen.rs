//! Kitchen end to end with the real binaries: a dataset from the scripted oracle with the simulator's true states beside the observations, a smoke SiMPL and SISL run with a recorded episode drawn, an oracle episode's picture, and its bad input.

use sisl_envs::dataset::OfflineDataset;

use crate::support::{config, dataset_refuses, entries, oracle_episode_strip, run, simpl_and_sisl_smoke, stderr, write_file};

#[test]
fn a_kitchen_dataset_holds_the_true_states_beside_the_noisy_observations() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("kitchen.npz");
    let cfg = config("kitchen-smoke.toml");
    let o = run(&["dataset", cfg.to_str().unwrap(), "--noise", "0.05", "--transitions", "1500", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ds = OfflineDataset::read_npz(&out).unwrap();
    assert_eq!((ds.len(), ds.obs_dim, ds.act_dim), (1500, 60, 9));
    assert_eq!(ds.metadata["world"], "kitchen");
    assert_eq!(ds.metadata["noise"]["sigma"], 0.05);
    assert_eq!(ds.metadata["offline_pairs"], 25);
    // D4RL's infos: qpos (30) and qvel (29) at each row's observation, float64.
    let st = ds.states.as_ref().expect("the kitchen stores its simulator states");
    assert_eq!((st.nq, st.nv, st.qpos.len(), st.qvel.len()), (30, 29, 1500 * 30, 1500 * 29));
    // Each episode starts at D4RL's fixed reset, at rest; its observation is that plus the noise.
    for ep in ds.episodes() {
        let row = ep.start;
        let q = &st.qpos[row * 30..(row + 1) * 30];
        assert!((q[1] - -1.76848573).abs() < 1e-6 && (q[25] - 1.61944683).abs() < 1e-6, "episode at row {row} starts at {q:?}");
        assert!(st.qvel[row * 29..(row + 1) * 29].iter().all(|v| *v == 0.0));
        let obs = &ds.observations[row * 60..row * 60 + 30];
        assert!(obs.iter().zip(q).all(|(o, q)| (*o as f64 - q).abs() <= 0.0101), "noise within D4RL's amplitudes");
        assert!(obs[..9].iter().zip(q).any(|(o, q)| (*o as f64 - q).abs() > 1e-3), "the observation is noisy");
    }
    // The goal half is SiMPL's constant one.
    assert!(ds.observations.chunks(60).all(|o| o[30 + 22] == -0.75 && o[30 + 11] == -0.88));
    assert!(ds.actions.iter().all(|a| (-1.0..=1.0).contains(a)));
    assert_eq!(entries(dir.path()), vec!["kitchen.npz"]);
    // An AntMaze config refuses it.
    let ant = config("antmaze-smoke.toml");
    let o = run(&["skills", ant.to_str().unwrap(), "--dataset", out.to_str().unwrap(), "--out", dir.path().join("s").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is of world 'kitchen', the config is for 'antmaze'"), "{}", stderr(&o));
}

#[test]
fn simpl_and_sisl_run_end_to_end_on_the_kitchen() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = simpl_and_sisl_smoke(tmp.path(), &config("kitchen-smoke.toml"), "kitchen", 60, 4.0);
    // A recorded test episode of the final policy drawn as a strip of frames.
    let (algo, run_dir) = &runs[1];
    let rec = sisl_envs::dataset::RecordedEpisodes::read(&run_dir.join("episodes/eval_mean.npz")).unwrap();
    let task = rec.episodes[0].0.task.to_string();
    let png = tmp.path().join("recorded.png");
    let o = run(&["episode", "--run", run_dir.to_str().unwrap(), "--task", &task, "--frames", "4", "--out", png.to_str().unwrap()]);
    assert!(o.status.success(), "{algo}: {}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("kitchen {algo}, final policy at each skill's mean, test task {task}")));
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "the arm drawn, {} bytes", bytes.len());
    crate::analyses::draw_the_hand_paths(tmp.path());
    crate::analyses::draw_the_analyses(&runs[1].1, Some(&runs[0].1));
}

#[test]
fn an_oracle_episode_is_drawn_as_a_strip_of_the_arm() {
    let out = oracle_episode_strip("kitchen-smoke.toml", &["--task", "5", "--noise", "0.05"], "the arm");
    assert!(out.contains("kitchen oracle, offline task 5") && out.contains(" of 4 after 60 steps"), "{out}");
}

#[test]
fn bad_kitchen_input_gets_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| write_file(dir.path(), name, text);
    let configs = config("kitchen.toml").parent().unwrap().to_path_buf();
    let base = format!("world = \"kitchen\"\nbase_dir = \"{}\"\n[dataset]\ntransitions = 100\n", configs.display());
    let header = "subtask1,subtask2,subtask3,subtask4\n";
    let toaster = write("toaster.csv", &format!("{header}microwave,toaster,kettle,light switch\n"));
    let twice = write("twice.csv", &format!("{header}microwave,kettle,microwave,light switch\n"));
    let cases = [
        ("substeps.toml", format!("{base}[kitchen]\nsubsteps = 0\n"), "kitchen.substeps".to_string()),
        ("iterations.toml", format!("{base}[kitchen]\nsolver_iterations = 0\n"), "kitchen.solver_iterations".into()),
        ("unknown.toml", format!("{base}[kitchen]\noffline_tasks = \"{}\"\n", toaster.display()), "unknown subtask 'toaster'".into()),
        ("twice.toml", format!("{base}[kitchen]\ntrain_tasks = \"{}\"\n", twice.display()), "subtask 'microwave' appears twice".into()),
        (
            "grasp.toml",
            format!("{base}[kitchen.grasp_assist]\nclose_below = 0.03\nopen_above = 0.02\nradius = 0.04\n"),
            "kitchen.grasp_assist".into(),
        ),
        (
            "section.toml",
            "world = \"antmaze\"\n[kitchen]\nmax_steps = 5\n[dataset]\ntransitions = 100\n".to_string(),
            "section [kitchen] does not apply".into(),
        ),
    ];
    dataset_refuses(dir.path(), &cases);
}

//! Office end to end with the real binaries: a dataset from the scripted expert (with the episodes it re-collected counted), a smoke SiMPL and SISL run with a recorded episode drawn and the analyses' pictures, an expert episode's picture, and its bad input.

use sisl_envs::dataset::OfflineDataset;

use crate::support::{config, dataset_refuses, entries, oracle_episode_strip, run, simpl_and_sisl_smoke, stderr, write_file};

#[test]
fn an_office_dataset_from_the_expert() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("office.npz");
    let cfg = config("office.toml");
    let o = run(&["dataset", cfg.to_str().unwrap(), "--preset", "expert", "--transitions", "3000", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ds = OfflineDataset::read_npz(&out).unwrap();
    assert_eq!((ds.len(), ds.obs_dim, ds.act_dim), (3000, 76, 8));
    assert_eq!(ds.metadata["world"], "office");
    assert_eq!(ds.metadata["noise"]["sigma"], 0.05);
    assert_eq!(ds.metadata["offline_pairs"], 50);
    assert!(ds.metadata["oracle"]["discarded"].is_u64(), "the re-collected episodes are counted: {}", ds.metadata["oracle"]);
    assert!(ds.states.is_none(), "the office's observation is its state record");
    // Each episode starts with the arm at its reset pose, the gripper open, the drawer closed, the
    // objects on the desk.
    for ep in ds.episodes() {
        let o = &ds.observations[ep.start * 76..(ep.start + 1) * 76];
        assert!((o[52] - 0.6).abs() < 1e-3 && (o[54] + 0.173).abs() < 1e-3 && o[61] == 1.0, "reset pose: {:?}", &o[52..62]);
        assert!((o[49] - 0.22).abs() < 1e-3, "the drawer closed");
        assert!((0..7).all(|i| o[7 * i + 2] < -0.35), "the objects on the desk");
    }
    assert!(ds.actions.iter().all(|a| (-1.0..=1.0).contains(a)));
    assert_eq!(entries(dir.path()), vec!["office.npz"]);
    // A Kitchen config refuses it.
    let kitchen = config("kitchen-smoke.toml");
    let o =
        run(&["skills", kitchen.to_str().unwrap(), "--dataset", out.to_str().unwrap(), "--out", dir.path().join("s").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is of world 'office', the config is for 'kitchen'"), "{}", stderr(&o));
}

#[test]
fn simpl_and_sisl_run_end_to_end_on_the_office() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = simpl_and_sisl_smoke(tmp.path(), &config("office-smoke.toml"), "office", 76, 8.0);
    let (algo, run_dir) = &runs[1];
    let rec = sisl_envs::dataset::RecordedEpisodes::read(&run_dir.join("episodes/eval_mean.npz")).unwrap();
    let task = rec.episodes[0].0.task.to_string();
    let png = tmp.path().join("recorded.png");
    let o = run(&["episode", "--run", run_dir.to_str().unwrap(), "--task", &task, "--frames", "4", "--out", png.to_str().unwrap()]);
    assert!(o.status.success(), "{algo}: {}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("office {algo}, final policy at each skill's mean, test task {task}")));
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "the desk drawn, {} bytes", bytes.len());
    crate::analyses::draw_the_hand_paths(tmp.path());
    crate::analyses::draw_the_analyses(&runs[1].1, Some(&runs[0].1));
}

#[test]
fn an_expert_episode_is_drawn_as_a_strip_of_the_desk() {
    let out = oracle_episode_strip("office.toml", &["--task", "0"], "the desk");
    assert!(out.contains("office oracle, offline task 0") && out.contains("return 8 of 8"), "{out}");
}

#[test]
fn bad_office_input_gets_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| write_file(dir.path(), name, text);
    let configs = config("office.toml").parent().unwrap().to_path_buf();
    let base = format!("world = \"office\"\nbase_dir = \"{}\"\n[dataset]\ntransitions = 100\n", configs.display());
    let header = "subtask1,subtask2,subtask3\n";
    let stapler = write("stapler.csv", &format!("{header}stapler:tray,shed1:container,pepsi1:drawer\n"));
    let twice = write("twice.csv", &format!("{header}eraser1:tray,eraser1:container,pepsi1:drawer\n"));
    let drawers = write("drawers.csv", &format!("{header}eraser1:drawer,shed1:drawer,pepsi1:tray\n"));
    let cases = [
        ("substeps.toml", format!("{base}[office]\nsubsteps = 0\n"), "office.substeps".to_string()),
        ("unknown.toml", format!("{base}[office]\noffline_tasks = \"{}\"\n", stapler.display()), "unknown object 'stapler'".into()),
        ("twice.toml", format!("{base}[office]\ntrain_tasks = \"{}\"\n", twice.display()), "object 'eraser1' appears twice".into()),
        ("drawers.toml", format!("{base}[office]\ntest_tasks = \"{}\"\n", drawers.display()), "more than one drawer subtask".into()),
        ("gain.toml", format!("{base}[office]\ntracking_gain = 1.5\n"), "office.tracking_gain".into()),
        (
            "section.toml",
            "world = \"kitchen\"\n[office]\nmax_steps = 5\n[dataset]\ntransitions = 100\n".to_string(),
            "section [office] does not apply".into(),
        ),
    ];
    dataset_refuses(dir.path(), &cases);
}

//! AntMaze end to end with the real binaries: its dataset round trip, a smoke SiMPL and SISL run on the ant with their recorded test episodes drawn, an oracle episode picture, and its bad input.

use sisl_envs::dataset::OfflineDataset;

use crate::support::{config, dataset_refuses, entries, oracle_episode_strip, run, simpl_and_sisl_smoke, stderr, write_file};

#[test]
fn an_antmaze_dataset_round_trips_with_the_oracles_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ant.npz");
    let cfg = config("antmaze.toml");
    let o = run(&["dataset", cfg.to_str().unwrap(), "--preset", "expert", "--transitions", "3000", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let ds = OfflineDataset::read_npz(&out).unwrap();
    assert_eq!((ds.len(), ds.obs_dim, ds.act_dim), (3000, 29, 8));
    assert_eq!(ds.metadata["world"], "antmaze");
    assert_eq!(ds.metadata["noise"]["sigma"], 0.1);
    assert!(ds.metadata["oracle"]["mean_episode_length"].is_number());
    // 50 pairs × 60 steps: every pair's budget ends before a 1000-step episode can.
    assert_eq!(ds.episodes().len(), 50);
    // The torso starts within the reset noise of its pair's start cell and stays on its feet.
    let first = &ds.observations[..29];
    assert!((0.65..=0.85).contains(&first[2]), "torso z {}", first[2]);
    assert!(ds.actions.iter().all(|a| (-1.0..=1.0).contains(a)));
    assert_eq!(entries(dir.path()), vec!["ant.npz"]);
    // A Maze2D config refuses it.
    let maze = config("maze2d-smoke.toml");
    let o = run(&["skills", maze.to_str().unwrap(), "--dataset", out.to_str().unwrap(), "--out", dir.path().join("s").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is of world 'antmaze', the config is for 'maze2d'"), "{}", stderr(&o));
}

#[test]
fn simpl_and_sisl_run_end_to_end_on_the_ant() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = simpl_and_sisl_smoke(tmp.path(), &config("antmaze-smoke.toml"), "antmaze", 29, 1.0);
    crate::analyses::draw_the_analyses(&runs[1].1, Some(&runs[0].1));
    for (algo, run_dir) in runs {
        // The final policy's test episodes were recorded, drawn on the maze, and one can be drawn alone.
        let rec = sisl_envs::dataset::RecordedEpisodes::read(&run_dir.join("episodes/eval_mean.npz")).unwrap();
        assert!(run_dir.join("plots/test-paths.png").exists(), "{algo}: the test paths drawn");
        let task = rec.episodes[0].0.task.to_string();
        let png = tmp.path().join(format!("{algo}.png"));
        let o = run(&["episode", "--run", run_dir.to_str().unwrap(), "--task", &task, "--out", png.to_str().unwrap()]);
        assert!(o.status.success(), "{algo}: {}", stderr(&o));
        assert!(
            String::from_utf8_lossy(&o.stdout).contains(&format!("antmaze {algo}, final policy at each skill's mean, test task {task}"))
        );
        let bytes = std::fs::read(&png).unwrap();
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 20_000, "{algo}: the ant drawn, {} bytes", bytes.len());
        if algo == "simpl" {
            let bad = [(vec!["--pass", "later"], "--pass must be eval or eval_mean"), (vec!["--task", "99"], "--task 99 is out of range")];
            for (extra, needle) in bad {
                let out = tmp.path().join("bad.png");
                let mut args = vec!["episode", "--run", run_dir.to_str().unwrap(), "--out", out.to_str().unwrap()];
                args.extend(extra);
                let o = run(&args);
                assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(&o));
                assert!(stderr(&o).contains(needle) && stderr(&o).trim().lines().count() == 1, "{}", stderr(&o));
                assert!(!out.exists());
            }
            let o = run(&["episode", "--run", tmp.path().to_str().unwrap(), "--out", png.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(2));
            assert!(stderr(&o).contains("not a run directory"), "{}", stderr(&o));
        }
    }
}

#[test]
fn an_oracle_episode_is_drawn_with_the_ants_bodies() {
    let out = oracle_episode_strip("antmaze.toml", &["--task", "3", "--noise", "0.1"], "pictures");
    assert!(out.contains("reached the goal") || out.contains("timed out"), "{out}");
}

#[test]
fn bad_antmaze_input_gets_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| write_file(dir.path(), name, text);
    let configs = config("antmaze.toml").parent().unwrap().to_path_buf();
    let base = format!("world = \"antmaze\"\nbase_dir = \"{}\"\n[dataset]\ntransitions = 100\n", configs.display());
    let cases = [
        ("substeps.toml", format!("{base}[antmaze.physics]\nsubsteps = 0\n"), "antmaze.physics.substeps".to_string()),
        ("start.toml", format!("{base}[antmaze]\nstart = [0, 0]\n"), "antmaze.start".into()),
        (
            "goal.toml",
            format!("{base}[antmaze]\ntrain_goals = \"{}\"\n", write("wall.csv", "row,col\n2,3\n").display()),
            "not a free cell".into(),
        ),
        (
            "section.toml",
            "world = \"maze2d\"\n[antmaze]\nmax_steps = 5\n[dataset]\ntransitions = 100\n".to_string(),
            "section [antmaze] does not apply".into(),
        ),
    ];
    dataset_refuses(dir.path(), &cases);
}

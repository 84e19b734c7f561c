//! Bad input to `sisl dataset`: each gets one line naming the problem, exit code 2, and no file.

use std::path::Path;

use sisl_envs::dataset::OfflineDataset;

use crate::support::{config, entries, run, stderr};

/// Runs `sisl dataset` writing into a fresh directory; asserts exit 2, one stderr line containing `needle`, and no file.
fn rejects(config_path: &Path, extra: &[&str], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.npz");
    let mut args = vec!["dataset", config_path.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{extra:?}: expected exit 2, stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{extra:?}: one line expected, got: {err}");
    assert!(err.contains(needle), "{extra:?}: '{needle}' not in: {err}");
    assert!(entries(dir.path()).is_empty(), "{extra:?}: left {:?}", entries(dir.path()));
}

/// A copy of the shipped config with `edit` applied, in a temp dir beside a copy of its data.
fn edited_config(edit: impl Fn(String) -> String) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("maze2d");
    std::fs::create_dir(&data).unwrap();
    for f in std::fs::read_dir(config("maze2d")).unwrap() {
        let f = f.unwrap();
        std::fs::copy(f.path(), data.join(f.file_name())).unwrap();
    }
    let text = std::fs::read_to_string(config("maze2d.toml")).unwrap();
    let path = dir.path().join("maze2d.toml");
    std::fs::write(&path, edit(text)).unwrap();
    (dir, path)
}

#[test]
fn bad_flags_are_rejected() {
    let cfg = config("maze2d.toml");
    rejects(&cfg, &["--noise", "-0.5"], "--noise must be a number >= 0");
    rejects(&cfg, &["--inject", "1.5"], "--inject must be a probability in [0, 1]");
    rejects(&cfg, &["--inject", "-0.1"], "--inject must be a probability in [0, 1]");
    rejects(&cfg, &["--noise", "0.5", "--transitions", "0"], "--transitions must be at least 1");
    rejects(&cfg, &["--noise", "0.5", "--threads", "0"], "--threads must be at least 1");
    rejects(&cfg, &["--noise", "abc"], "invalid value 'abc'");
    rejects(&cfg, &["--noise", "0.5", "--inject", "0.5"], "cannot be used with");
    rejects(&cfg, &["--expert-prefix", "-1"], "--expert-prefix must be a number >= 0");
    rejects(&cfg, &["--inject", "0.5", "--expert-prefix", "0.1"], "cannot be used with");
    rejects(&cfg, &[], "choose the noise");
    rejects(&cfg, &["--preset", "nope"], "unknown preset 'nope'");
}

#[test]
fn bad_configs_are_rejected() {
    rejects(Path::new("/nonexistent/maze2d.toml"), &["--noise", "0.5"], "cannot read config");
    let (_d, unknown_world) = edited_config(|t| t.replace("world = \"maze2d\"", "world = \"antmaze9\""));
    rejects(&unknown_world, &["--noise", "0.5"], "unknown world 'antmaze9' (known: maze2d, antmaze, kitchen, office)");
    let (_d, unknown_key) = edited_config(|t| t.replace("gear = 100.0", "gear = 100.0\ngaer = 3"));
    rejects(&unknown_key, &["--noise", "0.5"], "unknown field `gaer`");
    let (_d, wrong_type) = edited_config(|t| t.replace("dt = 0.01", "dt = \"fast\""));
    rejects(&wrong_type, &["--noise", "0.5"], "line");
    let (_d, bad_value) = edited_config(|t| t.replace("dt = 0.01", "dt = -0.01"));
    rejects(&bad_value, &["--noise", "0.5"], "maze2d.dt");
    // The presets, in the world's presets file.
    let presets = |edit: &dyn Fn(String) -> String| {
        let (dir, cfg) = edited_config(|t| t);
        let file = dir.path().join("maze2d/datasets.toml");
        std::fs::write(&file, edit(std::fs::read_to_string(&file).unwrap())).unwrap();
        (dir, cfg)
    };
    let (_d, bad_preset) = presets(&|t| t.replace("noise = 1.5", "noise = -1.5"));
    rejects(&bad_preset, &["--noise", "0.5"], "dataset.presets.1.5");
    let (_d, two_models) = presets(&|t| t.replace("noise = 1.5", "noise = 1.5\nexpert_prefix = 0.1"));
    rejects(&two_models, &["--noise", "0.5"], "dataset.presets.1.5: needs exactly one of");
    let (_d, bad_fraction) = presets(&|t| t.replace("noise = 1.5", "noise = 1.5\nfraction = 1.5"));
    rejects(&bad_fraction, &["--noise", "0.5"], "dataset.presets.1.5.fraction: must be in (0, 1]");
    let (_d, unknown_key) = presets(&|t| t.replace("noise = 1.5", "noise = 1.5\nsigma = 1.5"));
    rejects(&unknown_key, &["--noise", "0.5"], "unknown field `sigma`");
    let (dir, no_file) = edited_config(|t| t);
    std::fs::remove_file(dir.path().join("maze2d/datasets.toml")).unwrap();
    rejects(&no_file, &["--noise", "0.5"], "dataset.presets_file: cannot read");
    let (_d, both) = edited_config(|t| t.replace("[dataset]\n", "[dataset.presets.mine]\nnoise = 0.2\n[dataset]\n"));
    rejects(&both, &["--noise", "0.5"], "inline or by file, not both");
    let (dir, missing_layout) = edited_config(|t| t);
    std::fs::remove_file(dir.path().join("maze2d/layout-20x20.txt")).unwrap();
    rejects(&missing_layout, &["--noise", "0.5"], "cannot read");
    let (dir, bad_goal) = edited_config(|t| t);
    std::fs::write(dir.path().join("maze2d/test-goals.csv"), "row,col\n0,0\n").unwrap();
    rejects(&bad_goal, &["--noise", "0.5"], "goal cell (0, 0) is not a free cell");
}

#[test]
fn unwritable_outputs_are_rejected() {
    let cfg = config("maze2d.toml");
    let dir = tempfile::tempdir().unwrap();
    let into_missing_dir = dir.path().join("no/such/dir/out.npz");
    let o = run(&["dataset", cfg.to_str().unwrap(), "--noise", "0.5", "--out", into_missing_dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    let o = run(&["dataset", cfg.to_str().unwrap(), "--noise", "0.5", "--out", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is a directory"), "{}", stderr(&o));
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn corrupt_dataset_files_are_rejected_by_the_reader() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.npz");
    std::fs::write(&junk, b"not a zip at all").unwrap();
    let err = OfflineDataset::read_npz(&junk).unwrap_err().to_string();
    assert!(err.contains("not an .npz archive"), "{err}");
    let good = dir.path().join("good.npz");
    let cfg = config("maze2d.toml");
    assert!(
        run(&["dataset", cfg.to_str().unwrap(), "--noise", "0.5", "--transitions", "400", "--out", good.to_str().unwrap()])
            .status
            .success()
    );
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.npz");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(OfflineDataset::read_npz(&cut).is_err(), "a truncated file is rejected");
    assert!(OfflineDataset::read_npz(&dir.path().join("absent.npz")).unwrap_err().to_string().contains("cannot read"));
}

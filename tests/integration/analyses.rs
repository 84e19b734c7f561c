//! The analyses' pictures of finished smoke runs: `sisl skills-plot` in the arm worlds (the hand's paths), `sisl skills-evolution` (every skill version SISL kept) and `sisl tsne` (skill and task latents), and their refusals.

use std::path::Path;

use crate::support::{run, stderr};

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn assert_png(file: &Path, min_bytes: usize) {
    let bytes = std::fs::read(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > min_bytes, "{}: {} bytes", file.display(), bytes.len());
}

/// A SISL smoke run with K_iter = 2 over 4 iterations published v1 (pre-trained) and v2 (refined
/// after iteration 2): both kept, v2 the newest checkpoint, both drawn; the t-SNE pictures of its
/// latents, beside `compare`'s task latents where given.
pub fn draw_the_analyses(sisl: &Path, compare: Option<&Path>) {
    let versions = sisl.join("skills/versions");
    let (v1, v2) = (std::fs::read(versions.join("v0001.bpk")).unwrap(), std::fs::read(versions.join("v0002.bpk")).unwrap());
    assert_ne!(v1, v2, "v2 is refined");
    assert_eq!(v2, std::fs::read(sisl.join("skills/checkpoints/model.bpk")).unwrap(), "the newest version is the refined checkpoint");

    let o = run(&["skills-evolution", sisl.to_str().unwrap(), "--starts", "2", "--skills", "3", "--best", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("v1, pre-trained: ") && text.contains("v2, refreshed after iteration 2: "), "{text}");
    // Each version replays B_on's best trajectories and says how far their ends are from the data's.
    let errors: Vec<f64> = text.lines().filter_map(|l| l.split(" replayed end ").nth(1)?.split(' ').next()?.parse().ok()).collect();
    assert!(errors.len() == 2 && errors.iter().all(|e| e.is_finite() && *e >= 0.0), "{text}");
    assert_png(&sisl.join("plots/skills_evolution.png"), 20_000);

    let mut args = vec!["tsne", sisl.to_str().unwrap(), "--points", "100", "--perplexity", "8", "--iterations", "250"];
    if let Some(other) = compare {
        args.extend(["--compare", other.to_str().unwrap()]);
    }
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for needle in
        ["q(z | offline window), v1, pre-trained", "q(z | offline window), v2, refreshed after iteration 2", "sisl seed 0: e = q_e"]
    {
        assert!(text.lines().any(|l| l.contains(needle) && l.contains("nearest neighbour of the same label")), "{needle}: {text}");
    }
    if compare.is_some() {
        assert!(text.contains("simpl seed 0: e = q_e"), "{text}");
    }
    // What the contexts come from, for reading the separation.
    let source = text.lines().find(|l| l.contains("the contexts' source")).unwrap_or_else(|| panic!("{text}"));
    assert!(source.contains("transitions per task on average") && source.contains("% of them rewarded"), "{source}");
    assert_png(&sisl.join("plots/tsne_skills.png"), 20_000);
    assert_png(&sisl.join("plots/tsne_tasks.png"), 20_000);
}

/// An arm world's smoke runs in `tmp`: `sisl skills-plot` on the skills they used (in `tmp/cache`)
/// draws the hand's paths under skills from the prior, and the learning curves.
pub fn draw_the_hand_paths(tmp: &Path) {
    let skills = std::fs::read_dir(tmp.join("cache/skills"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.join("skills.json").is_file())
        .expect("the runs' skills in the cache");
    let o = run(&["skills-plot", skills.to_str().unwrap(), "--starts", "1", "--rollouts", "2", "--skills", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("prior_rollouts.png"), "{}", stdout(&o));
    assert_png(&skills.join("plots/prior_rollouts.png"), 20_000);
    assert!(skills.join("plots/metrics.png").is_file(), "the learning curves");
}

/// Bad input to the analyses: one line, exit 2.
pub fn analyses_refuse(sisl: &Path, tmp: &Path) {
    let dir = sisl.to_str().unwrap();
    let missing = tmp.join("no-such-run");
    for (args, needle) in [
        (vec!["skills-evolution", missing.to_str().unwrap()], "is it a `sisl run` directory?".to_string()),
        (vec!["tsne", missing.to_str().unwrap()], "is it a `sisl run` directory?".to_string()),
        (vec!["skills-evolution", dir, "--versions", "0"], "--versions, --skills and --starts must be at least 1".to_string()),
        (vec!["tsne", dir, "--points", "5"], "--points must be at least 20".to_string()),
        (vec!["tsne", dir, "--context-rows", "0"], "--context-rows must be at least 1".to_string()),
        (vec!["tsne", dir, "--perplexity", "400"], "too few skill latents for perplexity 400".to_string()),
    ] {
        let o = run(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&needle) && err.trim().lines().count() == 1, "{args:?}: {err}");
    }
}

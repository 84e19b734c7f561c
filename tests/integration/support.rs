//! Helpers shared by the integration tests: paths to the binary and configs, running it, and reading a run directory.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `sisl` binary cargo built for these tests.
pub fn sisl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sisl"))
}

/// A shipped config file.
pub fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)
}

/// Runs `sisl` with `args`.
pub fn run(args: &[&str]) -> Output {
    sisl().args(args).output().expect("the sisl binary runs")
}

/// Stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Names of the entries of a directory.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

/// The run id recorded in `run_dir`/run.json.
pub fn run_id(run_dir: &Path) -> String {
    let info: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("run.json")).unwrap()).unwrap();
    info["run_id"].as_str().unwrap().to_string()
}

/// Processes whose command line mentions `needle` (the run id is on every role's).
pub fn processes_with(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(needle) {
                found.push(cmd);
            }
        }
    }
    found
}

/// Every process and iceoryx2 service of the run in `run_dir` is gone.
pub fn assert_nothing_left(run_dir: &Path) {
    let id = run_id(run_dir);
    assert!(processes_with(&id).is_empty(), "processes of run {id} remain: {:?}", processes_with(&id));
    let services = sisl_protocol::services_with_prefix(&format!("sisl/{id}/")).unwrap();
    assert!(services.is_empty(), "iceoryx2 services of run {id} remain: {services:?}");
}

/// One row of a metrics file, its cells named by the file's header: `row["updates"]`.
pub struct MetricsRow {
    header: std::rc::Rc<[String]>,
    values: Vec<f64>,
}

impl MetricsRow {
    /// The cells from the first column through `last` (the phase column is not among them).
    pub fn through(&self, last: &str) -> &[f64] {
        &self.values[..=self.position(last)]
    }

    /// (name, value) of the cells from the first column through `last`.
    pub fn header_through<'a>(&'a self, last: &str) -> impl Iterator<Item = (&'a str, f64)> + 'a {
        let n = self.position(last) + 1;
        self.header.iter().map(String::as_str).zip(self.values.iter().copied()).take(n)
    }

    fn position(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no {name} column in {:?}", self.header))
    }
}

impl std::ops::Index<&str> for MetricsRow {
    type Output = f64;

    fn index(&self, name: &str) -> &f64 {
        &self.values[self.position(name)]
    }
}

/// `name=value` pairs, so a failed assertion shows which cell is which.
impl std::fmt::Debug for MetricsRow {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let cells: Vec<String> = self.header.iter().zip(&self.values).map(|(h, v)| format!("{h}={v}")).collect();
        write!(f, "{{{}}}", cells.join(" "))
    }
}

/// The rows of `phase` in a metrics file (every cell but the phase column).
pub fn metrics_rows(run_dir: &Path, file: &str, phase: &str) -> Vec<MetricsRow> {
    numeric_rows(run_dir, file, Some(phase))
}

/// Every row of a CSV file of numbers (e.g. `skills-online.csv`), every cell.
pub fn csv_rows(run_dir: &Path, file: &str) -> Vec<MetricsRow> {
    numeric_rows(run_dir, file, None)
}

/// With `phase`, the rows whose first cell is it, that cell dropped; without, every row whole.
fn numeric_rows(run_dir: &Path, file: &str, phase: Option<&str>) -> Vec<MetricsRow> {
    let text = std::fs::read_to_string(run_dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
    let skip = usize::from(phase.is_some());
    let mut lines = text.lines();
    let header: std::rc::Rc<[String]> = lines.next().unwrap_or_default().split(',').skip(skip).map(str::to_string).collect();
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|cells| phase.is_none_or(|p| cells[0] == p))
        .map(|cells| MetricsRow { header: header.clone(), values: cells[skip..].iter().map(|c| c.parse::<f64>().unwrap()).collect() })
        .collect()
}

/// The final evaluation of a smoke-preset meta-test (3 test tasks × `meta_test.eval_episodes` =
/// 2): one `eval` row of 6 episodes after the fine-tuning, its mean return in the summary, its
/// episodes in returns.csv.
pub fn assert_final_eval(run_dir: &Path, metrics: &str, summary: &str) {
    let eval = metrics_rows(run_dir, metrics, "eval");
    assert_eq!(eval.len(), 1, "one evaluation row in {metrics}");
    let (iteration, episodes, ret) = (eval[0]["iteration"], eval[0]["episodes"], eval[0]["return"]);
    assert_eq!((iteration, episodes), (3.0, 6.0), "after fine-tuning iteration 3, 2 episodes for each of 3 tasks");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join(summary)).unwrap()).unwrap();
    assert_eq!(summary["final_eval_episodes"], 6);
    let mean = summary["final_eval_return"].as_f64().expect("final_eval_return");
    assert!((mean - ret).abs() < 1e-6 && (0.0..=1.0).contains(&mean), "summary {mean} vs eval row {ret}");
    // The same at each policy's mean (`meta_test.deterministic_eval`, on by default).
    let at_mean = metrics_rows(run_dir, metrics, "eval_mean");
    assert_eq!(at_mean.len(), 1, "one mean-skill evaluation row in {metrics}");
    assert_eq!((at_mean[0]["iteration"], at_mean[0]["episodes"]), (3.0, 6.0));
    let mean = summary["final_eval_mean_return"].as_f64().expect("final_eval_mean_return");
    assert!((mean - at_mean[0]["return"]).abs() < 1e-6, "summary {mean} vs eval_mean row {:?}", at_mean[0]);
    assert_eq!(metrics_rows(run_dir, metrics, "test_mean").len(), 3, "a mean-skill row after each fine-tuning iteration");
}

/// Waits until `run_dir`'s metrics.csv has `rows` training rows.
pub fn wait_for_rows(run_dir: &Path, rows: usize) {
    let started = std::time::Instant::now();
    while std::fs::read_to_string(run_dir.join("metrics.csv")).map_or(0, |t| t.lines().filter(|l| l.starts_with("train,")).count()) < rows {
        assert!(started.elapsed() < std::time::Duration::from_secs(120), "the run did not reach iteration {rows}");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// `sisl run CONFIG --algo=ALGO EXTRA… --prepare-only` on the smoke preset in `dir` (run directory
/// `dir/run`, cache `dir/cache`); returns the pointer file and the run directory.
pub fn prepare_smoke(dir: &Path, algo: &str, extra: &[&str]) -> (PathBuf, PathBuf) {
    let (pointer, run_dir, cache) = (dir.join("current"), dir.join("run"), dir.join("cache"));
    let cfg = config("maze2d-smoke.toml");
    let algo = format!("--algo={algo}");
    let dirs = ["--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
    let o = run(&[&["run", cfg.to_str().unwrap(), &algo][..], &dirs[..], extra, &["--prepare-only", pointer.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    (pointer, run_dir)
}

/// A smoke-preset SISL run in `dir/ABLATION` with `--set ablation=ABLATION` (the cache in
/// `dir/cache`), checked to succeed and leave nothing behind: its run directory and its log.
pub fn sisl_smoke_ablated(dir: &Path, ablation: &str) -> (PathBuf, String) {
    let (run_dir, cache) = (dir.join(ablation), dir.join("cache"));
    let cfg = config("maze2d-smoke.toml");
    let ablation_arg = format!("ablation={ablation}");
    let args = [
        "run",
        cfg.to_str().unwrap(),
        "--algo",
        "sisl",
        "--set",
        &ablation_arg,
        "--out",
        run_dir.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
    ];
    let out = run(&args);
    assert!(out.status.success(), "{ablation}: {}", stderr(&out));
    assert_nothing_left(&run_dir);
    (run_dir, stderr(&out))
}

/// `sisl run CONFIG --algo A` for SiMPL and SISL under `tmp` (one skill cache): each ends with 4
/// train rows whose returns lie in [0, `max_return`] after at least one update, 3 test rows, a final
/// evaluation whose recorded episodes are of `world` and `obs_dim`, and nothing left running; SISL's
/// π_imp and R̂ trained. Returns each algorithm's run directory.
pub fn simpl_and_sisl_smoke(tmp: &Path, cfg: &Path, world: &str, obs_dim: usize, max_return: f64) -> Vec<(&'static str, PathBuf)> {
    let cache = tmp.join("cache");
    ["simpl", "sisl"]
        .into_iter()
        .map(|algo| {
            let run_dir = tmp.join(algo);
            let args =
                ["run", cfg.to_str().unwrap(), "--algo", algo, "--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
            let out = run(&args);
            assert!(out.status.success(), "{algo}: {}", stderr(&out));
            let train = metrics_rows(&run_dir, "metrics.csv", "train");
            assert_eq!(train.len(), 4, "{algo}: 4 iterations");
            for r in &train {
                assert!((0.0..=max_return).contains(&r["return"]), "{algo}: a {world} return lies in [0, {max_return}]: {r:?}");
                assert!(r["updates"] >= 1.0);
            }
            if algo == "sisl" {
                assert!(train.iter().all(|r| r["imp_updates"] >= 1.0 && r["reward_mse"].is_finite()), "π_imp and R̂ trained: {train:?}");
            }
            assert_eq!(metrics_rows(&run_dir, "metrics.csv", "test").len(), 3);
            assert_final_eval(&run_dir, "metrics.csv", "summary.json");
            assert_nothing_left(&run_dir);
            let rec = sisl_envs::dataset::RecordedEpisodes::read(&run_dir.join("episodes/eval_mean.npz")).unwrap();
            assert_eq!((rec.world.as_str(), rec.algo.as_str(), rec.obs_dim), (world, algo, obs_dim));
            assert!(!rec.episodes.is_empty() && rec.episodes.iter().all(|(i, obs)| obs.len() == (i.steps + 1) * obs_dim));
            (algo, run_dir)
        })
        .collect()
}

/// Writes `text` to `dir`/`name` and returns its path.
pub fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `sisl episode CONFIG ARGS --out episode.png` in a fresh directory: it succeeds and leaves one PNG
/// over 20 kB there (`what` names what it should show, for the message); returns its stdout.
pub fn oracle_episode_strip(cfg: &str, args: &[&str], what: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("episode.png");
    let cfg = config(cfg);
    let mut all = vec!["episode", cfg.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend(["--out", png.to_str().unwrap()]);
    let o = run(&all);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 20_000, "a PNG with {what} in it: {} bytes", bytes.len());
    assert_eq!(entries(dir.path()), vec!["episode.png"], "no drawing left beside it");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `sisl dataset` on each (file name, config text, what the message must name) written into `dir`:
/// exit 2, one line naming it, nothing written.
pub fn dataset_refuses(dir: &Path, cases: &[(&str, String, String)]) {
    for (name, text, needle) in cases {
        let cfg = dir.join(name);
        std::fs::write(&cfg, text).unwrap();
        let out = dir.join(format!("{name}.npz"));
        let o = run(&["dataset", cfg.to_str().unwrap(), "--noise", "0.1", "--out", out.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(needle.as_str()) && err.trim().lines().count() == 1, "{name}: {err}");
        assert!(!out.exists(), "{name}: nothing written");
    }
}

//! `sisl skills-plot`: pictures of a skill run — prior rollouts of π_l on the maze (Maze2D, AntMaze) or the hand's paths in the kitchen and the office, held-out window reconstructions (mazes), learning curves.

use std::path::{Path, PathBuf};

use anyhow::Context;
use plotters::prelude::*;
use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_config::metrics_csv as metrics;
use sisl_envs::{LoadedWorld, TaskSet};
use sisl_nets::SkillModel;
use sisl_skill_trainer::rollout::{prior_rollout, reconstruct_window};
use sisl_skill_trainer::{Windows, run::load_dataset};

use crate::cli::SkillsPlotArgs;
use crate::plot::hand_paths::HandScene;
use crate::plot::{self, curves, maze};

struct SkillRun {
    config: Config,
    world: LoadedWorld,
    dataset: PathBuf,
    model: SkillModel,
    device: burn::tensor::Device,
}

fn open(run_dir: &Path) -> anyhow::Result<SkillRun> {
    let meta_path = run_dir.join("skills.json");
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&meta_path)
            .map_err(|e| bad_input(format!("{} is not a skill run: cannot read {}: {e}", run_dir.display(), meta_path.display())))?,
    )
    .map_err(|e| bad_input(format!("{}: {e}", meta_path.display())))?;
    let config_path = run_dir.join("config.toml");
    let text = std::fs::read_to_string(&config_path).map_err(|e| bad_input(format!("cannot read {}: {e}", config_path.display())))?;
    let config_dir = PathBuf::from(meta["config_dir"].as_str().unwrap_or("."));
    let config = Config::from_text(text, &config_path, &config_dir).map_err(bad_input)?;
    let dataset = PathBuf::from(meta["dataset"].as_str().unwrap_or_default());
    let world = config.world.load(&config.base_dir).map_err(|e| {
        bad_input(format!("{} (data files of the run's config, from {}): {e}", config_path.display(), config_dir.display()))
    })?;
    let spec = world.spec();
    let device = config.skills.device.inference();
    let bytes = std::fs::read(run_dir.join("checkpoints/model.bpk"))
        .map_err(|e| bad_input(format!("{}: no trained model yet ({e})", run_dir.display())))?;
    let template = config.skills.model.clone().for_dims(spec.obs_dim, spec.act_dim).init(&device);
    let model = sisl_nets::weights::load_bytes(template, &bytes).map_err(bad_input)?;
    Ok(SkillRun { config, world, dataset, model, device })
}

pub fn run(args: SkillsPlotArgs) -> anyhow::Result<()> {
    let run = open(&args.run_dir)?;
    plot::init_fonts();
    let out = args.run_dir.join("plots");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    run.device.seed(args.seed);
    if let Some(scene) = HandScene::of(&run.world) {
        hand_prior_paths(&args, &run, &scene, &out)?;
        return learning_curves(&args, &out);
    }
    // The pictures are drawn on the maze map (plot::maze::MazeView adds each world's arm).
    let world = run.world.clone();
    let view = maze::MazeView::of(&world).ok_or_else(|| {
        bad_input(format!(
            "{}: skills-plot draws the mazes, the kitchen and the office, this run is on {}",
            args.run_dir.display(),
            world.name()
        ))
    })?;
    let horizon = run.model.config().horizon;

    // 1. π_l driven by skills from the prior, from several start cells.
    let path = out.join("prior_rollouts.png");
    {
        let root = BitMapBackend::new(&path, (900, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(plot::err)?;
        let title = format!("π_l with z ~ p(z|s), {} skills of {horizon} steps, {} rollouts per start", args.skills, args.rollouts);
        let mut chart = maze::maze_chart(&root, &view, &title)?;
        let starts = maze::distinct_start_tasks(&world, args.starts);
        let mut env = world.make_env();
        for (i, task) in starts.iter().enumerate() {
            let color = plot::palette(i);
            for r in 0..args.rollouts {
                env.reset(TaskSet::Offline, *task, r as u64).map_err(bad_input)?;
                let p = prior_rollout(&run.model, env.as_mut(), args.skills, &run.device);
                maze::draw_path(&mut chart, &view, &p, color, 2)?;
            }
        }
        root.present().map_err(plot::err)?;
    }
    println!("wrote {}", path.display());

    // 2. Held-out windows: the data's path against π_l replaying z = q's mean from the same start.
    let config_skills = &run.config.skills;
    let ds = load_dataset(&run.config, &run.dataset).map_err(|e| bad_input(e.to_string()))?;
    let windows = Windows::new(&ds, horizon, config_skills.holdout_fraction, config_skills.seed).map_err(bad_input)?;
    let starts = windows.holdout_starts(16);
    let path = out.join("reconstructions.png");
    {
        let root = BitMapBackend::new(&path, (1000, 1040)).into_drawing_area();
        root.fill(&WHITE).map_err(plot::err)?;
        let root = root.titled("held-out windows: data (black) vs π_l with z = mean of q (red)", ("sans-serif", 20)).map_err(plot::err)?;
        let mut env = world.make_env();
        for (panel, &t) in root.split_evenly((4, 4)).iter().zip(&starts) {
            let (s, a) = windows.gather(&[t]);
            let od = ds.obs_dim;
            let data: Vec<Vec<f32>> = (0..=horizon)
                .map(|k| {
                    if k < horizon {
                        s[k * od..(k + 1) * od].to_vec()
                    } else {
                        ds.next_observations[(t + horizon - 1) * od..(t + horizon) * od].to_vec()
                    }
                })
                .collect();
            env.set_from_observation(&s[..od]).map_err(bad_input)?;
            let rec = reconstruct_window(&run.model, env.as_mut(), &s, &a, &run.device);
            let all = data.iter().chain(&rec);
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for o in all {
                let p = view.point(o);
                for (k, v) in [p.0, p.1].into_iter().enumerate() {
                    lo[k] = lo[k].min(v);
                    hi[k] = hi[k].max(v);
                }
            }
            let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(0.05) * 0.6;
            let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
            let mut chart = ChartBuilder::on(panel)
                .margin(6)
                .x_label_area_size(20)
                .y_label_area_size(36)
                .build_cartesian_2d(c[0] - span..c[0] + span, c[1] + span..c[1] - span)
                .map_err(plot::err)?;
            chart.configure_mesh().disable_mesh().label_style(("sans-serif", 10)).x_labels(3).y_labels(3).draw().map_err(plot::err)?;
            let pts = |p: &[Vec<f32>]| p.iter().map(|o| view.point(o)).collect::<Vec<_>>();
            chart.draw_series(LineSeries::new(pts(&data), BLACK.stroke_width(2))).map_err(plot::err)?;
            chart.draw_series(LineSeries::new(pts(&rec), RED.stroke_width(2))).map_err(plot::err)?;
            chart.draw_series(std::iter::once(Circle::new(view.point(&data[0]), 3, BLACK.filled()))).map_err(plot::err)?;
        }
        root.present().map_err(plot::err)?;
    }
    println!("wrote {} ({} held-out windows)", path.display(), starts.len().min(16));

    learning_curves(&args, &out)
}

/// The arm worlds: the hand's paths under π_l with skills from the prior, `starts × rollouts` episodes
/// from the reset pose over the offline tasks (the kitchen's each with its own observation noise, the
/// office's each with its own spawn of the objects), seen upright and from above. (No
/// reconstructions: neither world's observation is its simulator's state — the kitchen's is noisy and
/// holds no velocities, the office's holds no joint angles — so the env cannot be set to a window's
/// first state from it.)
fn hand_prior_paths(args: &SkillsPlotArgs, run: &SkillRun, scene: &HandScene, out: &Path) -> anyhow::Result<()> {
    let horizon = run.model.config().horizon;
    let mut env = run.world.make_env();
    let episodes = args.starts * args.rollouts;
    let mut paths = Vec::with_capacity(episodes);
    for e in 0..episodes {
        env.reset(TaskSet::Offline, e % env.num_tasks(TaskSet::Offline), e as u64).map_err(bad_input)?;
        let p = prior_rollout(&run.model, env.as_mut(), args.skills, &run.device);
        paths.push(scene.path(&p));
    }
    let path = out.join("prior_rollouts.png");
    let title =
        format!("the hand under π_l with z ~ p(z|s): {episodes} episodes of {} skills of {horizon} steps from the reset pose", args.skills);
    scene.draw_paths(&path, &title, &paths)?;
    println!("wrote {}", path.display());
    Ok(())
}

/// The skill pre-training's learning curves.
fn learning_curves(args: &SkillsPlotArgs, out: &Path) -> anyhow::Result<()> {
    let (header, rows) = metrics::read(&args.run_dir.join("metrics.csv")).map_err(bad_input)?;
    let path = out.join("metrics.png");
    curves::metrics_png(
        &path,
        "skill pre-training",
        &header,
        &rows,
        &[("action mse", &["train_mse", "holdout_mse"]), ("loss terms", &["recon_nll", "kl_q", "kl_prior"]), ("grad norm", &["grad_norm"])],
    )?;
    println!("wrote {}", path.display());
    Ok(())
}

//! `plots/test-paths.png`: every test task's recorded final-policy episode on the maze, green where it reached its goal, red where it timed out, each goal numbered.

use std::path::Path;

use plotters::prelude::*;
use sisl_config::Config;
use sisl_config::run_dir::{Pass, RunDir};
use sisl_envs::TaskSet;
use sisl_envs::dataset::RecordedEpisodes;

use crate::plot::{self, maze};

/// Draws the recorded final evaluation of each pass that has one (at the mean skill where the run
/// scored it, else sampled); nothing for a world without a map or a run without recorded episodes.
pub fn test_paths(run_dir: &Path) -> anyhow::Result<()> {
    let dir = RunDir::new(run_dir);
    let Ok(config) = Config::load(&dir.config()) else { return Ok(()) };
    let Ok(world) = config.world.load(&config.base_dir) else { return Ok(()) };
    let Some(view) = maze::MazeView::of(&world) else { return Ok(()) };
    for (pass, suffix) in [(Pass::Run, ""), (Pass::MetaTest, "-rerun")] {
        let Some(file) = dir.final_episodes(pass) else { continue };
        let rec = RecordedEpisodes::read(&file)?;
        let out = run_dir.join("plots").join(format!("test-paths{suffix}.png"));
        std::fs::create_dir_all(run_dir.join("plots"))?;
        plot::write_png(&out, |file| draw(&rec, &world, &view, file), anyhow::Error::from)?;
    }
    Ok(())
}

fn draw(rec: &RecordedEpisodes, world: &sisl_envs::LoadedWorld, view: &maze::MazeView, file: &Path) -> anyhow::Result<()> {
    let root = BitMapBackend::new(file, (800, 830)).into_drawing_area();
    root.fill(&WHITE).map_err(plot::err)?;
    let (map_area, band) = root.split_vertically(800);
    let how = if rec.pass == "eval_mean" { "at the mean skill" } else { "sampled" };
    let solved = rec.episodes.iter().filter(|(i, _)| i.success).count();
    let title = format!("{} {}: final policy on the test tasks, {how}", world.name(), rec.algo);
    let mut chart = maze::maze_chart(&map_area, view, &title)?;
    let (reached, missed) = (RGBColor(30, 140, 60), RGBColor(200, 40, 40));
    for (info, obs) in &rec.episodes {
        let path: Vec<Vec<f32>> = obs.chunks_exact(rec.obs_dim).map(<[f32]>::to_vec).collect();
        maze::draw_path(&mut chart, view, &path, if info.success { reached } else { missed }, 2)?;
    }
    let set = if rec.task_set == "test" { TaskSet::Test } else { TaskSet::Train };
    for (info, _) in &rec.episodes {
        if let Some(g) = maze::MazeView::goal(world, set, info.task) {
            maze::draw_goal(&mut chart, g, RGBColor(40, 40, 40))?;
            // The task's number beside its ring, in the chart's pixels.
            let label = EmptyElement::at(g) + Text::new(info.task.to_string(), (11, -18), ("sans-serif", 15));
            chart.draw_series(std::iter::once(label)).map_err(plot::err)?;
        }
    }
    let line = format!(
        "{solved} of {} reached their goal (green; red: timed out), meta-test iteration {}; rings: the goals",
        rec.episodes.len(),
        rec.iteration
    );
    band.draw(&Text::new(line, (40, 6), ("sans-serif", 16))).map_err(plot::err)?;
    root.present().map_err(plot::err)?;
    Ok(())
}

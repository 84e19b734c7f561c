//! A maze world's map as the background of a chart: walls as grey boxes, laid out as the layout file reads (rows down the page).

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use sisl_envs::{LoadedWorld, TaskSet};

/// A chart over the maze in the view's plot coordinates.
pub type MazeChart<'a> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// How a maze world is drawn from above: which observation entries run across and down the page,
/// the walls as (across₀, down₀, across₁, down₁) boxes, and the extent.
#[derive(Debug, Clone)]
pub struct MazeView {
    pub across: usize,
    pub down: usize,
    pub across_name: &'static str,
    pub down_name: &'static str,
    pub walls: Vec<[f64; 4]>,
    pub across_range: (f64, f64),
    pub down_range: (f64, f64),
}

impl MazeView {
    /// The top view of a world, if it is a maze (each new maze world adds its arm here).
    pub fn of(world: &LoadedWorld) -> Option<MazeView> {
        match world {
            // Maze2D: state x is the layout row (down), y the column (across).
            LoadedWorld::Maze2d(w) => {
                let off = w.config.coordinate_offset;
                let walls = w
                    .walls
                    .iter()
                    .map(|b| {
                        let (x0, y0) = (b.row as f64 - 0.5 - off, b.col as f64 - 0.5 - off);
                        [y0, x0, y0 + b.cols as f64, x0 + b.rows as f64]
                    })
                    .collect();
                let (rows, cols) = (w.layout.rows() as f64, w.layout.cols() as f64);
                Some(MazeView {
                    across: 1,
                    down: 0,
                    across_name: "y",
                    down_name: "x",
                    walls,
                    across_range: (-0.5 - off, cols - 0.5 - off),
                    down_range: (-0.5 - off, rows - 0.5 - off),
                })
            }
            // AntMaze: world x is the layout column (across), y the row (down).
            LoadedWorld::AntMaze(w) => {
                let walls = w
                    .walls
                    .iter()
                    .map(|b| [b.centre[0] - b.half[0], b.centre[1] - b.half[1], b.centre[0] + b.half[0], b.centre[1] + b.half[1]])
                    .collect();
                let s = w.frame.cell_size;
                let (lo, hi) = (w.frame.centre([0, 0]), w.frame.centre([w.layout.rows() as i64 - 1, w.layout.cols() as i64 - 1]));
                Some(MazeView {
                    across: 0,
                    down: 1,
                    across_name: "x",
                    down_name: "y",
                    walls,
                    across_range: (lo[0] - s / 2.0, hi[0] + s / 2.0),
                    down_range: (lo[1] - s / 2.0, hi[1] + s / 2.0),
                })
            }
            LoadedWorld::Kitchen(_) | LoadedWorld::Office(_) => None,
        }
    }

    /// The centre of task `index`'s goal cell on the chart, if the world has that task.
    pub fn goal(world: &LoadedWorld, set: TaskSet, index: usize) -> Option<(f64, f64)> {
        match world {
            LoadedWorld::Maze2d(w) => {
                let g = w.task(set, index).ok()?.goal;
                let off = w.config.coordinate_offset;
                Some((g[1] as f64 - off, g[0] as f64 - off))
            }
            LoadedWorld::AntMaze(w) => {
                let c = w.frame.centre(w.task(set, index).ok()?.goal);
                Some((c[0], c[1]))
            }
            LoadedWorld::Kitchen(_) | LoadedWorld::Office(_) => None,
        }
    }

    /// An observation's point on the chart.
    pub fn point(&self, obs: &[f32]) -> (f64, f64) {
        (obs[self.across] as f64, obs[self.down] as f64)
    }
}

/// Up to `n` offline tasks of a maze world with distinct start cells (none in other worlds).
pub fn distinct_start_tasks(world: &LoadedWorld, n: usize) -> Vec<usize> {
    let offline = match world {
        LoadedWorld::Maze2d(w) => &w.tasks.offline,
        LoadedWorld::AntMaze(w) => &w.tasks.offline,
        LoadedWorld::Kitchen(_) | LoadedWorld::Office(_) => return vec![],
    };
    let mut starts: Vec<(usize, [i64; 2])> = Vec::new();
    for (i, t) in offline.iter().enumerate() {
        if !starts.iter().any(|(_, s)| *s == t.start) && starts.len() < n {
            starts.push((i, t.start));
        }
    }
    starts.into_iter().map(|(i, _)| i).collect()
}

/// Builds a chart on `area` spanning the whole maze, with the walls drawn.
pub fn maze_chart<'a>(area: &DrawingArea<BitMapBackend<'a>, Shift>, view: &MazeView, title: &str) -> anyhow::Result<MazeChart<'a>> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(36)
        .build_cartesian_2d(view.across_range.0..view.across_range.1, view.down_range.1..view.down_range.0)
        .map_err(super::err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(view.across_name)
        .y_desc(view.down_name)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(super::err)?;
    let grey = RGBColor(150, 150, 150).filled();
    chart.draw_series(view.walls.iter().map(|w| Rectangle::new([(w[0], w[1]), (w[2], w[3])], grey))).map_err(super::err)?;
    Ok(chart)
}

/// Marks a goal: a ring of the success radius' order and a cross.
pub fn draw_goal(chart: &mut MazeChart<'_>, at: (f64, f64), color: RGBColor) -> anyhow::Result<()> {
    chart.draw_series(std::iter::once(Circle::new(at, 9, color.stroke_width(3)))).map_err(super::err)?;
    chart.draw_series(std::iter::once(Cross::new(at, 5, color.stroke_width(2)))).map_err(super::err)?;
    Ok(())
}

/// Draws a path of observations as a line, with a dot at its start.
pub fn draw_path(chart: &mut MazeChart<'_>, view: &MazeView, path: &[Vec<f32>], color: RGBColor, width: u32) -> anyhow::Result<()> {
    let pts: Vec<(f64, f64)> = path.iter().map(|o| view.point(o)).collect();
    chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(width))).map_err(super::err)?;
    if let Some(&p) = pts.first() {
        chart.draw_series(std::iter::once(Circle::new(p, 3, color.filled()))).map_err(super::err)?;
    }
    Ok(())
}

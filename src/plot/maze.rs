//! The Maze2D map as the background of a chart: walls as grey boxes, state x down the page and y across, as the layout file reads.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use sisl_envs::maze2d::Maze2dWorld;

/// A chart over the maze: horizontal = state y (layout column), vertical = state x (layout row, downwards).
pub type MazeChart<'a> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Builds a chart on `area` spanning the whole maze, with the walls drawn.
pub fn maze_chart<'a>(area: &DrawingArea<BitMapBackend<'a>, Shift>, world: &Maze2dWorld, title: &str) -> anyhow::Result<MazeChart<'a>> {
    let off = world.config.coordinate_offset;
    let (rows, cols) = (world.layout.rows() as f64, world.layout.cols() as f64);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(36)
        .build_cartesian_2d(-0.5 - off..cols - 0.5 - off, rows - 0.5 - off..-0.5 - off)
        .map_err(super::err)?;
    chart.configure_mesh().disable_mesh().x_desc("y").y_desc("x").label_style(("sans-serif", 12)).draw().map_err(super::err)?;
    let grey = RGBColor(150, 150, 150).filled();
    chart
        .draw_series(world.walls.iter().map(|b| {
            let (x0, y0) = (b.row as f64 - 0.5 - off, b.col as f64 - 0.5 - off);
            Rectangle::new([(y0, x0), (y0 + b.cols as f64, x0 + b.rows as f64)], grey)
        }))
        .map_err(super::err)?;
    Ok(chart)
}

/// Draws a path of observations (x, y, …) as a line, with a dot at its start.
pub fn draw_path(chart: &mut MazeChart<'_>, path: &[Vec<f32>], color: RGBColor, width: u32) -> anyhow::Result<()> {
    let pts: Vec<(f64, f64)> = path.iter().map(|o| (o[1] as f64, o[0] as f64)).collect();
    chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(width))).map_err(super::err)?;
    if let Some(&p) = pts.first() {
        chart.draw_series(std::iter::once(Circle::new(p, 3, color.filled()))).map_err(super::err)?;
    }
    Ok(())
}

//! Kitchen end-effector paths: the hand's position from the observed joint angles (by the arm's kinematics), and a view of the kitchen from the front or from above with the seven handles marked.

use plotters::prelude::*;

use sisl_envs::kitchen::kinematics::ARM;
use sisl_envs::kitchen::model::HANDLE_SITES;
use sisl_envs::kitchen::{ArmKinematics, KitchenSim, KitchenWorld};

use super::hand_paths::{HandLine, View, draw_lines, draw_metre_mesh};

/// The hand's position (the end-effector site) at each observation of `path` (its first 7 entries the arm's joint angles).
pub fn hand_path(arm: &ArmKinematics, path: &[Vec<f32>]) -> Vec<[f64; 3]> {
    path.iter()
        .filter(|o| o.len() >= ARM)
        .map(|o| {
            let q: [f64; ARM] = std::array::from_fn(|i| o[i] as f64);
            let p = arm.end_effector(&q).translation;
            [p.x, p.y, p.z]
        })
        .collect()
}

/// The seven handles' positions at the reset state, with their names.
pub fn handles(world: &KitchenWorld) -> Vec<([f64; 3], &'static str)> {
    let sim = KitchenSim::new(&world.model, 1);
    HANDLE_SITES.iter().filter_map(|(name, site)| Some((sim.site_position(site)?, *name))).collect()
}

/// Draws `paths` (hand positions, each in its colour, the start a dot) on `area` seen from `view`,
/// with the handles as labelled crosses.
pub fn draw_hand_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    handles: &[([f64; 3], &str)],
    view: View,
    caption: &str,
    paths: &[HandLine],
) -> anyhow::Result<()> {
    // (x, z) from the front, (x, y) from above: axis range and label.
    let v = view.up_axis();
    let (range, label) = match view {
        View::Upright => (1.55..2.95, "z (m), up"),
        View::Above => (0.0..1.0, "y (m), into the kitchen"),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(-1.0..0.4, range)
        .map_err(super::err)?;
    draw_metre_mesh(&mut chart, label)?;
    draw_lines(&mut chart, view, paths)?;
    for (p, name) in handles {
        chart.draw_series(std::iter::once(Cross::new((p[0], p[v]), 6, RED.stroke_width(2)))).map_err(super::err)?;
        // (the two burners' knobs are one above the other: from above, the top one's name goes below)
        let below = if v == 1 && *name == "top burner" { -0.06 } else { 0.0 };
        let at = (p[0] + 0.015, p[v] + below);
        chart
            .draw_series(std::iter::once(Text::new(name.to_string(), at, ("sans-serif", 13).into_font().color(&RED))))
            .map_err(super::err)?;
    }
    Ok(())
}

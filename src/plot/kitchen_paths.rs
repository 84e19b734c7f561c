//! Kitchen end-effector paths: the hand's way through a set of episodes (from the observed joint angles, by the arm's kinematics) seen from the front and from above, with the seven handles marked.

use std::path::Path;

use plotters::prelude::*;

use sisl_envs::kitchen::kinematics::ARM;
use sisl_envs::kitchen::model::HANDLE_SITES;
use sisl_envs::kitchen::{ArmKinematics, KitchenSim, KitchenWorld};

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

/// A view of the kitchen: from the front (x, z) or from above (x, y).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KitchenView {
    Front,
    Above,
}

/// Draws `paths` (hand positions, each in its colour, the start a dot) on `area` seen from `view`,
/// with the handles as labelled crosses.
pub fn draw_hand_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    handles: &[([f64; 3], &str)],
    view: KitchenView,
    caption: &str,
    paths: &[(&[[f64; 3]], RGBColor)],
) -> anyhow::Result<()> {
    // (x, z) from the front, (x, y) from above: axis index, range and label.
    let (v, range, label) = match view {
        KitchenView::Front => (2, 1.55..2.95, "z (m), up"),
        KitchenView::Above => (1, 0.0..1.0, "y (m), into the kitchen"),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(-1.0..0.4, range)
        .map_err(super::err)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc(label)
        .label_style(("sans-serif", 13))
        .light_line_style(WHITE)
        .draw()
        .map_err(super::err)?;
    for (path, color) in paths {
        chart.draw_series(LineSeries::new(path.iter().map(|p| (p[0], p[v])), color.stroke_width(2))).map_err(super::err)?;
        if let Some(p) = path.first() {
            chart.draw_series(std::iter::once(Circle::new((p[0], p[v]), 4, BLACK.filled()))).map_err(super::err)?;
        }
    }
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

/// Draws `paths` (hand positions) into `file`: the front view beside the view from above, one
/// colour per path.
pub fn draw_hand_paths(file: &Path, world: &KitchenWorld, title: &str, paths: &[Vec<[f64; 3]>]) -> anyhow::Result<()> {
    let handles = handles(world);
    let root = BitMapBackend::new(file, (1400, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(super::err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(super::err)?;
    let coloured: Vec<_> = paths.iter().enumerate().map(|(i, p)| (p.as_slice(), super::palette(i))).collect();
    for (area, (view, caption)) in
        root.split_evenly((1, 2)).iter().zip([(KitchenView::Front, "from the front"), (KitchenView::Above, "from above")])
    {
        draw_hand_view(area, &handles, view, caption, &coloured)?;
    }
    root.present().map_err(super::err)?;
    Ok(())
}

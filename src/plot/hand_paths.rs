//! The hand's paths in the arm worlds (kitchen, office): where each observation puts the hand (the kitchen's by the arm's kinematics, the office's as observed), drawn over the world's scene from above and upright (the kitchen from the front, the office from the side).

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use sisl_envs::LoadedWorld;
use sisl_envs::kitchen::ArmKinematics;
use sisl_envs::office::env::OBS_EE;

use super::{kitchen_paths, office};

/// A view of an arm world: from above (x, y), or upright (x, z).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    Above,
    Upright,
}

impl View {
    /// The world axis drawn up the page (x is across in both).
    pub fn up_axis(self) -> usize {
        match self {
            View::Above => 1,
            View::Upright => 2,
        }
    }
}

/// A path of hand positions and its colour.
pub type HandLine<'a> = (&'a [[f64; 3]], RGBColor);

/// An arm world's scene, built once: what says where the hand is and what lies under its paths.
pub enum HandScene {
    /// The arm's kinematics, and the seven handles at the reset state with their names.
    Kitchen(Box<ArmKinematics>, Vec<([f64; 3], &'static str)>),
    /// The desk's tray, open box and closed drawer (the objects move from episode to episode).
    Office,
}

impl HandScene {
    /// The scene of an arm world; `None` for the mazes.
    pub fn of(world: &LoadedWorld) -> Option<HandScene> {
        match world {
            LoadedWorld::Kitchen(k) => Some(HandScene::Kitchen(Box::new(ArmKinematics::new(&k.model)), kitchen_paths::handles(k))),
            LoadedWorld::Office(_) => Some(HandScene::Office),
            LoadedWorld::Maze2d(_) | LoadedWorld::AntMaze(_) => None,
        }
    }

    /// The hand's position at each observation of `path`.
    pub fn path(&self, path: &[Vec<f32>]) -> Vec<[f64; 3]> {
        match self {
            HandScene::Kitchen(arm, _) => kitchen_paths::hand_path(arm, path),
            HandScene::Office => {
                path.iter().filter(|o| o.len() >= OBS_EE + 3).map(|o| std::array::from_fn(|k| o[OBS_EE + k] as f64)).collect()
            }
        }
    }

    /// The hand's position at one observation (NaN where the observation is too short).
    pub fn hand(&self, obs: &[f32]) -> [f64; 3] {
        self.path(&[obs.to_vec()]).first().copied().unwrap_or([f64::NAN; 3])
    }

    /// Draws `paths` (each in its colour, its start a black dot) over the scene seen from `view`.
    pub fn draw_view<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        view: View,
        caption: &str,
        paths: &[HandLine],
    ) -> anyhow::Result<()> {
        match self {
            HandScene::Kitchen(_, handles) => kitchen_paths::draw_hand_view(area, handles, view, caption, paths),
            HandScene::Office => {
                let axes = (0, view.up_axis());
                let mut chart = office::desk_chart(area, axes, caption, true)?;
                office::draw_desk(&mut chart, axes, 0.0, None)?;
                draw_lines(&mut chart, view, paths)
            }
        }
    }

    /// Draws `paths` into `file`: the upright view beside the view from above, one colour per path.
    pub fn draw_paths(&self, file: &Path, title: &str, paths: &[Vec<[f64; 3]>]) -> anyhow::Result<()> {
        let upright = match self {
            HandScene::Kitchen(..) => "from the front",
            HandScene::Office => "from the side",
        };
        let root = BitMapBackend::new(file, (1400, 720)).into_drawing_area();
        root.fill(&WHITE).map_err(super::err)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(super::err)?;
        let coloured: Vec<_> = paths.iter().enumerate().map(|(i, p)| (p.as_slice(), super::palette(i))).collect();
        for (area, (view, caption)) in root.split_evenly((1, 2)).iter().zip([(View::Upright, upright), (View::Above, "from above")]) {
            self.draw_view(area, view, caption, &coloured)?;
        }
        root.present().map_err(super::err)?;
        Ok(())
    }
}

/// The labelled axes of a scene chart in metres: x across, `y_desc` up.
pub fn draw_metre_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    y_desc: &str,
) -> anyhow::Result<()> {
    chart.configure_mesh().x_desc("x (m)").y_desc(y_desc).label_style(("sans-serif", 13)).light_line_style(WHITE).draw().map_err(super::err)
}

/// Draws each path in its colour on `chart` (x across, `view`'s axis up), its start a black dot.
pub fn draw_lines<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    view: View,
    paths: &[HandLine],
) -> anyhow::Result<()> {
    let v = view.up_axis();
    for (path, color) in paths {
        chart.draw_series(LineSeries::new(path.iter().map(|p| (p[0], p[v])), color.stroke_width(2))).map_err(super::err)?;
        if let Some(p) = path.first() {
            chart.draw_series(std::iter::once(Circle::new((p[0], p[v]), 4, BLACK.filled()))).map_err(super::err)?;
        }
    }
    Ok(())
}

//! The office drawn from its observations: the desk from above and from the side (tray, open box, drawer at its opening, the seven objects), and an episode as a strip of such frames with the gripper, each saying how many subtasks are credited and which is next.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use sisl_envs::office::env::{OBS_EE, OBS_FINGERS, OBS_GRIPPER_OPEN, credited_along, drawer_opening};
use sisl_envs::office::scene::{CONTAINER, DESK_TOP, DRAWER_CLOSED, DRAWER_HALF, DRAWER_TRAVEL, HANDLE_OFFSET, TRAY, object_bounds};
use sisl_envs::office::tasks::{OBJECTS, OfficeTask, Subtask};

/// One frame: its step, its observation and its caption.
pub type OfficeFrame = (usize, Vec<f32>, String);

fn subtask_name(s: Subtask) -> String {
    match s {
        Subtask::Pick(i) => format!("pick {}", OBJECTS[i]),
        Subtask::Place(i, g) => format!("place {} in {}", OBJECTS[i], g.name()),
        Subtask::DrawerOpen => "open the drawer".into(),
        Subtask::DrawerClosed => "close the drawer".into(),
    }
}

/// `count` evenly spaced frames (the first and the last included) of the observations `path`, each
/// captioned with the subtasks credited by then (the env's rule) and the next one.
pub fn frames(task: &OfficeTask, path: &[Vec<f32>], count: usize) -> Vec<OfficeFrame> {
    if path.is_empty() {
        return vec![];
    }
    let subtasks = task.subtasks();
    let refs: Vec<&[f32]> = path.iter().map(Vec::as_slice).collect();
    let credited = credited_along(task, &refs);
    let last = path.len() - 1;
    (0..count.max(1))
        .map(|k| if count <= 1 { last } else { k * last / (count - 1) })
        .map(|t| {
            let done = credited[t];
            let next = subtasks.get(done).map_or("all done".to_string(), |s| format!("next: {}", subtask_name(*s)));
            (t, path[t].clone(), format!("{done} of {} · {next}", subtasks.len()))
        })
        .collect()
}

const COLOURS: [RGBColor; 7] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

/// The chart of one view: `h` and `v` are the world axes across and up (0 = x, 1 = y, 2 = z), from
/// above (x, y) or from the side (x, z); with `axes`, labelled ones.
pub fn desk_chart<'a, DB: DrawingBackend + 'a>(
    area: &'a DrawingArea<DB, Shift>,
    (_, v): (usize, usize),
    caption: &str,
    axes: bool,
) -> anyhow::Result<DeskChart<'a, DB>> {
    let (hr, vr) = if v == 1 { ((-0.1, 0.95), (-0.42, 0.33)) } else { ((-0.1, 0.95), (-0.45, -0.05)) };
    let (size, labels) = if axes { (16, (40, 56)) } else { (12, (0, 0)) };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", size))
        .margin(4)
        .x_label_area_size(labels.0)
        .y_label_area_size(labels.1)
        .build_cartesian_2d(hr.0..hr.1, vr.0..vr.1)
        .map_err(super::err)?;
    if axes {
        super::hand_paths::draw_metre_mesh(&mut chart, if v == 1 { "y (m)" } else { "z (m), up" })?;
    }
    Ok(chart)
}

/// A view's chart: world metres across and up.
pub type DeskChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws the desk (from the side), the tray, the open box and the drawer `opening` open (its fraction),
/// and the objects at `objects` (an observation) where given.
pub fn draw_desk<DB: DrawingBackend>(
    chart: &mut DeskChart<'_, DB>,
    (h, v): (usize, usize),
    opening: f64,
    objects: Option<&[f32]>,
) -> anyhow::Result<()> {
    let grey = RGBColor(150, 150, 150);
    let rect = |c: [f64; 3], half: [f64; 3]| [(c[h] - half[h], c[v] - half[v]), (c[h] + half[h], c[v] + half[v])];
    let mut outline = |c: [f64; 3], half: [f64; 3], colour: RGBColor| {
        chart.draw_series(std::iter::once(Rectangle::new(rect(c, half), colour.stroke_width(2)))).map(|_| ()).map_err(super::err)
    };
    if v == 2 {
        outline([0.45, 0.0, DESK_TOP - 0.02], [0.6, 1.0, 0.02], grey)?;
    }
    let (t, th, tw) = TRAY;
    outline([t[0], t[1], t[2] + tw / 2.0], [th, th, tw / 2.0], grey)?;
    let (b, bh) = CONTAINER;
    outline([b[0], b[1], b[2] - 0.0], [bh, bh, 0.035], grey)?;
    let dx = DRAWER_CLOSED[0] + opening * DRAWER_TRAVEL;
    outline([DRAWER_CLOSED[0], 0.0, -0.35], [0.065, 0.075, 0.07], grey)?;
    outline([dx, 0.0, DRAWER_CLOSED[2] + 0.02], [DRAWER_HALF[0], DRAWER_HALF[1], 0.04], RGBColor(120, 80, 40))?;
    let handle = [dx + HANDLE_OFFSET[0], 0.0, DRAWER_CLOSED[2] + HANDLE_OFFSET[2]];
    outline(handle, [0.006, 0.07, 0.006], RGBColor(60, 40, 20))?;
    let Some(obs) = objects else { return Ok(()) };
    for (i, colour) in COLOURS.iter().enumerate() {
        let c = [obs[7 * i] as f64, obs[7 * i + 1] as f64, obs[7 * i + 2] as f64];
        let (low, high) = object_bounds(i);
        let corners = [(c[h] + low[h], c[v] + low[v]), (c[h] + high[h], c[v] + high[v])];
        chart.draw_series(std::iter::once(Rectangle::new(corners, colour.filled()))).map_err(super::err)?;
    }
    Ok(())
}

/// One frame's view: the desk at `obs`, and the gripper (the arm's base to the end effector, the two
/// fingers below it, red while closed).
fn view(area: &DrawingArea<BitMapBackend<'_>, Shift>, obs: &[f32], (h, v): (usize, usize), caption: &str) -> anyhow::Result<()> {
    let mut chart = desk_chart(area, (h, v), caption, false)?;
    draw_desk(&mut chart, (h, v), drawer_opening(obs), Some(obs))?;
    let rect = |c: [f64; 3], half: [f64; 3]| [(c[h] - half[h], c[v] - half[v]), (c[h] + half[h], c[v] + half[v])];
    let ee = [obs[OBS_EE] as f64, obs[OBS_EE + 1] as f64, obs[OBS_EE + 2] as f64];
    let finger = obs[OBS_FINGERS] as f64;
    let arm = RGBColor(60, 60, 60);
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![([0.6, 0.0, -0.33][h], [0.6, 0.0, -0.33][v]), (ee[h], ee[v])],
            arm.stroke_width(3),
        )))
        .map_err(super::err)?;
    let closed = obs[OBS_GRIPPER_OPEN] < 0.5;
    for side in [1.0, -1.0] {
        let c = [ee[0] + side * (finger - 0.003), ee[1], ee[2] - 0.03];
        let style = if closed { RED.filled() } else { arm.filled() };
        chart.draw_series(std::iter::once(Rectangle::new(rect(c, [0.008, 0.0145, 0.0275]), style))).map_err(super::err)?;
    }
    Ok(())
}

/// Draws the strip into `file`: the title and the objects' colours above, per frame the top view (x, y)
/// over the side view (x, z) and the caption.
pub fn draw_strip(file: &Path, title: &str, frames: &[OfficeFrame]) -> anyhow::Result<()> {
    let n = frames.len().max(1);
    let root = BitMapBackend::new(file, (240 * n as u32, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(super::err)?;
    let (head, body) = root.split_vertically(52);
    head.draw(&Text::new(title.to_string(), (12, 6), ("sans-serif", 16))).map_err(super::err)?;
    for (i, (name, colour)) in OBJECTS.iter().zip(COLOURS).enumerate() {
        let x = 12 + 95 * i as i32;
        head.draw(&Rectangle::new([(x, 32), (x + 10, 42)], colour.filled())).map_err(super::err)?;
        head.draw(&Text::new(name.to_string(), (x + 14, 30), ("sans-serif", 12))).map_err(super::err)?;
    }
    let (above, side) = body.split_vertically(280);
    for ((cell_above, cell_side), (step, obs, caption)) in
        above.split_evenly((1, n)).iter().zip(side.split_evenly((1, n)).iter()).zip(frames)
    {
        view(cell_above, obs, (0, 1), &format!("step {step}, from above"))?;
        view(cell_side, obs, (0, 2), "from the side")?;
        let (_, h) = cell_side.dim_in_pixel();
        cell_side.draw(&Text::new(caption.clone(), (6, h as i32 - 16), ("sans-serif", 11))).map_err(super::err)?;
    }
    root.present().map_err(super::err)?;
    Ok(())
}

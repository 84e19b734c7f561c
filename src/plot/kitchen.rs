//! A kitchen episode as a strip of frames: the arm, the handles and the kettle seen from the front and from above, each frame naming the subtasks its state satisfies.

use std::path::Path;

use plotters::prelude::*;

use sisl_envs::kitchen::physics::{NQ, NV, Shape};
use sisl_envs::kitchen::{KitchenSim, KitchenWorld, OrderedCredit};

use super::bodies;

/// One frame: its step, the shapes, and the satisfied subtasks' names.
pub type KitchenFrame = (usize, Vec<Shape>, String);

/// `count` evenly spaced frames (the first and the last included) of the positions `states`.
pub fn frames(world: &KitchenWorld, states: &[Vec<f64>], count: usize) -> Vec<KitchenFrame> {
    if states.is_empty() {
        return vec![];
    }
    let mut sim = KitchenSim::new(&world.model, 1);
    let last = states.len() - 1;
    let picks: Vec<usize> = (0..count.max(1)).map(|k| if count <= 1 { last } else { k * last / (count - 1) }).collect();
    picks
        .into_iter()
        .filter_map(|t| {
            let q: [f64; NQ] = states[t].get(..NQ)?.try_into().ok()?;
            sim.set_state(&q, &[0.0; NV]);
            let m = &world.model;
            let done: Vec<&str> = (0..m.subtasks.len())
                .filter(|&k| OrderedCredit::goal_distance(m, k, |i| q[i]) < m.completion_threshold)
                .map(|k| world.model.subtasks[k].name.as_str())
                .collect();
            let label = if done.is_empty() { "none satisfied".to_string() } else { done.join(", ") };
            Some((t, sim.skeleton(), label))
        })
        .collect()
}

/// Draws the strip into `file`: the title above, per frame the front view (x, z) over the top view (x, y).
pub fn draw_strip(file: &Path, title: &str, frames: &[KitchenFrame]) -> anyhow::Result<()> {
    let n = frames.len().max(1);
    let root = BitMapBackend::new(file, (230 * n as u32, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(super::err)?;
    let (head, body) = root.split_vertically(34);
    head.draw(&Text::new(title.to_string(), (12, 8), ("sans-serif", 17))).map_err(super::err)?;
    let (front, above) = body.split_vertically(263);
    for ((cell_front, cell_above), (step, shapes, done)) in
        front.split_evenly((1, n)).iter().zip(above.split_evenly((1, n)).iter()).zip(frames)
    {
        bodies::draw_projection(cell_front, shapes, (0, 2), (-0.35, 2.05), 0.75, &format!("step {step}, front"))?;
        bodies::draw_projection(cell_above, shapes, (0, 1), (-0.35, 0.3), 0.75, "from above")?;
        let (_, h) = cell_above.dim_in_pixel();
        cell_above.draw(&Text::new(done.clone(), (6, h as i32 - 18), ("sans-serif", 11))).map_err(super::err)?;
    }
    root.present().map_err(super::err)?;
    Ok(())
}

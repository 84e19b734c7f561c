//! A body made of spheres and capsules (the ant) drawn in one projection: each capsule as a thick segment, each sphere as a disc.

use plotters::coord::Shift;
use plotters::prelude::*;

/// A shape as a segment (a, b) in world coordinates and a radius; a sphere has a = b.
pub type Shape = ([f64; 3], [f64; 3], f64);

/// Draws `shapes` onto `area` projected on world axes (`h`, `v`) (0 = x, 1 = y, 2 = z), in a
/// square window of half-width `half` around `centre`, with the ground line at z = 0 when `v` is z.
pub fn draw_projection(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    shapes: &[Shape],
    (h, v): (usize, usize),
    centre: (f64, f64),
    half: f64,
    caption: &str,
) -> anyhow::Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 13))
        .margin(4)
        .build_cartesian_2d(centre.0 - half..centre.0 + half, centre.1 - half..centre.1 + half)
        .map_err(super::err)?;
    let (w, _) = area.dim_in_pixel();
    let px_per_m = w as f64 / (2.0 * half);
    if v == 2 {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(centre.0 - half, 0.0), (centre.0 + half, 0.0)], BLACK.stroke_width(2))))
            .map_err(super::err)?;
    }
    // Far shapes first, so that the near ones cover them (depth along the axis not drawn).
    let depth = 3 - h - v;
    let mut order: Vec<&Shape> = shapes.iter().collect();
    order.sort_by(|a, b| (a.0[depth] + a.1[depth]).total_cmp(&(b.0[depth] + b.1[depth])));
    let body = RGBColor(205, 150, 100);
    for (a, b, r) in order {
        let width = (2.0 * r * px_per_m).max(1.0) as u32;
        let (p, q) = ((a[h], a[v]), (b[h], b[v]));
        if a == b {
            chart.draw_series(std::iter::once(Circle::new(p, width / 2, RGBColor(80, 170, 110).filled()))).map_err(super::err)?;
        } else {
            chart.draw_series(std::iter::once(PathElement::new(vec![p, q], body.stroke_width(width)))).map_err(super::err)?;
            for end in [p, q] {
                chart.draw_series(std::iter::once(Circle::new(end, width / 2, body.filled()))).map_err(super::err)?;
            }
        }
    }
    Ok(())
}

//! Labelled scatter plots side by side (the t-SNE pictures): one colour per label, a legend where the labels have names.

use std::path::Path;

use plotters::prelude::*;

/// One panel: its caption, its points and each point's label.
pub struct ScatterPanel {
    pub caption: String,
    pub points: Vec<[f64; 2]>,
    pub labels: Vec<usize>,
}

/// Draws `panels` in a row into `file` under `title`; `names[label]` goes in each panel's legend
/// (no legend without names, e.g. one colour per task).
pub fn draw_scatter(file: &Path, title: &str, panels: &[ScatterPanel], names: Option<&[String]>) -> anyhow::Result<()> {
    let width = 620 * panels.len().max(1) as u32;
    let root = BitMapBackend::new(file, (width, 660)).into_drawing_area();
    root.fill(&WHITE).map_err(super::err)?;
    let root = root.titled(title, ("sans-serif", 20)).map_err(super::err)?;
    for (area, panel) in root.split_evenly((1, panels.len().max(1))).iter().zip(panels) {
        let (lo, hi) = panel.points.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), p| {
            ([lo[0].min(p[0]), lo[1].min(p[1])], [hi[0].max(p[0]), hi[1].max(p[1])])
        });
        let pad = |a: f64, b: f64| {
            let m = ((b - a) * 0.05).max(1e-6);
            if a.is_finite() { (a - m)..(b + m) } else { -1.0..1.0 }
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.caption, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(pad(lo[0], hi[0]), pad(lo[1], hi[1]))
            .map_err(super::err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("t-SNE 1")
            .y_desc("t-SNE 2")
            .x_labels(0)
            .y_labels(0)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(super::err)?;
        chart
            .draw_series(panel.points.iter().zip(&panel.labels).map(|(p, &l)| Circle::new((p[0], p[1]), 3, super::palette(l).filled())))
            .map_err(super::err)?;
        let Some(names) = names else { continue };
        let mut used: Vec<usize> = panel.labels.clone();
        used.sort_unstable();
        used.dedup();
        for l in used {
            let colour = super::palette(l);
            let name = names.get(l).cloned().unwrap_or_else(|| format!("label {l}"));
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(super::err)?
                .label(name)
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, colour.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(super::err)?;
    }
    root.present().map_err(super::err)?;
    Ok(())
}

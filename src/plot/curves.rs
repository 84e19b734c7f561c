//! Line charts of a run's metrics.csv columns against the step.

use std::path::Path;

use plotters::prelude::*;

/// Draws `columns` of `rows` (by header name) against the first column (named on the x axis by the
/// header's first name), one panel per group.
pub fn metrics_png(path: &Path, title: &str, header: &[String], rows: &[Vec<f64>], groups: &[(&str, &[&str])]) -> anyhow::Result<()> {
    super::init_fonts();
    let root = BitMapBackend::new(path, (1000, 320 * groups.len() as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(super::err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(super::err)?;
    let panels = root.split_evenly((groups.len(), 1));
    let col = |name: &str| header.iter().position(|h| h == name);
    let steps: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let (x0, x1) = (steps.first().copied().unwrap_or(0.0), steps.last().copied().unwrap_or(1.0).max(1.0));
    for (panel, (ylabel, names)) in panels.iter().zip(groups) {
        let series: Vec<(&str, Vec<(f64, f64)>)> = names
            .iter()
            .filter_map(|n| col(n).map(|c| (*n, rows.iter().map(|r| (r[0], r[c])).filter(|p| p.1.is_finite()).collect())))
            .collect();
        let ys = series.iter().flat_map(|(_, s)| s.iter().map(|p| p.1));
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
        let (lo, hi) = if lo.is_finite() { (lo, if hi > lo { hi } else { lo + 1.0 }) } else { (0.0, 1.0) };
        let pad = 0.05 * (hi - lo);
        let mut chart = ChartBuilder::on(panel)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, lo - pad..hi + pad)
            .map_err(super::err)?;
        chart
            .configure_mesh()
            .x_desc(header.first().map_or("step", String::as_str))
            .y_desc(*ylabel)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(super::err)?;
        for (i, (name, pts)) in series.into_iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(super::err)?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(super::err)?;
    }
    root.present().map_err(super::err)
}

/// One panel: each series against its index (1-based iteration), the y axis named `y_label`.
pub fn iteration_curves(path: &Path, title: &str, y_label: &str, names: &[String], series: &[Vec<f64>]) -> anyhow::Result<()> {
    let len = series.iter().map(Vec::len).max().unwrap_or(0);
    if len == 0 {
        return Ok(());
    }
    let rows: Vec<Vec<f64>> = (0..len)
        .map(|i| std::iter::once((i + 1) as f64).chain(series.iter().map(|s| s.get(i).copied().unwrap_or(f64::NAN))).collect())
        .collect();
    let header: Vec<String> = std::iter::once("iteration".to_string()).chain(names.iter().cloned()).collect();
    let cols: Vec<&str> = names.iter().map(String::as_str).collect();
    metrics_png(path, title, &header, &rows, &[(y_label, &cols)])
}

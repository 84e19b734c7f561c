//! Plotting with plotters into PNG files: the bundled font, a maze world's map as a chart background, the ant's bodies, a kitchen episode's frames, an office episode's frames, the hand's paths in both, line charts of metrics, labelled scatter plots, a run's learning curves and its test episodes on the maze.

pub mod bodies;
pub mod curves;
pub mod hand_paths;
pub mod kitchen;
pub mod kitchen_paths;
pub mod maze;
pub mod office;
pub mod run_curves;
pub mod scatter;
pub mod test_paths;

use std::sync::Once;

/// Registers the bundled DejaVu Sans (plotters draws text with ab_glyph and no system fonts).
pub fn init_fonts() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        let _ = plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes);
    });
}

/// Every picture of a finished run: the learning curves and the test tasks' paths.
pub fn run_plots(run_dir: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    run_curves::learning_curves(run_dir).context("plotting the learning curves")?;
    test_paths::test_paths(run_dir).context("drawing the test episodes")
}

/// Draws a PNG beside `out` with `draw`, then moves it there whole (a reader never sees half a
/// picture); `on_write` names a failure to write `out`.
pub fn write_png(
    out: &std::path::Path,
    draw: impl FnOnce(&std::path::Path) -> anyhow::Result<()>,
    on_write: impl FnOnce(std::io::Error) -> anyhow::Error,
) -> anyhow::Result<()> {
    init_fonts();
    let file = out.with_extension("drawing.png");
    let moved = draw(&file).and_then(|()| {
        let bytes = std::fs::read(&file)?;
        sisl_core::atomic_file::write_atomic(out, &bytes).map_err(on_write)
    });
    let _ = std::fs::remove_file(&file);
    moved
}

/// A plotting failure as one line.
pub fn err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("plotting: {e}")
}

/// The `i`th colour: Tableau's ten (matplotlib's default cycle, distinct for the labels of a
/// legend), then the 99-colour palette.
pub fn palette(i: usize) -> plotters::style::RGBColor {
    use plotters::style::{Color, Palette, Palette99, RGBColor};
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    if let Some(&(r, g, b)) = TAB10.get(i) {
        return RGBColor(r, g, b);
    }
    let c = Palette99::pick(i).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

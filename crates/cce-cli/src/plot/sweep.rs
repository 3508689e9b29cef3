//! The sweep chart: one row per cell, each seed's returned E\[J\] as a dot, filled when
//! certified and hollow when not; the row's label gives the certified count.

use super::{drawing, finite_range, padded, text_style, GRID_LINE, TICKS};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Pixels: the width, the height of one row, the label column and the margins.
const SWEEP_WIDTH: u32 = 1000;
const ROW: u32 = 26;
const LABELS: u32 = 330;
const MARGIN: u32 = 70;

/// The image size for `cells` rows.
pub(super) fn sweep_size(cells: usize) -> (u32, u32) {
    (SWEEP_WIDTH, 2 * MARGIN + ROW * cells.max(1) as u32)
}

/// One row of the chart: a sweep cell's settings and, per seed, the returned policy's
/// E\[J\] and whether it is certified.
pub struct SweepRow<'a> {
    /// The cell's values, one per axis.
    pub values: &'a [String],
    /// Per seed: E\[J\], certified.
    pub seeds: &'a [(f64, bool)],
}

const CERTIFIED: RGBColor = RGBColor(31, 119, 180);
const NOT_CERTIFIED: RGBColor = RGBColor(214, 39, 40);

pub(super) fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    cells: &[SweepRow],
    title: &str,
) -> anyhow::Result<()> {
    let x = padded(finite_range(cells.iter().flat_map(|c| c.seeds.iter().map(|s| s.0))));
    let n = cells.len() as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("{title}: returned E[J] per seed (filled: certified feasible; hollow: not)"),
            text_style(17.0),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(LABELS)
        .build_cartesian_2d(x.0..x.1, -0.5..n - 0.5)
        .map_err(drawing)?;
    let label = |y: &f64| {
        let i = y.round();
        if (y - i).abs() > 1e-9 || i < 0.0 || i >= n {
            return String::new();
        }
        let c = &cells[cells.len() - 1 - i as usize];
        let certified = c.seeds.iter().filter(|s| s.1).count();
        format!("{}  ({certified}/{} certified)", c.values.join(", "), c.seeds.len())
    };
    chart
        .configure_mesh()
        .x_labels(TICKS)
        .y_labels(cells.len().max(1) + 1)
        .y_label_formatter(&label)
        .x_desc("E[J] of the returned policy")
        .label_style(text_style(13.0))
        .bold_line_style(GRID_LINE)
        .light_line_style(WHITE)
        .draw()
        .map_err(drawing)?;
    for (row, cell) in cells.iter().enumerate() {
        let y = n - 1.0 - row as f64;
        for &(j, certified) in cell.seeds {
            let style = if certified { CERTIFIED.filled() } else { NOT_CERTIFIED.stroke_width(2) };
            chart.draw_series(std::iter::once(Circle::new((j, y), 5, style))).map_err(drawing)?;
        }
    }
    Ok(())
}

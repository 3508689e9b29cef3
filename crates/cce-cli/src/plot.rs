//! The plots of the `cce` command, drawn from the written `curves.csv` files:
//!
//! - [`learning_curves`]: one experiment, E\[J\] above H against the trajectories
//!   simulated, one line per algorithm (the mean over seeds) with its min-max spread
//!   shaded, the bound d dashed (the paper's Figure 1, one column);
//! - [`figure_grid`]: the Figure-1 grid, one such column per experiment;
//! - [`sweep_chart`]: a sweep's cells, each seed's E\[J\], certified or not;
//! - [`nav_trajectories`]: trajectories of the navigation scenario in the plane, with
//!   the goal disc G, the bad disc B and the start box.
//!
//! Each plot is written as PNG and, when asked, as SVG. Text uses DejaVu Sans embedded in
//! the binary (`assets/`), so no system font library is needed.
//!
//! Seeds are aggregated by [`seed_band`]: each seed's curve is interpolated linearly on
//! the union of the seeds' x values, and only inside its own range (never extrapolated),
//! then mean, min and max are taken over the seeds that cover each x.
//!
//! Layout: this file holds the public types and functions, the rendering to PNG/SVG and
//! the text helpers; `aggregate` the seed aggregation, `learning` the learning-curve
//! charts, `legend` the legend rows, `nav` the navigation plane.

mod aggregate;
mod learning;
mod legend;
mod nav;
mod sweep;

pub use aggregate::{seed_band, Band};
pub use sweep::SweepRow;

use crate::curves::CurveRow;
use anyhow::{bail, Context};
use learning::{draw_grid, draw_learning_curves, PanelData};
use nav::{draw_nav, NavLayout};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use std::sync::OnceLock;

/// One algorithm's rows of one experiment, all seeds.
#[derive(Clone, Debug)]
pub struct Series {
    /// The legend label; it also picks the colour (see [`label_color`]).
    pub label: String,
    pub rows: Vec<CurveRow>,
}

/// One experiment: a column of the Figure-1 grid.
#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    /// The constraint bound d (H <= d), drawn dashed; not drawn if non-finite.
    pub bound: f64,
    pub series: Vec<Series>,
}

/// The navigation scene: discs as (centre x, centre y, radius).
#[derive(Clone, Debug)]
pub struct NavScene {
    pub goal: (f64, f64, f64),
    pub bad: (f64, f64, f64),
    /// The start box: x0, x1, y0, y1.
    pub start: [f64; 4],
    pub title: String,
}

/// Values beyond this magnitude are treated like non-finite ones (not drawn), so that
/// axis ranges and pixel coordinates stay finite.
const LIMIT: f64 = 1e300;

/// Whether `v` can be drawn: finite and within [-LIMIT, LIMIT].
fn plottable(v: f64) -> bool {
    v.is_finite() && v.abs() <= LIMIT
}

/// The colour of an algorithm label: cce blue, cpo orange, trpo green, ppo_lagrangian
/// purple, any other label one of six further colours picked by a hash of the label (so
/// the same label has the same colour in every plot).
pub fn label_color(label: &str) -> RGBColor {
    const OTHERS: [RGBColor; 6] = [
        RGBColor(214, 39, 40),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    match label {
        "cce" => RGBColor(31, 119, 180),
        "cpo" => RGBColor(255, 127, 14),
        "trpo" => RGBColor(44, 160, 44),
        "ppo_lagrangian" => RGBColor(148, 103, 189),
        _ => {
            // FNV-1a: stable across runs and platforms, unlike std's hasher.
            let hash = label
                .bytes()
                .fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3));
            OTHERS[(hash % OTHERS.len() as u64) as usize]
        }
    }
}

// ---------------------------------------------------------------- public plots

/// Size of [`learning_curves`]' image.
const CURVES_SIZE: (u32, u32) = (900, 700);
/// Width of one column of [`figure_grid`], and its height.
const GRID_COLUMN: (u32, u32) = (360, 700);
/// The most columns [`figure_grid`] draws (the paper's Figure 1 has five).
const GRID_MAX_COLUMNS: usize = 5;
/// Width of [`nav_trajectories`]' image; its height follows the scene's aspect ratio.
const NAV_WIDTH: u32 = 900;

/// One experiment: E\[J\] above H against the trajectories simulated, one line per
/// algorithm with its spread over seeds, a legend, and the bound d dashed.
pub fn learning_curves(panel: &Panel, png: &Path, svg: Option<&Path>) -> anyhow::Result<()> {
    let data = PanelData::new(panel)?;
    render(png, svg, CURVES_SIZE, Plot::Curves(&data))
        .with_context(|| format!("plotting learning curves of `{}`", panel.title))
}

/// The Figure-1 grid: one column per experiment (at most five), E\[J\] above H, each with its
/// title, and one legend for all.
pub fn figure_grid(panels: &[Panel], png: &Path, svg: Option<&Path>) -> anyhow::Result<()> {
    if panels.is_empty() {
        bail!("figure grid: no panels to plot");
    }
    if panels.len() > GRID_MAX_COLUMNS {
        bail!("figure grid: at most {GRID_MAX_COLUMNS} panels fit, got {}", panels.len());
    }
    let data = panels.iter().map(PanelData::new).collect::<anyhow::Result<Vec<_>>>()?;
    let size = (GRID_COLUMN.0 * panels.len() as u32, GRID_COLUMN.1);
    render(png, svg, size, Plot::Grid(&data)).context("plotting the figure grid")
}

/// The navigation plane with G (green), B (red), the start box and each path as a thin
/// polyline, at equal aspect ratio. Non-finite points break a path (not drawn).
pub fn nav_trajectories(
    scene: &NavScene,
    paths: &[Vec<(f64, f64)>],
    png: &Path,
    svg: Option<&Path>,
) -> anyhow::Result<()> {
    let layout = NavLayout::new(scene, paths)?;
    render(png, svg, layout.size, Plot::Nav(scene, paths, &layout))
        .with_context(|| format!("plotting trajectories `{}`", scene.title))
}

/// A sweep's cells: each seed's returned E\[J\] per cell, filled when certified.
pub fn sweep_chart(cells: &[SweepRow], title: &str, png: &Path) -> anyhow::Result<()> {
    if cells.is_empty() {
        bail!("sweep chart: no cells to plot");
    }
    render(png, None, sweep::sweep_size(cells.len()), Plot::Sweep(cells, title))
        .with_context(|| format!("plotting the sweep of `{title}`"))
}

// ---------------------------------------------------------------- backends, fonts, text

/// The font family registered from the embedded font.
const FONT: &str = "sans-serif";

fn register_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = REGISTERED.get_or_init(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok()
    });
    if !*ok {
        bail!("the embedded font DejaVuSans.ttf could not be loaded");
    }
    Ok(())
}

/// What to draw: one of the public plots, checked and aggregated.
enum Plot<'a> {
    Curves(&'a PanelData),
    Grid(&'a [PanelData]),
    Nav(&'a NavScene, &'a [Vec<(f64, f64)>], &'a NavLayout),
    Sweep(&'a [SweepRow<'a>], &'a str),
}

impl Plot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()> {
        root.fill(&WHITE).map_err(drawing)?;
        match self {
            Plot::Curves(data) => draw_learning_curves(root, data),
            Plot::Grid(panels) => draw_grid(root, panels),
            Plot::Nav(scene, paths, layout) => draw_nav(root, scene, paths, layout),
            Plot::Sweep(cells, title) => sweep::draw_sweep(root, cells, title),
        }
    }
}

/// Draw `plot` into `png` and, if given, into `svg`.
fn render(png: &Path, svg: Option<&Path>, size: (u32, u32), plot: Plot) -> anyhow::Result<()> {
    register_font()?;
    let root = BitMapBackend::new(png, size).into_drawing_area();
    plot.draw(&root)?;
    root.present().map_err(drawing).with_context(|| format!("writing {}", png.display()))?;
    if let Some(svg) = svg {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        plot.draw(&root)?;
        root.present().map_err(drawing).with_context(|| format!("writing {}", svg.display()))?;
    }
    Ok(())
}

fn drawing<E: std::error::Error + Send + Sync>(error: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow::anyhow!("drawing failed: {error}")
}

fn text_style(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&BLACK)
}

/// Draw `text` centred on (x, y) of `area`.
fn centred_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    (x, y): (i32, i32),
    size: f64,
) -> anyhow::Result<()> {
    let style = text_style(size).pos(Pos::new(HPos::Center, VPos::Center));
    area.draw(&Text::new(text.to_string(), (x, y), style)).map_err(drawing)
}

/// Tick labels of the trajectories axis: 2500 -> "2.5k".
fn compact(v: f64) -> String {
    let trim = |v: f64| {
        let s = format!("{v:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".to_string()
        } else {
            s.to_string()
        }
    };
    match v.abs() {
        a if a >= 1e6 => format!("{}M", trim(v / 1e6)),
        a if a >= 1e3 => format!("{}k", trim(v / 1e3)),
        _ => trim(v),
    }
}

/// Decimals that the tick labels of the axis `lo..hi` with at most `labels` labels need:
/// as many as the finest tick (plotters puts ticks at 1, 2 or 5 times a power of ten).
fn tick_decimals(lo: f64, hi: f64, labels: usize) -> usize {
    let needed = |v: f64| {
        (0..8)
            .find(|&d| {
                let scaled = v * 10f64.powi(d);
                (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
            })
            .unwrap_or(8) as usize
    };
    RangedCoordf64::from(lo..hi).key_points(labels).into_iter().map(needed).max().unwrap_or(0)
}

/// `v` with `decimals` decimals, never "-0".
fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// The range of the plottable `values`; (0, 1) if there are none, widened if a single value.
fn finite_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|&v| plottable(v))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        (0.0, 1.0)
    } else if lo == hi {
        (lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0))
    } else {
        (lo, hi)
    }
}

/// `range` with 5% added at both ends.
fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Tick labels per axis of a chart (at most): x, y.
const TICKS: usize = 6;
const Y_TICKS: usize = 8;
/// Colour of the grid lines.
const GRID_LINE: RGBColor = RGBColor(225, 225, 225);

#[cfg(test)]
mod tests;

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
mod tests {
    use super::nav::{BAD, GOAL, PATH};
    use super::*;
    use std::path::PathBuf;

    fn row(
        algorithm: &str,
        seed: u64,
        iteration: u64,
        trajectories: u64,
        objective: f64,
        constraint: f64,
    ) -> CurveRow {
        CurveRow {
            algorithm: algorithm.to_string(),
            seed,
            iteration,
            trajectories,
            evaluations: iteration,
            objective,
            constraint,
            feasible: constraint <= -0.5,
            feasible_fraction: None,
            best_feasible_objective: None,
            max_std: 1.0,
            sampled_objective: None,
            sampled_constraint: None,
            population_objective: None,
            population_constraint: None,
            branch: None,
            wall_seconds: 0.0,
        }
    }

    /// 40 iterations of 3 seeds; each seed simulates a different number of trajectories
    /// per iteration, so their x values differ. One value of each seed is non-finite.
    fn series(label: &str, scale: f64, per_iteration: u64) -> Series {
        let mut rows = Vec::new();
        for seed in 0..3 {
            for i in 1..=40 {
                let t = i as f64;
                let objective = scale * (1.0 - (-t / 10.0).exp()) + seed as f64;
                let constraint = 0.2 - (1.0 - (-t * scale / 200.0).exp()) + 0.1 * seed as f64;
                let objective = if i == 7 + seed { f64::NAN } else { objective };
                let constraint = if i == 9 { f64::INFINITY } else { constraint };
                rows.push(row(label, seed, i, i * (per_iteration + seed), objective, constraint));
            }
        }
        Series { label: label.to_string(), rows }
    }

    fn panel(title: &str) -> Panel {
        Panel {
            title: title.to_string(),
            bound: -0.5,
            series: vec![series("cce", 20.0, 10), series("cpo", 12.0, 14)],
        }
    }

    fn out_dir(test: &str) -> anyhow::Result<PathBuf> {
        let dir = std::env::temp_dir().join("cce-plot-tests").join(test);
        std::fs::create_dir_all(&dir)?;
        Ok(dir)
    }

    /// Width, height and RGB pixels of a PNG.
    fn decode(path: &Path) -> anyhow::Result<(u32, u32, Vec<[u8; 3]>)> {
        let mut reader = png::Decoder::new(std::fs::File::open(path)?).read_info()?;
        let mut buffer = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buffer)?;
        anyhow::ensure!(info.color_type == png::ColorType::Rgb, "expected RGB, got {:?}", info.color_type);
        let pixels = buffer[..info.buffer_size()].chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
        Ok((info.width, info.height, pixels))
    }

    fn count(pixels: &[[u8; 3]], color: RGBColor) -> usize {
        pixels.iter().filter(|p| **p == [color.0, color.1, color.2]).count()
    }

    fn distinct(pixels: &[[u8; 3]]) -> usize {
        let mut values = pixels.to_vec();
        values.sort_unstable();
        values.dedup();
        values.len()
    }

    fn check_svg(path: &Path, text: &str) -> anyhow::Result<()> {
        let svg = std::fs::read_to_string(path)?;
        anyhow::ensure!(svg.contains("<svg"), "{} is not an SVG", path.display());
        anyhow::ensure!(svg.contains(text), "{} lacks the text {text}", path.display());
        Ok(())
    }

    #[test]
    fn seed_band_matches_a_hand_computed_case() {
        // Seed 1: (0, 0), (10, 1), (20, 2). Seed 2: (5, 4), (15, 6), and a NaN at 25 that
        // is dropped (so seed 2 does not reach 20). Rows out of order on purpose.
        let rows = vec![
            row("cce", 2, 2, 15, 6.0, 0.0),
            row("cce", 1, 1, 0, 0.0, 0.0),
            row("cce", 1, 3, 20, 2.0, 0.0),
            row("cce", 2, 1, 5, 4.0, 0.0),
            row("cce", 2, 3, 25, f64::NAN, 0.0),
            row("cce", 1, 2, 10, 1.0, 0.0),
        ];
        let band = seed_band(&rows, |r| r.objective);
        // x = 0: seed 1 only; 5: 0.5 and 4; 10: 1 and 5; 15: 1.5 and 6; 20: seed 1 only.
        assert_eq!(band.x, vec![0.0, 5.0, 10.0, 15.0, 20.0]);
        assert_eq!(band.seeds, vec![1, 2, 2, 2, 1]);
        let expect = |got: &[f64], want: &[f64]| {
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() < 1e-12, "got {got:?}, want {want:?}");
            }
        };
        expect(&band.mean, &[0.0, 2.25, 3.0, 3.75, 2.0]);
        expect(&band.lo, &[0.0, 0.5, 1.0, 1.5, 2.0]);
        expect(&band.hi, &[0.0, 4.0, 5.0, 6.0, 2.0]);
        assert_eq!(seed_band(&[], |r| r.objective).x, Vec::<f64>::new());
    }

    #[test]
    fn learning_curves_draws_both_algorithms() -> anyhow::Result<()> {
        let dir = out_dir("learning_curves")?;
        let (png, svg) = (dir.join("curves.png"), dir.join("curves.svg"));
        learning_curves(&panel("Experiment 1"), &png, Some(&svg))?;
        let (width, height, pixels) = decode(&png)?;
        assert_eq!((width, height), CURVES_SIZE);
        assert!(distinct(&pixels) > 50, "blank image: {} colours", distinct(&pixels));
        for label in ["cce", "cpo"] {
            let n = count(&pixels, label_color(label));
            assert!(n > 500, "{label}: {n} pixels of its colour");
        }
        assert_eq!(count(&pixels, label_color("trpo")), 0);
        check_svg(&svg, "Experiment 1")?;
        check_svg(&svg, "trajectories")
    }

    #[test]
    fn figure_grid_draws_one_column_per_panel() -> anyhow::Result<()> {
        let dir = out_dir("figure_grid")?;
        let (png, svg) = (dir.join("grid.png"), dir.join("grid.svg"));
        let mut third = panel("(c) exp 3");
        third.series.push(series("ppo_lagrangian", 8.0, 12));
        third.series.push(series("trpo", 25.0, 12));
        // Large trajectory counts, the same for every seed: tick labels like "20k".
        let mut second = panel("(b) exp 2");
        for series in &mut second.series {
            series.rows.iter_mut().for_each(|r| r.trajectories = 1000 * r.iteration);
        }
        let panels = [panel("(a) exp 1"), second, third];
        figure_grid(&panels, &png, Some(&svg))?;
        let (width, height, pixels) = decode(&png)?;
        assert_eq!((width, height), (3 * GRID_COLUMN.0, GRID_COLUMN.1));
        assert!(distinct(&pixels) > 50, "blank image: {} colours", distinct(&pixels));
        for label in ["cce", "cpo", "trpo", "ppo_lagrangian"] {
            let n = count(&pixels, label_color(label));
            assert!(n > 200, "{label}: {n} pixels of its colour");
        }
        // Each column holds curves: cce's colour appears in each third of the image.
        for column in 0..3 {
            let range = column * GRID_COLUMN.0..(column + 1) * GRID_COLUMN.0;
            let n = (0..height)
                .flat_map(|y| range.clone().map(move |x| (y * width + x) as usize))
                .filter(|&i| pixels[i] == [31, 119, 180])
                .count();
            assert!(n > 100, "column {column}: {n} cce pixels");
        }
        check_svg(&svg, "(b) exp 2")
    }

    #[test]
    fn nav_trajectories_draws_the_scene_at_equal_aspect() -> anyhow::Result<()> {
        let dir = out_dir("nav")?;
        let (png, svg) = (dir.join("nav.png"), dir.join("nav.svg"));
        let scene = NavScene {
            goal: (3.0, 0.0, 0.5),
            bad: (1.5, -0.6, 0.5),
            start: [-0.2, 0.2, -0.2, 0.2],
            title: "nav, experiment 1".to_string(),
        };
        // Arcs from the start box towards G, some passing above B; one has a NaN.
        let paths: Vec<Vec<(f64, f64)>> = (0..24)
            .map(|k| {
                let (x0, y0) = (-0.2 + 0.4 * (k % 6) as f64 / 5.0, -0.2 + 0.4 * (k / 6) as f64 / 3.0);
                let bend = 0.8 * (k as f64 / 23.0 - 0.3);
                (0..=30)
                    .map(|t| {
                        let s = t as f64 / 30.0;
                        if k == 5 && t == 12 {
                            return (f64::NAN, 0.0);
                        }
                        (x0 + s * (3.0 - x0), y0 * (1.0 - s) + bend * (std::f64::consts::PI * s).sin())
                    })
                    .collect()
            })
            .collect();
        nav_trajectories(&scene, &paths, &png, Some(&svg))?;
        let (width, height, pixels) = decode(&png)?;
        assert_eq!(width, NAV_WIDTH);
        assert!((300..1000).contains(&height), "height {height}");
        assert!(distinct(&pixels) > 20, "blank image: {} colours", distinct(&pixels));
        for color in [GOAL, BAD, PATH] {
            assert!(count(&pixels, color) > 200, "{color:?}: {} pixels", count(&pixels, color));
        }
        // G's outline is a circle on screen: its pixel box is square to within a few pixels.
        let goal: Vec<(u32, u32)> = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .filter(|&(x, y)| pixels[(y * width + x) as usize] == [GOAL.0, GOAL.1, GOAL.2])
            .collect();
        let span = |f: fn(&(u32, u32)) -> u32| {
            goal.iter().map(f).max().unwrap_or(0) - goal.iter().map(f).min().unwrap_or(0)
        };
        let (w, h) = (span(|p| p.0), span(|p| p.1));
        assert!(w > 50 && w.abs_diff(h) <= 3, "G's box is {w} x {h} pixels");
        check_svg(&svg, "nav, experiment 1")
    }

    #[test]
    fn empty_or_invalid_inputs_are_errors() -> anyhow::Result<()> {
        let dir = out_dir("errors")?;
        let png = dir.join("x.png");
        let no_series = Panel { title: "empty".to_string(), bound: -0.5, series: vec![] };
        assert!(learning_curves(&no_series, &png, None).is_err());
        let no_rows = Panel { series: vec![Series { label: "cce".to_string(), rows: vec![] }], ..panel("p") };
        let message =
            format!("{:#}", learning_curves(&no_rows, &png, None).err().ok_or(anyhow::anyhow!("ok"))?);
        assert!(message.contains("no rows"), "{message}");
        assert!(figure_grid(&[], &png, None).is_err());
        let six: Vec<Panel> = (0..6).map(|i| panel(&format!("{i}"))).collect();
        assert!(figure_grid(&six, &png, None).is_err());
        let scene = NavScene {
            goal: (3.0, 0.0, 0.5),
            bad: (1.5, -0.6, 0.5),
            start: [-0.2, 0.2, -0.2, 0.2],
            title: "t".into(),
        };
        assert!(nav_trajectories(&scene, &[], &png, None).is_err());
        assert!(nav_trajectories(&scene, &[vec![(f64::NAN, 1.0)]], &png, None).is_err());
        let bad_disc = NavScene { goal: (3.0, 0.0, -1.0), ..scene.clone() };
        assert!(nav_trajectories(&bad_disc, &[vec![(0.0, 0.0), (1.0, 1.0)]], &png, None).is_err());
        // Huge values are not drawn and do not break the axes.
        let mut huge = panel("huge");
        huge.series[0].rows[3].objective = f64::MAX;
        huge.series[1].rows[5].constraint = -1e308;
        huge.bound = 1.7e308;
        learning_curves(&huge, &png, None)?;
        nav_trajectories(&scene, &[vec![(0.0, 0.0), (f64::MAX, 1.0), (1.0, 1.0)]], &png, None)?;
        // A panel whose values are all non-finite still draws (nothing), without panicking.
        let mut nan = panel("nan");
        for s in &mut nan.series {
            s.rows.iter_mut().for_each(|r| r.objective = f64::NAN);
        }
        learning_curves(&nan, &png, None)
    }

    #[test]
    fn tick_labels() {
        assert_eq!(tick_decimals(0.0, 20.0, 6), 0);
        assert_eq!(tick_decimals(-0.6, 0.2, 6), 1);
        assert_eq!(fixed(-1e-17, 1), "0.0");
        assert_eq!(fixed(-0.25, 2), "-0.25");
        assert_eq!(compact(0.0), "0");
        assert_eq!(compact(250.0), "250");
        assert_eq!(compact(2500.0), "2.5k");
        assert_eq!(compact(40000.0), "40k");
        assert_eq!(compact(1.25e6), "1.25M");
    }
}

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
    let message = format!("{:#}", learning_curves(&no_rows, &png, None).err().ok_or(anyhow::anyhow!("ok"))?);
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

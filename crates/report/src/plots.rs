//! The report's figures as PNG files (plotters, bitmap backend, no system fonts).
//!
//! Text is drawn with the DejaVu Sans font shipped in `assets/` (Bitstream Vera licence, see
//! `assets/DejaVuSans-LICENSE.txt`) through plotters' `ab_glyph` feature, so a machine with only
//! Rust and gcc renders the same images: nothing here asks the system for a font. Every figure
//! carries a footer naming the machine and the config that produced it.
//!
//! The functions take prepared series (means, bands, layers), not run directories: aggregation
//! across seeds is the sections' job (`crate::sections`).

use std::path::Path;
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

pub const FONT: &str = "sans-serif";
static FONT_INIT: Once = Once::new();

/// Registers the bundled font with plotters (once per process).
pub fn init_font() {
    FONT_INIT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        // The bundled file is a valid TrueType font; a failure would show as missing text only.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, bytes);
    });
}

/// Colours: methods in order, then tasks (tab10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

pub fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("while drawing a figure: {e}")
}

/// A mean curve with its 95% band (`lo == hi == mean` where there is no band).
#[derive(Clone, Debug, Default)]
pub struct Curve {
    pub label: String,
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// The measured points behind the curve (every seed's evaluations), drawn as small dots.
    pub raw: Vec<(f64, f64)>,
}

/// One panel of stacked areas: `layers[k].1[j]` is layer k's height at `x[j]`. A label has
/// the same colour in every panel of a figure.
#[derive(Clone, Debug, Default)]
pub struct Stack {
    pub label: String,
    pub x: Vec<f64>,
    pub layers: Vec<(String, Vec<f64>)>,
}

/// One panel of point series, one series per name.
#[derive(Clone, Debug, Default)]
pub struct Scatter {
    pub label: String,
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

/// One heatmap panel: `values[row][col]`.
#[derive(Clone, Debug, Default)]
pub struct Heat {
    pub label: String,
    pub rows: Vec<String>,
    pub cols: Vec<String>,
    pub values: Vec<Vec<Option<f64>>>,
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        let pad = if lo.abs() > 1e-12 {
            lo.abs() * 0.1
        } else {
            1.0
        };
        return (lo - pad, hi + pad);
    }
    let pad = (hi - lo) * 0.05;
    (lo - pad, hi + pad)
}

/// Canvas with a title on top and the footer lines at the bottom; returns the plot area.
pub fn frame<'a>(
    root: &DrawingArea<BitMapBackend<'a>, Shift>,
    title: &str,
    footer: &[String],
) -> Result<DrawingArea<BitMapBackend<'a>, Shift>> {
    root.fill(&WHITE).map_err(err)?;
    let (top, rest) = root.split_vertically(34);
    top.draw_text(title, &(FONT, 22).into_font().color(&BLACK), (12, 6))
        .map_err(err)?;
    let (_, h) = rest.dim_in_pixel();
    let foot_h = 16 * footer.len() as u32 + 6;
    let (plot, foot) = rest.split_vertically(h.saturating_sub(foot_h));
    for (i, line) in footer.iter().enumerate() {
        foot.draw_text(
            line,
            &(FONT, 13).into_font().color(&RGBColor(90, 90, 90)),
            (12, 3 + 16 * i as i32),
        )
        .map_err(err)?;
    }
    Ok(plot)
}

/// An x-axis tick: whole numbers from 100 up (seconds, env steps), else at most 3 decimals.
fn x_tick(v: &f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Lines with shaded 95% bands, one per curve (e.g. eval return vs training seconds).
pub fn line_with_bands(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    footer: &[String],
    curves: &[Curve],
) -> Result<()> {
    init_font();
    let root = BitMapBackend::new(path, (960, 600)).into_drawing_area();
    let plot = frame(&root, title, footer)?;
    let (x0, x1) = range(curves.iter().flat_map(|c| c.x.iter().copied()));
    // The y range follows the means and the measured points; a band wider than that (few
    // seeds: t(0.975, 1) = 12.7) is clipped at the plot's edge rather than flattening the curves.
    let (y0, y1) = range(
        curves
            .iter()
            .flat_map(|c| c.mean.iter().copied().chain(c.raw.iter().map(|p| p.1))),
    );
    let mut chart = ChartBuilder::on(&plot)
        .margin(12)
        .margin_right(36) // room for the last x label, which is centred on the axis' end
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(x0.max(0.0).min(x1)..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_label_formatter(&x_tick)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for (i, c) in curves.iter().enumerate() {
        let col = color(i);
        if c.x.len() >= 2 && c.lo != c.hi {
            let mut poly: Vec<(f64, f64)> = c.x.iter().copied().zip(c.hi.iter().copied()).collect();
            poly.extend(c.x.iter().copied().zip(c.lo.iter().copied()).rev());
            chart
                .draw_series(std::iter::once(Polygon::new(poly, col.mix(0.12))))
                .map_err(err)?;
        }
        let pts: Vec<(f64, f64)> = c.x.iter().copied().zip(c.mean.iter().copied()).collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
            .map_err(err)?
            .label(c.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        chart
            .draw_series(
                c.raw
                    .iter()
                    .map(|&p| Circle::new(p, 2, col.mix(0.6).filled())),
            )
            .map_err(err)?;
        if pts.len() == 1 {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))
                .map_err(err)?;
        }
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// A colour index per label, shared by all panels (first appearance order), so a task has the
/// same colour in every method's panel.
fn shared_colors<'a>(labels: impl Iterator<Item = &'a String>) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for l in labels {
        if !names.contains(l) {
            names.push(l.clone());
        }
    }
    names
}

fn color_of(names: &[String], label: &str) -> RGBColor {
    color(names.iter().position(|n| n == label).unwrap_or(0))
}

pub fn panel_grid(n: usize) -> (usize, usize) {
    match n {
        0 | 1 => (1, 1),
        2 => (1, 2),
        3 => (1, 3),
        4 => (2, 2),
        _ => (n.div_ceil(3), 3),
    }
}

/// Stacked areas of shares summing to 1, one panel per method (the teacher's task
/// probabilities over iterations, the share of decisions per task over training seconds).
pub fn stacked_areas(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    footer: &[String],
    panels: &[Stack],
) -> Result<()> {
    init_font();
    let (rows, cols) = panel_grid(panels.len());
    let root = BitMapBackend::new(path, (440 * cols as u32 + 40, 380 * rows as u32 + 90))
        .into_drawing_area();
    let plot = frame(&root, title, footer)?;
    let names = shared_colors(panels.iter().flat_map(|p| p.layers.iter().map(|l| &l.0)));
    for (area, panel) in plot.split_evenly((rows, cols)).iter().zip(panels) {
        let x1 = panel
            .x
            .last()
            .copied()
            .unwrap_or(1.0)
            .max(panel.x.first().copied().unwrap_or(0.0) + 1.0);
        let x0 = panel.x.first().copied().unwrap_or(0.0);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.label, (FONT, 17))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, 0.0..1.0)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .draw()
            .map_err(err)?;
        let mut lower = vec![0.0; panel.x.len()];
        for (name, heights) in &panel.layers {
            let upper: Vec<f64> = lower.iter().zip(heights).map(|(l, h)| l + h).collect();
            let mut poly: Vec<(f64, f64)> =
                panel.x.iter().copied().zip(upper.iter().copied()).collect();
            poly.extend(panel.x.iter().copied().zip(lower.iter().copied()).rev());
            let col = color_of(&names, name);
            chart
                .draw_series(std::iter::once(Polygon::new(poly, col.mix(0.85).filled())))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], col.filled()));
            lower = upper;
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 11))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Point series, one panel per method (measured cost per step per task over iterations).
pub fn scatter_panels(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    footer: &[String],
    panels: &[Scatter],
) -> Result<()> {
    init_font();
    let (rows, cols) = panel_grid(panels.len());
    let root = BitMapBackend::new(path, (440 * cols as u32 + 40, 380 * rows as u32 + 90))
        .into_drawing_area();
    let plot = frame(&root, title, footer)?;
    let (y0, y1) = range(
        panels
            .iter()
            .flat_map(|p| p.series.iter().flat_map(|s| s.1.iter().map(|q| q.1))),
    );
    let y0 = y0.max(0.0).min(y1 * 0.5);
    let names = shared_colors(panels.iter().flat_map(|p| p.series.iter().map(|s| &s.0)));
    for (area, panel) in plot.split_evenly((rows, cols)).iter().zip(panels) {
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.1.iter().map(|q| q.0)));
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.label, (FONT, 17))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .draw()
            .map_err(err)?;
        for (name, pts) in &panel.series {
            let col = color_of(&names, name);
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, col.filled())))
                .map_err(err)?
                .label(name.clone())
                .legend(move |(x, y)| Circle::new((x + 6, y), 4, col.filled()));
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 11))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Blue (low) → yellow (high) colour for a value in [0, 1].
fn heat_color(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(lerp(49.0, 253.0), lerp(54.0, 231.0), lerp(149.0, 37.0))
}

/// Heatmaps with the value printed in each cell, one panel per method (the generalisation
/// matrix: difficulty rows × fidelity columns). The colour scale is shared by all panels.
pub fn heatmaps(path: &Path, title: &str, footer: &[String], panels: &[Heat]) -> Result<()> {
    init_font();
    let (rows, cols) = panel_grid(panels.len());
    let root = BitMapBackend::new(path, (400 * cols as u32 + 40, 360 * rows as u32 + 90))
        .into_drawing_area();
    let plot = frame(&root, title, footer)?;
    let (lo, hi) = range(
        panels
            .iter()
            .flat_map(|p| p.values.iter().flatten().flatten().copied()),
    );
    for (area, panel) in plot.split_evenly((rows, cols)).iter().zip(panels) {
        let (nr, nc) = (panel.rows.len().max(1), panel.cols.len().max(1));
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.label, (FONT, 17))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..nc as f64, 0.0..nr as f64)
            .map_err(err)?;
        let (col_names, row_names) = (panel.cols.clone(), panel.rows.clone());
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nc * 2 + 1)
            .y_labels(nr * 2 + 1)
            .x_label_formatter(&|x| name_at(&col_names, *x))
            .y_label_formatter(&|y| name_at(&row_names, *y))
            .x_desc("fidelity")
            .y_desc("difficulty")
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 13))
            .draw()
            .map_err(err)?;
        for (r, row) in panel.values.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                let (x, y) = (c as f64, r as f64);
                let t = v.map(|v| (v - lo) / (hi - lo));
                let fill = t.map_or(RGBColor(230, 230, 230), heat_color);
                let ink = if t.is_some_and(|t| t < 0.5) {
                    WHITE
                } else {
                    BLACK
                };
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        fill.filled(),
                    )))
                    .map_err(err)?;
                let text = v.map_or("n/a".to_string(), |v| format!("{v:.3}"));
                chart
                    .draw_series(std::iter::once(Text::new(
                        text,
                        (x + 0.35, y + 0.55),
                        (FONT, 15).into_font().color(&ink),
                    )))
                    .map_err(err)?;
            }
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

/// The name of the cell whose centre is at `x` (labels sit at half-integers).
fn name_at(names: &[String], x: f64) -> String {
    let frac = x - x.floor();
    if (frac - 0.5).abs() > 0.01 {
        return String::new();
    }
    names.get(x.floor() as usize).cloned().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn x_ticks_are_whole_from_100_and_trimmed_below() {
        assert_eq!(x_tick(&300000.0), "300000");
        assert_eq!(x_tick(&1250.4), "1250");
        assert_eq!(x_tick(&2.5), "2.5");
        assert_eq!(x_tick(&0.0), "0");
        assert_eq!(x_tick(&0.125), "0.125");
    }

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (w, h)
    }

    #[test]
    fn every_figure_kind_renders_a_png() {
        let dir = tempfile::tempdir().unwrap();
        // FICL_TEST_PLOTS=/some/dir keeps the figures for a look.
        let keep = std::env::var_os("FICL_TEST_PLOTS").map(std::path::PathBuf::from);
        let dir_path = keep.unwrap_or_else(|| dir.path().to_path_buf());
        let dir = &dir_path;
        let foot = vec!["machine: test".to_string(), "config: smoke".to_string()];
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let mean: Vec<f64> = x.iter().map(|v| v.sqrt()).collect();
        let curve = Curve {
            label: "ficl".into(),
            lo: mean.iter().map(|m| m - 0.3).collect(),
            hi: mean.iter().map(|m| m + 0.3).collect(),
            x: x.clone(),
            mean,
            raw: vec![(3.0, 2.0), (5.0, 2.5)],
        };
        let p = dir.join("a.png");
        line_with_bands(&p, "eval return", "s", "return", &foot, &[curve]).unwrap();
        assert_eq!(png_size(&p), (960, 600));

        let stack = Stack {
            label: "ficl".into(),
            x: x.clone(),
            layers: vec![("a".into(), vec![0.3; 20]), ("b".into(), vec![0.7; 20])],
        };
        let p = dir.join("b.png");
        stacked_areas(
            &p,
            "teacher",
            "iteration",
            "P(task)",
            &foot,
            &[stack.clone(), stack],
        )
        .unwrap();
        assert!(png_size(&p).0 > 800);

        let sc = Scatter {
            label: "ficl".into(),
            series: vec![("LF1".into(), vec![(1.0, 0.001), (2.0, 0.002)])],
        };
        let p = dir.join("c.png");
        scatter_panels(&p, "cost", "iteration", "s/step", &foot, &[sc]).unwrap();

        let heat = Heat {
            label: "ficl".into(),
            rows: vec!["near".into(), "far".into()],
            cols: vec!["LF1".into(), "HF".into()],
            values: vec![vec![Some(0.1), Some(0.2)], vec![None, Some(0.05)]],
        };
        let p = dir.join("d.png");
        heatmaps(&p, "generalisation", &foot, &[heat]).unwrap();
        assert_eq!(png_size(&p), (440, 450));
    }

    #[test]
    fn heat_colours_span_the_scale() {
        assert_eq!(heat_color(0.0), RGBColor(49, 54, 149));
        assert_eq!(heat_color(1.0), RGBColor(253, 231, 37));
        assert_eq!(heat_color(7.0), heat_color(1.0));
        assert_eq!(name_at(&["a".into(), "b".into()], 1.5), "b");
        assert_eq!(name_at(&["a".into(), "b".into()], 1.0), "");
    }
}

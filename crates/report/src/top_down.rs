//! Top-down maps of drone episodes: where the drone flew, the true goal with its goal radius,
//! and the offset target the agent is told. The report's still of each method's best run
//! (from `trajectories.csv`) and the map half of `ficl eval --video` frames are drawn here.

use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plots::{color, err, frame, init_font, panel_grid, FONT};

/// One episode on the map (x, y in m; the drone starts at the origin).
#[derive(Clone, Debug, Default)]
pub struct MapEpisode {
    pub points: Vec<(f64, f64)>,
    pub goal: (f64, f64),
    pub target: (f64, f64),
}

/// One map: its title and episodes, drawn in one colour each.
#[derive(Clone, Debug, Default)]
pub struct MapPanel {
    pub label: String,
    pub episodes: Vec<MapEpisode>,
    /// ε_g: the circle around each goal inside which the episode succeeds, m.
    pub goal_radius: f64,
}

const GOAL: RGBColor = RGBColor(200, 30, 30);

/// The map's x and y ranges: every point, goal (with its radius), target and the origin,
/// padded and widened so that a metre is as long on both axes of a `w × h` pixel area.
fn bounds(panel: &MapPanel, w: u32, h: u32) -> ((f64, f64), (f64, f64)) {
    let r = panel.goal_radius;
    let mut xs = vec![0.0];
    let mut ys = vec![0.0];
    for e in &panel.episodes {
        xs.extend(e.points.iter().map(|p| p.0));
        ys.extend(e.points.iter().map(|p| p.1));
        xs.extend([e.goal.0 - r, e.goal.0 + r, e.target.0]);
        ys.extend([e.goal.1 - r, e.goal.1 + r, e.target.1]);
    }
    let span = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let ((x0, x1), (y0, y1)) = (span(&xs), span(&ys));
    let pad = 0.06 * (x1 - x0).max(y1 - y0).max(1.0);
    let (mut x0, mut x1, mut y0, mut y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    let aspect = w.max(1) as f64 / h.max(1) as f64;
    let (dx, dy) = (x1 - x0, y1 - y0);
    if dx / dy < aspect {
        let grow = (dy * aspect - dx) / 2.0;
        x0 -= grow;
        x1 += grow;
    } else {
        let grow = (dx / aspect - dy) / 2.0;
        y0 -= grow;
        y1 += grow;
    }
    ((x0, x1), (y0, y1))
}

/// Draws `panel` on `area`: x to the right, y up; per episode, in its own colour, the path
/// (ending in a dot), the goal radius around the true goal (a red dot) and the told target (a
/// cross).
pub fn draw_map<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &MapPanel) -> Result<()> {
    let (w, h) = area.dim_in_pixel();
    let ((x0, x1), (y0, y1)) = bounds(panel, w.saturating_sub(60), h.saturating_sub(70));
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.label, (FONT, 16))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    // Whole metres, and few enough ticks that each label has ~55 px: plotters' default of ten
    // one-decimal labels ran into each other on a quarter-width panel.
    let ticks = |px: u32| (px / 55).clamp(2, 10) as usize;
    let metres = |v: &f64| format!("{v:.0}");
    chart
        .configure_mesh()
        .x_desc("x, m")
        .y_desc("y, m")
        .x_labels(ticks(w.saturating_sub(60)))
        .y_labels(ticks(h.saturating_sub(70)))
        .x_label_formatter(&metres)
        .y_label_formatter(&metres)
        .label_style((FONT, 11))
        .axis_desc_style((FONT, 12))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    for (k, e) in panel.episodes.iter().enumerate() {
        let col = color(k);
        let ring: Vec<(f64, f64)> = (0..=48)
            .map(|i| {
                let a = i as f64 / 48.0 * std::f64::consts::TAU;
                (
                    e.goal.0 + panel.goal_radius * a.cos(),
                    e.goal.1 + panel.goal_radius * a.sin(),
                )
            })
            .collect();
        chart
            .draw_series(std::iter::once(PathElement::new(
                ring,
                col.mix(0.7).stroke_width(1),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Circle::new(e.goal, 3, GOAL.filled())))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Cross::new(
                e.target,
                5,
                col.stroke_width(2),
            )))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                e.points.clone(),
                col.stroke_width(2),
            )))
            .map_err(err)?;
        if let Some(&last) = e.points.last() {
            chart
                .draw_series(std::iter::once(Circle::new(last, 3, col.filled())))
                .map_err(err)?;
        }
    }
    chart
        .draw_series(std::iter::once(TriangleMarker::new(
            (0.0, 0.0),
            6,
            BLACK.filled(),
        )))
        .map_err(err)?;
    Ok(())
}

/// The maps as one PNG, a panel each, under `title` with the `footer` lines.
pub fn map_panels(path: &Path, title: &str, footer: &[String], panels: &[MapPanel]) -> Result<()> {
    init_font();
    let (rows, cols) = panel_grid(panels.len());
    let root = BitMapBackend::new(path, (420 * cols as u32 + 40, 420 * rows as u32 + 110))
        .into_drawing_area();
    let plot = frame(&root, title, footer)?;
    let (legend, plot) = plot.split_vertically(20);
    legend
        .draw_text(
            "▲ start; per episode (one colour each): — path, ○ goal radius around the true goal (red dot), × told target (goal + offset)",
            &(FONT, 13).into_font().color(&RGBColor(60, 60, 60)),
            (12, 2),
        )
        .map_err(err)?;
    let areas = plot.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(panels) {
        draw_map(area, panel)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_hold_every_point_and_keep_metres_square() {
        let panel = MapPanel {
            label: "m".into(),
            episodes: vec![MapEpisode {
                points: vec![(0.0, 0.0), (10.0, 2.0), (30.0, -4.0)],
                goal: (40.0, 0.0),
                target: (44.0, 6.0),
            }],
            goal_radius: 8.0,
        };
        let ((x0, x1), (y0, y1)) = bounds(&panel, 400, 200);
        assert!(x0 < 0.0 && x1 > 48.0, "x {x0}..{x1}");
        assert!(y0 < -8.0 && y1 > 8.0, "y {y0}..{y1}");
        // 2:1 pixels → the x range is twice the y range.
        assert!(((x1 - x0) / (y1 - y0) - 2.0).abs() < 1e-9);
    }

    #[test]
    fn a_map_figure_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("map.png");
        let panel = MapPanel {
            label: "method".into(),
            episodes: vec![MapEpisode {
                points: vec![(0.0, 0.0), (5.0, 1.0)],
                goal: (12.0, 0.0),
                target: (10.0, 3.0),
            }],
            goal_radius: 8.0,
        };
        map_panels(&path, "t", &["footer".into()], &[panel.clone(), panel]).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
    }
}

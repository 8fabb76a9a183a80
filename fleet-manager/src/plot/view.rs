//! What a map (trajectories.png, compare.png's paths) shows and at what scale: the view around
//! the arena (or around everything drawn, for older runs without one) at equal metres per pixel
//! on both axes, its chart's layout, and the arena and obstacles drawn in metres.

use std::f64::consts::TAU;
use std::ops::Range;

use anyhow::Result;
use fleet_protocol::results::WorldLayout;
use fleet_protocol::scenario::Obstacle;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::palette;

use super::run_data::RunData;

/// A map's chart on `area`, `margin_right` pixels clear on its right.
pub fn map_builder<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    margin_right: u32,
) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
    let mut b = ChartBuilder::on(area);
    b.margin(10)
        .margin_right(margin_right)
        .x_label_area_size(50)
        .y_label_area_size(64);
    b
}

/// The plotting area's size in pixels, from a chart laid out as [`map_builder`]'s and not
/// drawn.
pub fn map_plot_size(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    margin_right: u32,
) -> Result<(u32, u32)> {
    let probe = map_builder(area, margin_right).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
    Ok(probe.plotting_area().dim_in_pixel())
}

/// The arena's walls and the obstacles, filled and outlined.
pub fn draw_world(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    world: &WorldLayout,
) -> Result<()> {
    let (w, h) = (world.size[0] / 2.0, world.size[1] / 2.0);
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(-w, -h), (w, -h), (w, h), (-w, h), (-w, -h)],
        palette::ARENA.stroke_width(2),
    )))?;
    for obstacle in &world.obstacles {
        let outline = obstacle_outline(obstacle);
        chart.draw_series(std::iter::once(Polygon::new(
            outline.clone(),
            palette::OBSTACLE.filled(),
        )))?;
        let mut edge = outline;
        edge.push(edge[0]);
        chart.draw_series(std::iter::once(PathElement::new(
            edge,
            palette::OBSTACLE_EDGE.stroke_width(1),
        )))?;
    }
    Ok(())
}

/// The corners of a box, or a circle as a polygon (64 sides: smooth at any zoom here).
pub fn obstacle_outline(obstacle: &Obstacle) -> Vec<(f64, f64)> {
    match *obstacle {
        Obstacle::Box {
            center,
            size,
            angle,
        } => {
            let (sin, cos) = angle.sin_cos();
            let (hx, hy) = (size[0] / 2.0, size[1] / 2.0);
            [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
                .iter()
                .map(|&(dx, dy)| {
                    (
                        center[0] + dx * cos - dy * sin,
                        center[1] + dx * sin + dy * cos,
                    )
                })
                .collect()
        }
        Obstacle::Circle { center, radius } => (0..64)
            .map(|k| {
                let a = TAU * k as f64 / 64.0;
                (center[0] + radius * a.cos(), center[1] + radius * a.sin())
            })
            .collect(),
    }
}

/// What must be in view: the arena, or (older runs without it) everything drawn.
pub fn bounds(run: &RunData) -> [Range<f64>; 2] {
    let (mut x, mut y) = match &run.summary.world {
        Some(w) => (
            -w.size[0] / 2.0..w.size[0] / 2.0,
            -w.size[1] / 2.0..w.size[1] / 2.0,
        ),
        None => (
            f64::INFINITY..f64::NEG_INFINITY,
            f64::INFINITY..f64::NEG_INFINITY,
        ),
    };
    let robots = run.summary.per_robot.iter();
    let poses = robots
        .flat_map(|r| [r.start, r.goal, r.final_pose])
        .map(|p| [p[0], p[1]]);
    let tracks = run
        .tracks
        .iter()
        .flat_map(|t| t.path.iter().chain(&t.reference).copied());
    for [px, py] in poses
        .chain(tracks)
        .filter(|p| p[0].is_finite() && p[1].is_finite())
    {
        x = x.start.min(px)..x.end.max(px);
        y = y.start.min(py)..y.end.max(py);
    }
    if !(x.start <= x.end && y.start <= y.end) {
        return [-1.0..1.0, -1.0..1.0];
    }
    // A margin, and at least a metre of view.
    let pad = 0.03 * (x.end - x.start).max(y.end - y.start).max(1.0);
    [x.start - pad..x.end + pad, y.start - pad..y.end + pad]
}

/// Widens the narrower range so that a metre is as many pixels along x as along y.
pub fn equal_aspect([x, y]: [Range<f64>; 2], (w, h): (u32, u32)) -> (Range<f64>, Range<f64>) {
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let per_pixel = ((x.end - x.start) / w).max((y.end - y.start) / h);
    let widen = |r: Range<f64>, pixels: f64| {
        let (mid, half) = ((r.start + r.end) / 2.0, per_pixel * pixels / 2.0);
        mid - half..mid + half
    };
    (widen(x, w), widen(y, h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::run_data::Track;

    #[test]
    fn equal_aspect_gives_both_axes_the_same_scale_and_keeps_the_view() {
        let (x, y) = equal_aspect([-5.0..5.0, -1.0..1.0], (800, 600));
        assert!(((x.end - x.start) / 800.0 - (y.end - y.start) / 600.0).abs() < 1e-12);
        assert_eq!(x, -5.0..5.0);
        assert!(y.start < -1.0 && y.end > 1.0 && (y.start + y.end).abs() < 1e-12);
        let (x, y) = equal_aspect([0.0..1.0, 10.0..30.0], (800, 600));
        assert_eq!(y, 10.0..30.0);
        assert!(((x.end - x.start) - 20.0 * 800.0 / 600.0).abs() < 1e-9);
    }

    #[test]
    fn a_rotated_box_has_its_corners_turned_about_its_centre() {
        let b = Obstacle::Box {
            center: [1.0, 2.0],
            size: [4.0, 2.0],
            angle: std::f64::consts::FRAC_PI_2,
        };
        let corners = obstacle_outline(&b);
        let expect = [(2.0, 0.0), (2.0, 4.0), (0.0, 4.0), (0.0, 0.0)];
        for (c, e) in corners.iter().zip(expect) {
            assert!(
                (c.0 - e.0).abs() < 1e-12 && (c.1 - e.1).abs() < 1e-12,
                "{corners:?}"
            );
        }
    }

    #[test]
    fn without_an_arena_the_view_holds_every_pose_and_path_with_a_margin() {
        let summary = crate::plot::run_data::tests::summary(2, &[]);
        assert!(summary.world.is_none());
        let mut tracks = vec![Track::default(), Track::default()];
        tracks[1].path = vec![[5.0, -3.0]];
        let run = RunData {
            summary,
            tracks,
            bands: Vec::new(),
            every_robot_has_error_line: true,
        };
        // Starts at the origin, goals at (0, 0) and (1, 0), a path point at (5, -3).
        let [x, y] = bounds(&run);
        assert!(x.start < 0.0 && x.end > 5.0 && y.start < -3.0 && y.end > 0.0);
        assert!(x.start > -0.5 && x.end < 5.5, "{x:?}");
    }
}

//! compare.png (`fleet compare`): several runs in one picture — their paths overlaid on one
//! arena (the first run's arena and obstacles), each run in its own colour and its robots in
//! shades of it, and their errors over time overlaid (per run the median over its robots and
//! the 10th–90th percentile band, or a line per robot for fleets of a few), with a legend
//! naming each run.

use std::ops::Range;
use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes;
use super::errors::y_range;
use super::font::{self, Anchor};
use super::legend::{self, Entry, Key};
use super::lines;
use super::palette;
use super::png_file;
use super::run_data::RunData;
use super::view::{bounds, draw_world, equal_aspect, map_builder, map_plot_size};

pub const SIZE: (u32, u32) = (1800, 900);
/// Pixels clear on the map's right.
const MARGIN_RIGHT: u32 = 16;
const TITLE_H: u32 = 46;
/// The paths' panel (left), the errors' panel (middle), the legend (right).
const PATHS_W: u32 = 860;
const LEGEND_W: u32 = 290;
/// Fleets up to this size get an error line per robot (in the run's shades); larger ones
/// their median and 10–90 % band.
pub const LINES_UP_TO: usize = 6;
/// A run with more robots not done than this has them told by its legend line, not ringed
/// (as trajectories.png: hundreds of rings hide the paths).
const RINGS_UP_TO: usize = 100;

/// A run as the picture shows it: its short name and what was read of it.
pub struct Shown<'a> {
    pub name: &'a str,
    pub run: &'a RunData,
}

pub fn draw(runs: &[Shown<'_>], out: &Path) -> Result<()> {
    let mut pixels = png_file::canvas(SIZE);
    paint(runs, &mut pixels)?;
    png_file::write(out, SIZE, &pixels)
}

/// Run `k`'s colour (never red: red marks the robots not done).
fn run_colour(k: usize, runs: usize) -> RGBColor {
    palette::robot(k, runs)
}

/// Robot `j`'s shade of `colour` in a fleet of `n`: from darker to lighter.
fn shade(colour: RGBColor, j: usize, n: usize) -> RGBColor {
    if n < 2 {
        return colour;
    }
    let t = j as f64 / (n - 1) as f64;
    if t < 0.5 {
        palette::darker(colour, 0.45 * (1.0 - 2.0 * t))
    } else {
        palette::lighter(colour, 0.45 * (2.0 * t - 1.0))
    }
}

fn paint(runs: &[Shown<'_>], pixels: &mut [u8]) -> Result<()> {
    let root = BitMapBackend::with_buffer(pixels, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let names: Vec<&str> = runs.iter().map(|r| r.name).collect();
    let mut scenarios: Vec<&str> = runs
        .iter()
        .map(|r| r.run.summary.scenario.as_str())
        .collect();
    scenarios.dedup();
    let title = format!(
        "{} — {}",
        crate::escape::escaped(&names.join(" vs ")),
        crate::escape::escaped(&scenarios.join(", "))
    );
    let centre = (SIZE.0 / 2) as i32;
    font::draw(&root, &title, (centre, 12), Anchor::TopCentre, axes::TITLE)?;
    let (_, body) = root.split_vertically(TITLE_H);
    let (paths_area, rest) = body.split_horizontally(PATHS_W);
    let (errors_area, legend_area) = rest.split_horizontally(SIZE.0 - PATHS_W - LEGEND_W);
    paint_paths(&root, &paths_area, runs)?;
    let clamped = paint_errors(&root, &errors_area, runs)?;
    legend::draw(&legend_area, 10, &entries(runs, clamped))?;
    root.present()?;
    Ok(())
}

fn paint_paths(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    runs: &[Shown<'_>],
) -> Result<()> {
    let view = runs
        .iter()
        .map(|r| bounds(r.run))
        .reduce(|[ax, ay], [bx, by]| [union(ax, bx), union(ay, by)])
        .unwrap_or([-1.0..1.0, -1.0..1.0]);
    let (x, y) = equal_aspect(view, map_plot_size(area, MARGIN_RIGHT)?);
    let step = axes::round_step((x.end - x.start).max(y.end - y.start), 10);
    let (x_ticks, y_ticks) = (axes::ticks_every(&x, step), axes::ticks_every(&y, step));
    let mut chart = map_builder(area, MARGIN_RIGHT).build_cartesian_2d(x, y)?;
    let frame = axes::Frame::new(
        chart.plotting_area().get_pixel_range(),
        &x_ticks,
        &y_ticks,
        |x, y| chart.backend_coord(&(x, y)),
    );
    frame.draw_grid(root, palette::GRID)?;
    if let Some(world) = runs.first().and_then(|r| r.run.summary.world.as_ref()) {
        draw_world(&mut chart, world)?;
    }
    // Goals and starts in grey (the runs of one scenario share them), then each run's paths
    // and final poses in its colour, later runs over earlier ones; the robots not done ringed
    // in red over everything.
    for shown in runs {
        for r in &shown.run.summary.per_robot {
            chart.draw_series(std::iter::once(Cross::new(
                (r.goal[0], r.goal[1]),
                4,
                palette::OBSTACLE_EDGE.stroke_width(1),
            )))?;
            chart.draw_series(std::iter::once(Circle::new(
                (r.start[0], r.start[1]),
                3,
                palette::OBSTACLE_EDGE.stroke_width(1),
            )))?;
        }
    }
    for (k, shown) in runs.iter().enumerate() {
        let colour = run_colour(k, runs.len());
        let n = shown.run.tracks.len();
        let width = path_width(k, runs.len(), n);
        for (j, track) in shown.run.tracks.iter().enumerate() {
            let style = shade(colour, j, n).stroke_width(width);
            lines::draw(&mut chart, track.path.iter().map(|p| (p[0], p[1])), style)?;
        }
        let ends = shown.run.summary.per_robot.iter();
        let dot = palette::darker(colour, 0.2).filled();
        chart.draw_series(ends.map(|r| Circle::new((r.final_pose[0], r.final_pose[1]), 3, dot)))?;
    }
    for shown in runs.iter().filter(|s| rings(s.run)) {
        let ends = shown.run.summary.per_robot.iter().filter(|r| !r.done);
        let ring = palette::FAILED.stroke_width(2);
        let size = if shown.run.tracks.len() <= 50 { 7 } else { 5 };
        let at = |r: &fleet_protocol::results::RobotResult| (r.final_pose[0], r.final_pose[1]);
        chart.draw_series(ends.map(|r| Circle::new(at(r), size, ring)))?;
    }
    frame.draw_axes(root, ("x (m)", "y (m)"))?;
    Ok(())
}

/// Run `k`'s path width of `runs` for a fleet of `n`: earlier runs wider, so that a later
/// run's path drawn on the same lane leaves the earlier one's showing at its edges.
fn path_width(k: usize, runs: usize, n: usize) -> u32 {
    let (thinnest, step) = if n <= 50 { (2, 2) } else { (1, 1) };
    let below = runs.saturating_sub(k + 1).min(3) as u32;
    thinnest + step * below
}

fn union(a: Range<f64>, b: Range<f64>) -> Range<f64> {
    a.start.min(b.start)..a.end.max(b.end)
}

/// Whether the run's robots not done are ringed (some are, and not too many).
fn rings(run: &RunData) -> bool {
    (1..=RINGS_UP_TO).contains(&run.not_done().len())
}

/// Whether the run gets an error line per robot.
fn lines_per_robot(run: &RunData) -> bool {
    run.tracks.len() <= LINES_UP_TO && run.every_robot_has_error_line
}

/// Draws the errors; true when some were under the axis's bottom (drawn at it).
fn paint_errors(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    runs: &[Shown<'_>],
) -> Result<bool> {
    let values = runs.iter().flat_map(|s| {
        let (lines, bands) = if lines_per_robot(s.run) {
            (&s.run.tracks[..], &[][..])
        } else {
            (&[][..], &s.run.bands[..])
        };
        let line_values = lines.iter().flat_map(|t| t.errors.iter().map(|p| p[1]));
        line_values.chain(bands.iter().flat_map(|b| [b.p10, b.median, b.p90]))
    });
    let (lo, hi, clamped) = y_range(values);
    let t_end = runs
        .iter()
        .flat_map(|s| {
            let lines = s
                .run
                .tracks
                .iter()
                .filter_map(|t| t.errors.last().map(|p| p[0]));
            lines.chain(s.run.bands.last().map(|b| b.t))
        })
        .fold(0.0, f64::max);
    let t_end = if t_end > 0.0 { t_end } else { 1.0 };
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .margin_right(24)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end, (lo..hi).log_scale())?;
    let frame = axes::Frame::new(
        chart.plotting_area().get_pixel_range(),
        &axes::linear_ticks(&(0.0..t_end), 8),
        &axes::log_ticks(&(lo..hi)),
        |x, y| chart.backend_coord(&(x, y)),
    );
    frame.draw_grid(root, palette::GRID)?;
    // Every band first, then every line, so no band covers another run's median; earlier
    // runs' lines wider, as their paths are.
    for (k, shown) in runs.iter().enumerate() {
        if lines_per_robot(shown.run) {
            continue;
        }
        let colour = run_colour(k, runs.len());
        let bands = &shown.run.bands;
        let upper = bands.iter().map(|b| (b.t, b.p90.max(lo)));
        let lower = bands.iter().rev().map(|b| (b.t, b.p10.max(lo)));
        chart.draw_series(std::iter::once(Polygon::new(
            upper.chain(lower).collect::<Vec<_>>(),
            colour.mix(0.22).filled(),
        )))?;
    }
    for (k, shown) in runs.iter().enumerate() {
        let colour = run_colour(k, runs.len());
        if lines_per_robot(shown.run) {
            let n = shown.run.tracks.len();
            let width = path_width(k, runs.len(), n);
            for (j, track) in shown.run.tracks.iter().enumerate() {
                let points = track.errors.iter().map(|p| (p[0], p[1].max(lo)));
                lines::draw(&mut chart, points, shade(colour, j, n).stroke_width(width))?;
            }
        } else {
            let median = shown.run.bands.iter().map(|b| (b.t, b.median.max(lo)));
            // Wider for earlier runs, as the paths: medians that agree show both colours.
            let width = path_width(k, runs.len(), 0) + 1;
            let pixels: Vec<(i32, i32)> = median.map(|p| chart.backend_coord(&p)).collect();
            brush(root, &pixels, colour, width)?;
        }
    }
    frame.draw_axes(root, ("time (s)", "error (m)"))?;
    Ok(clamped)
}

/// A wide line through `pixels` drawn with a round brush: one-pixel polylines offset over a
/// disc of the line's width. A median over a fleet wiggles from tick to tick, and as one wide
/// polygon (plotters' mitred joins) or a segment at a time (`lines::draw`) it comes out frayed.
fn brush(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    pixels: &[(i32, i32)],
    colour: RGBColor,
    width: u32,
) -> Result<()> {
    let r = (width as i32 - 1) / 2;
    let extra = (width as i32 - 1) % 2;
    for dx in -r..=r + extra {
        for dy in -r..=r + extra {
            if 4 * (dx * dx + dy * dy) > (width * width) as i32 {
                continue;
            }
            let shifted = pixels
                .iter()
                .map(|&(x, y)| (x + dx, y + dy))
                .collect::<Vec<_>>();
            root.draw(&PathElement::new(shifted, colour))?;
        }
    }
    Ok(())
}

fn entries(runs: &[Shown<'_>], clamped: bool) -> Vec<Entry> {
    let mut e = vec![Entry::new(Key::Heading, "Runs")];
    for (k, shown) in runs.iter().enumerate() {
        let colour = run_colour(k, runs.len());
        let s = &shown.run.summary;
        let n = s.per_robot.len();
        let done = s.per_robot.iter().filter(|r| r.done).count();
        e.push(Entry::new(
            Key::Line(colour, 4),
            crate::escape::escaped(shown.name).into_owned(),
        ));
        e.push(Entry::new(
            Key::Note,
            format!("   {done}/{n} done, {}, {:.1} s", s.ended_by, s.sim_time_s),
        ));
    }
    e.push(Entry::new(Key::Note, ""));
    e.push(Entry::new(Key::Heading, "Paths (left panel)"));
    e.push(Entry::new(
        Key::Note,
        "a run's robots in shades of its colour,",
    ));
    e.push(Entry::new(
        Key::Note,
        "earlier runs wider, under later ones",
    ));
    e.push(Entry::new(
        Key::Dot(run_colour(0, runs.len())),
        "final pose",
    ));
    e.push(Entry::new(Key::Goal(palette::OBSTACLE_EDGE), "goal"));
    e.push(Entry::new(Key::Ring(palette::OBSTACLE_EDGE), "start"));
    if runs.iter().any(|r| rings(r.run)) {
        e.push(Entry::new(
            Key::Ring(palette::FAILED),
            "final pose, not done",
        ));
    }
    if runs.iter().any(|r| r.run.not_done().len() > RINGS_UP_TO) {
        e.push(Entry::new(
            Key::Note,
            format!("(not ringed: over {RINGS_UP_TO} not done)"),
        ));
    }
    if runs
        .first()
        .and_then(|r| r.run.summary.world.as_ref())
        .is_some_and(|w| !w.obstacles.is_empty())
    {
        e.push(Entry::new(
            Key::Fill(palette::OBSTACLE.to_rgba()),
            "obstacle (first run's)",
        ));
    }
    e.push(Entry::new(Key::Note, ""));
    e.push(Entry::new(Key::Heading, "Error over time (middle panel)"));
    e.push(Entry::new(Key::Note, "to the reference while tracking,"));
    e.push(Entry::new(Key::Note, "else to the goal position"));
    let colour = run_colour(0, runs.len());
    if runs.iter().any(|r| !lines_per_robot(r.run)) {
        e.push(Entry::new(Key::Line(colour, 3), "median over the robots"));
        e.push(Entry::new(
            Key::Fill(colour.mix(0.22)),
            "10th–90th percentile",
        ));
    }
    if runs.iter().any(|r| lines_per_robot(r.run)) {
        e.push(Entry::new(
            Key::Line(colour, 2),
            format!("a robot (fleets of {LINES_UP_TO} or fewer)"),
        ));
    }
    if clamped {
        e.push(Entry::new(Key::Note, "errors under the axis drawn at it"));
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shades_run_from_darker_to_lighter_through_the_colour() {
        let c = RGBColor(100, 150, 200);
        assert_eq!(shade(c, 0, 1), c);
        let (first, mid, last) = (shade(c, 0, 5), shade(c, 2, 5), shade(c, 4, 5));
        assert_eq!(mid, c);
        assert!(first.0 < c.0 && first.2 < c.2, "{first:?}");
        assert!(last.0 > c.0 && last.2 > c.2, "{last:?}");
    }

    #[test]
    fn earlier_runs_are_drawn_wider_and_the_last_at_the_plain_width() {
        assert_eq!(
            (0..3).map(|k| path_width(k, 3, 36)).collect::<Vec<_>>(),
            [6, 4, 2]
        );
        assert_eq!(
            (0..2).map(|k| path_width(k, 2, 500)).collect::<Vec<_>>(),
            [2, 1]
        );
        assert_eq!(path_width(0, 9, 36), 8, "capped");
    }

    #[test]
    fn robots_not_done_are_ringed_unless_there_are_none_or_too_many() {
        let run = |robots: usize, failed: &[usize]| RunData {
            summary: crate::plot::run_data::tests::summary(robots, failed),
            tracks: vec![Default::default(); robots],
            bands: Vec::new(),
            every_robot_has_error_line: robots <= LINES_UP_TO,
        };
        assert!(!rings(&run(4, &[])));
        assert!(rings(&run(4, &[2])));
        let many: Vec<usize> = (0..=RINGS_UP_TO).collect();
        assert!(rings(&run(200, &many[1..])));
        assert!(!rings(&run(200, &many)));
        assert!(lines_per_robot(&run(4, &[])) && !lines_per_robot(&run(36, &[])));
    }

    #[test]
    fn each_run_has_its_own_colour_and_none_is_red() {
        let colours: Vec<_> = (0..4).map(|k| run_colour(k, 4)).collect();
        for (i, a) in colours.iter().enumerate() {
            assert_ne!(*a, palette::FAILED);
            assert!(colours[i + 1..].iter().all(|b| b != a));
        }
    }
}

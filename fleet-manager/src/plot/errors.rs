//! errors.png: each robot's error over time (to its reference while it tracks one, else to
//! its goal) — a line per robot for small fleets, percentile bands over the fleet for large
//! ones — on a log scale, since errors fall from metres to millimetres.

use std::path::Path;

use anyhow::Result;
use plotters::prelude::*;

use super::axes;
use super::bands::Band;
use super::font::{self, Anchor};
use super::legend::{self, Entry, Key};
use super::lines;
use super::palette;
use super::png_file;
use super::run_data::RunData;

pub const SIZE: (u32, u32) = (1200, 700);
const LEGEND_W: u32 = 270;
const TITLE_H: u32 = 46;
/// Errors below this are drawn at it (a log scale has no zero).
const FLOOR: f64 = 1e-4;
/// Fleets up to this size get a legend line per robot.
const NAMED: usize = 12;

pub fn draw(run: &RunData, out: &Path) -> Result<()> {
    let mut pixels = png_file::canvas(SIZE);
    paint(run, &mut pixels)?;
    png_file::write(out, SIZE, &pixels)
}

fn paint(run: &RunData, pixels: &mut [u8]) -> Result<()> {
    let s = &run.summary;
    let n = s.per_robot.len();
    let root = BitMapBackend::with_buffer(pixels, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!("{}: error over time — {}", s.scenario, super::outcome(s));
    let centre = (SIZE.0 / 2) as i32;
    font::draw(&root, &title, (centre, 12), Anchor::TopCentre, axes::TITLE)?;
    let (_, body) = root.split_vertically(TITLE_H);
    let (chart_area, legend_area) = body.split_horizontally(SIZE.0 - LEGEND_W);

    let lines: Vec<(usize, &[[f64; 2]])> = run
        .tracks
        .iter()
        .enumerate()
        .filter(|(_, t)| !t.errors.is_empty())
        .map(|(i, t)| (i, t.errors.as_slice()))
        .collect();
    let values = lines.iter().flat_map(|(_, l)| l.iter().map(|p| p[1]));
    let (lo, hi, clamped) = if run.every_robot_has_error_line {
        y_range(values)
    } else {
        y_range(values.chain(run.bands.iter().flat_map(|b| [b.p10, b.max])))
    };
    let t_end = lines
        .iter()
        .filter_map(|(_, l)| l.last().map(|p| p[0]))
        .chain(run.bands.last().map(|b| b.t))
        .fold(0.0, f64::max);
    let t_end = if t_end > 0.0 {
        t_end
    } else {
        s.sim_time_s.max(1.0)
    };

    let mut chart = ChartBuilder::on(&chart_area)
        .margin(10)
        .margin_right(24)
        .x_label_area_size(56)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..t_end, (lo..hi).log_scale())?;
    let frame = axes::Frame::new(
        chart.plotting_area().get_pixel_range(),
        &axes::linear_ticks(&(0.0..t_end), 10),
        &axes::log_ticks(&(lo..hi)),
        |x, y| chart.backend_coord(&(x, y)),
    );
    frame.draw_grid(&root, palette::GRID)?;
    let at = |p: &[f64; 2]| (p[0], p[1].max(lo));

    if !run.every_robot_has_error_line {
        let spread = |from: fn(&Band) -> f64, to: fn(&Band) -> f64| {
            let upper = run.bands.iter().map(|b| (b.t, to(b).max(lo)));
            let lower = run.bands.iter().rev().map(|b| (b.t, from(b).max(lo)));
            upper.chain(lower).collect::<Vec<_>>()
        };
        let outer = spread(|b| b.p90, |b| b.max);
        let inner = spread(|b| b.p10, |b| b.p90);
        chart.draw_series(std::iter::once(Polygon::new(
            outer,
            palette::SPREAD.mix(0.2).filled(),
        )))?;
        chart.draw_series(std::iter::once(Polygon::new(
            inner,
            palette::SPREAD.mix(0.4).filled(),
        )))?;
        chart.draw_series(LineSeries::new(
            run.bands.iter().map(|b| (b.t, b.median.max(lo))),
            palette::darker(palette::SPREAD, 0.3).stroke_width(2),
        ))?;
    }
    // Robots done first, so the ones not done are drawn over them.
    for pass_failed in [false, true] {
        for &(i, line) in &lines {
            let r = &s.per_robot[i];
            if r.done == pass_failed {
                continue;
            }
            let style = match (r.done, run.every_robot_has_error_line) {
                (true, _) => palette::robot(i, n).stroke_width(if n <= 12 { 2 } else { 1 }),
                (false, true) => palette::FAILED.stroke_width(3),
                (false, false) => palette::FAILED.mix(0.8).stroke_width(1),
            };
            lines::draw(&mut chart, line.iter().map(at), style)?;
        }
    }

    frame.draw_axes(&root, ("time (s)", "error (m)"))?;
    let mut e = entries(run)?;
    if clamped {
        e.push(Entry::new(
            Key::Note,
            format!("errors under {} m drawn at it", axes::label(lo)),
        ));
    }
    legend::draw(&legend_area, 10, &e)?;
    root.present()?;
    Ok(())
}

fn entries(run: &RunData) -> Result<Vec<Entry>> {
    let s = &run.summary;
    let n = s.per_robot.len();
    let failed = run.not_done();
    let mut e = vec![
        Entry::new(Key::Heading, "Error of a robot:"),
        Entry::new(Key::Note, "to its reference while tracking,"),
        Entry::new(Key::Note, "else to its goal position"),
        Entry::new(Key::Note, ""),
    ];
    if run.every_robot_has_error_line {
        if n <= NAMED {
            for (i, r) in s.per_robot.iter().enumerate() {
                let (colour, width) = if r.done {
                    (palette::robot(i, n), 2)
                } else {
                    (palette::FAILED, 3)
                };
                let outcome = if r.done { "" } else { ", NOT DONE" };
                e.push(Entry::new(
                    Key::Line(colour, width),
                    format!("robot {} ({}){outcome}", r.id, r.task),
                ));
            }
        } else {
            e.push(Entry::new(
                Key::Line(palette::robot(0, n), 1),
                "one line per robot",
            ));
            e.push(Entry::new(Key::Note, "(colours as in trajectories.png)"));
            if !failed.is_empty() {
                e.push(Entry::new(Key::Line(palette::FAILED, 3), "not done"));
            }
        }
    } else {
        e.push(Entry::new(Key::Heading, format!("Over the {n} robots:")));
        e.push(Entry::new(
            Key::Line(palette::darker(palette::SPREAD, 0.3), 2),
            "median",
        ));
        e.push(Entry::new(
            Key::Fill(palette::SPREAD.mix(0.4)),
            "10th–90th percentile",
        ));
        e.push(Entry::new(
            Key::Fill(palette::SPREAD.mix(0.2)),
            "90th percentile–max",
        ));
        if run.tracks.iter().any(|t| !t.errors.is_empty()) {
            e.push(Entry::new(
                Key::Line(palette::FAILED, 1),
                "a robot not done",
            ));
        }
    }
    if !failed.is_empty() && n > NAMED {
        e.extend(legend::not_done(&failed, n, LEGEND_W, 8)?);
    }
    Ok(e)
}

/// The log axis's range over `values`: whole decades around them, the bottom no lower than
/// `FLOOR`; true when some value is below the bottom (drawn at it).
pub(super) fn y_range(values: impl Iterator<Item = f64>) -> (f64, f64, bool) {
    let (mut min, mut max, mut zero) = (f64::INFINITY, 0.0f64, false);
    for v in values.filter(|v| v.is_finite()) {
        if v > 0.0 {
            min = min.min(v);
            max = max.max(v);
        } else {
            zero = true;
        }
    }
    if max <= 0.0 {
        return (FLOOR, 1.0, zero);
    }
    let lo = 10f64.powf(min.log10().floor()).max(FLOOR);
    let hi = 10f64.powf(max.log10().ceil()).max(lo * 10.0);
    (lo, hi, zero || min < lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_range_covers_the_values_in_whole_decades_above_the_floor() {
        assert_eq!(y_range([0.003, 2.5].into_iter()), (0.001, 10.0, false));
        assert_eq!(y_range([0.0, 0.5].into_iter()), (0.1, 1.0, true));
        assert_eq!(y_range([1e-7, 0.5].into_iter()), (FLOOR, 1.0, true));
        assert_eq!(y_range([0.0].into_iter()), (FLOOR, 1.0, true));
        assert_eq!(y_range([1.0].into_iter()), (1.0, 10.0, false));
    }
}

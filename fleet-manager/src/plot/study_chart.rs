//! study.png: each metric of a study against its first varied setting, one line and band per
//! combination of the other settings (the mean over the seeds ± one standard deviation), a
//! panel per metric, so that a glance says which gains win and how much the seeds spread.
//! Without a varied setting, each metric against the seed.

use std::path::Path;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes;
use super::font::{self, Anchor};
use super::legend::{self, Entry, Key};
use super::palette;
use super::png_file;
use crate::study::file::{Combine, Study};
use crate::study::table::{Cell, RunRow};
use crate::study::values::Value;

const PANEL: (u32, u32) = (560, 330);
const LEGEND_W: u32 = 300;
const TITLE_H: u32 = 50;

/// A line of the picture: its name and its points (x, mean, sd) in x's order.
struct Series {
    name: String,
    points: Vec<(f64, f64, Option<f64>)>,
}

/// The picture's size for `panels` panels (two columns).
fn size(panels: usize) -> (u32, u32) {
    let cols = panels.clamp(1, 2) as u32;
    let rows = panels.div_ceil(2).max(1) as u32;
    (cols * PANEL.0 + LEGEND_W, TITLE_H + rows * PANEL.1)
}

pub fn draw(study: &Study, rows: &[RunRow<'_>], cells: &[Cell<'_>], out: &Path) -> Result<()> {
    super::font::register()?;
    let metrics: Vec<usize> = (0..study.metrics.len())
        .filter(|&m| rows.iter().any(|r| r.values[m].is_some()))
        .collect();
    let dims = size(metrics.len());
    let mut pixels = png_file::canvas(dims);
    {
        let root = BitMapBackend::with_buffer(&mut pixels, dims).into_drawing_area();
        root.fill(&WHITE)?;
        let finished = rows.iter().filter(|r| r.state.summary().is_some()).count();
        let title = format!(
            "study {}: {} — {finished}/{} runs finished",
            study.name,
            study.scenario_as_given,
            rows.len()
        );
        font::draw(
            &root,
            &title,
            ((dims.0 / 2) as i32, 12),
            Anchor::TopCentre,
            axes::TITLE,
        )?;
        let x_name = study.vary.first().map_or("seed", |(k, _)| k.as_str());
        let names = series_names(study);
        for (slot, &m) in metrics.iter().enumerate() {
            let series = series_of(study, rows, cells, m);
            let (col, row) = ((slot % 2) as i32, (slot / 2) as i32);
            let x0 = col * PANEL.0 as i32;
            let y0 = TITLE_H as i32 + row * PANEL.1 as i32;
            let area = root.clone().shrink((x0, y0), PANEL);
            panel(&root, &area, study.metrics[m].label(), x_name, &series)?;
        }
        let legend_area = root.clone().shrink(
            ((dims.0 - LEGEND_W) as i32, TITLE_H as i32),
            (LEGEND_W, dims.1 - TITLE_H),
        );
        legend::draw(&legend_area, 10, &entries(study, &names))?;
        root.present()?;
    }
    png_file::write(out, dims, &pixels)
}

/// The x value of a cell's first setting (its position in the list when not a number).
fn x_of(study: &Study, cell: &Cell<'_>) -> f64 {
    let Some((_, values)) = study.vary.first() else {
        return cell.first.seed as f64;
    };
    let v = &cell.first.settings[0];
    v.as_f64()
        .unwrap_or_else(|| values.iter().position(|w| w == v).unwrap_or(0) as f64)
}

/// Which line a cell with `settings` belongs to: the values of the settings after the first
/// (one line for a zipped study, whose settings move together).
fn series_key(study: &Study, settings: &[&Value]) -> String {
    if study.combine == Combine::Zip {
        return String::new();
    }
    let keys = study.vary.iter().skip(1).map(|(k, _)| short(k));
    keys.zip(settings.iter().skip(1))
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The last part of a dotted key (`controller.parking.k2` → `k2`).
fn short(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}

/// Every line's name, in the cells' order.
fn series_names(study: &Study) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for i in 0..study.cells() {
        let name = series_key(study, &study.cell(i));
        if !names.contains(&name) {
            names.push(name);
        }
    }
    names
}

fn series_of(study: &Study, rows: &[RunRow<'_>], cells: &[Cell<'_>], m: usize) -> Vec<Series> {
    if study.vary.is_empty() {
        // Each seed's run as a point.
        let points = rows
            .iter()
            .filter_map(|r| r.values[m].map(|v| (r.run.seed as f64, v, None)))
            .collect();
        return vec![Series {
            name: String::new(),
            points,
        }];
    }
    let mut out: Vec<Series> = Vec::new();
    for cell in cells {
        let Some(stats) = cell.stats[m] else { continue };
        let settings: Vec<&Value> = cell.first.settings.iter().collect();
        let name = series_key(study, &settings);
        let point = (x_of(study, cell), stats.mean, stats.sd);
        match out.iter_mut().find(|s| s.name == name) {
            Some(s) => s.points.push(point),
            None => out.push(Series {
                name,
                points: vec![point],
            }),
        }
    }
    for s in &mut out {
        s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

/// `range` widened by 6% each side, and by ±1 (or ±10%) when it is one value.
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    if hi - lo <= f64::EPSILON * hi.abs().max(1.0) {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return lo - d..hi + d;
    }
    let d = (hi - lo) * 0.06;
    lo - d..hi + d
}

fn panel(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    x_name: &str,
    series: &[Series],
) -> Result<()> {
    let points = series.iter().flat_map(|s| s.points.iter());
    let (mut xl, mut xh, mut yl, mut yh) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y, sd) in points {
        let sd = sd.unwrap_or(0.0);
        xl = xl.min(x);
        xh = xh.max(x);
        yl = yl.min(y - sd);
        yh = yh.max(y + sd);
    }
    let (xr, yr) = (padded(xl, xh), padded(yl, yh));
    let (w, _) = area.dim_in_pixel();
    font::draw(
        area,
        title,
        ((w / 2) as i32, 6),
        Anchor::TopCentre,
        axes::AXIS_TITLE,
    )?;
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .margin_top(30)
        .margin_right(20)
        .x_label_area_size(58)
        .y_label_area_size(70)
        .build_cartesian_2d(xr.clone(), yr.clone())?;
    let frame = axes::Frame::new(
        chart.plotting_area().get_pixel_range(),
        &axes::linear_ticks(&xr, 6),
        &axes::linear_ticks(&yr, 5),
        |x, y| chart.backend_coord(&(x, y)),
    );
    frame.draw_grid(root, palette::GRID)?;
    let n = series.len();
    for (i, s) in series.iter().enumerate() {
        let colour = palette::robot(i, n);
        if s.points.iter().any(|p| p.2.is_some()) {
            let upper = s
                .points
                .iter()
                .map(|&(x, y, sd)| (x, y + sd.unwrap_or(0.0)));
            let lower = s
                .points
                .iter()
                .rev()
                .map(|&(x, y, sd)| (x, y - sd.unwrap_or(0.0)));
            chart.draw_series(std::iter::once(Polygon::new(
                upper.chain(lower).collect::<Vec<_>>(),
                colour.mix(0.18).filled(),
            )))?;
        }
        super::lines::draw(
            &mut chart,
            s.points.iter().map(|&(x, y, _)| (x, y)),
            colour.stroke_width(2),
        )?;
        chart.draw_series(
            s.points
                .iter()
                .map(|&(x, y, _)| Circle::new((x, y), 4, colour.filled())),
        )?;
    }
    frame.draw_axes(root, (x_name, ""))?;
    Ok(())
}

fn entries(study: &Study, names: &[String]) -> Vec<Entry> {
    let mut e = Vec::new();
    if study.vary.is_empty() {
        e.push(Entry::new(Key::Heading, "Each seed's run:"));
        e.push(Entry::new(Key::Dot(palette::robot(0, 1)), "its value"));
        return e;
    }
    e.push(Entry::new(
        Key::Heading,
        format!(
            "Over {} seed{}:",
            study.seeds.len(),
            if study.seeds.len() == 1 { "" } else { "s" }
        ),
    ));
    let n = names.len();
    for (i, name) in names.iter().enumerate() {
        let text = if name.is_empty() {
            "mean".to_owned()
        } else {
            name.clone()
        };
        e.push(Entry::new(Key::Line(palette::robot(i, n), 2), text));
    }
    e.push(Entry::new(
        Key::Fill(palette::robot(0, n).mix(0.18)),
        "± 1 standard deviation",
    ));
    e.push(Entry::new(Key::Note, ""));
    e.push(Entry::new(Key::Note, format!("x: {}", study.vary[0].0)));
    if study.vary[0].1.iter().any(|v| v.as_f64().is_none()) {
        for (i, v) in study.vary[0].1.iter().enumerate() {
            e.push(Entry::new(Key::Note, format!("  {i} = {v}")));
        }
    }
    e
}

//! Axis ticks chosen here (so the grid, the tick marks and the labels agree) and the labels
//! drawn with `font.rs`.

use std::ops::Range;

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::{self, Anchor, Style};

pub const TICK_LABEL: Style = Style::new(15.0);
pub const AXIS_TITLE: Style = Style::new(17.0);
pub const TITLE: Style = Style::new(23.0);

/// Round values (1, 2 or 5 × 10^k apart) in `range`, about `target` of them.
pub fn linear_ticks(range: &Range<f64>, target: usize) -> Vec<f64> {
    ticks_every(range, round_step(range.end - range.start, target))
}

/// The round step (1, 2 or 5 × 10^k) that cuts `span` into about `target` parts.
pub fn round_step(span: f64, target: usize) -> f64 {
    if !(span > 0.0 && span.is_finite()) {
        return 1.0;
    }
    let rough = span / target.max(1) as f64;
    let decade = 10f64.powf(rough.log10().floor());
    [1.0, 2.0, 5.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|s| *s >= rough * 0.99)
        .unwrap_or(10.0 * decade)
}

/// The multiples of `step` in `range`.
pub fn ticks_every(range: &Range<f64>, step: f64) -> Vec<f64> {
    let first = (range.start / step).ceil() as i64;
    let last = (range.end / step).floor() as i64;
    (first..=last)
        .map(|k| k as f64 * step)
        // -0 prints as "-0".
        .map(|v| if v == 0.0 { 0.0 } else { v })
        .collect()
}

/// Powers of ten in `range`, with 2× and 5× between them when it spans few decades.
pub fn log_ticks(range: &Range<f64>) -> Vec<f64> {
    let (lo, hi) = (range.start.log10(), range.end.log10());
    let few = hi - lo <= 2.5;
    let mut ticks = Vec::new();
    for e in (lo.floor() as i32)..=(hi.ceil() as i32) {
        let decade = 10f64.powi(e);
        let steps: &[f64] = if few { &[1.0, 2.0, 5.0] } else { &[1.0] };
        for m in steps {
            let v = m * decade;
            // A little slack for 10^e not being exact.
            if v >= range.start * (1.0 - 1e-9) && v <= range.end * (1.0 + 1e-9) {
                ticks.push(v);
            }
        }
    }
    ticks
}

/// A tick label: the shortest of 0.001, 0.05, 2, 12.5 that shows the value.
pub fn label(v: f64) -> String {
    let text = format!("{v:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.to_owned()
    }
}

/// The plotting area (pixels of the whole image) and where its ticks fall.
pub struct Frame {
    pub x: Range<i32>,
    pub y: Range<i32>,
    /// (value, pixel column) of each x tick, (value, pixel row) of each y tick.
    pub x_ticks: Vec<(f64, i32)>,
    pub y_ticks: Vec<(f64, i32)>,
}

const AXIS: RGBColor = RGBColor(60, 60, 60);
const TICK_LEN: i32 = 5;

impl Frame {
    /// `pixel_range`: the chart's `plotting_area().get_pixel_range()`; `to_pixel`: its
    /// `backend_coord`.
    pub fn new(
        (x, y): (Range<i32>, Range<i32>),
        x_ticks: &[f64],
        y_ticks: &[f64],
        to_pixel: impl Fn(f64, f64) -> (i32, i32),
    ) -> Self {
        let (x_any, y_any) = (
            x_ticks.first().copied().unwrap_or(0.0),
            y_ticks.first().copied().unwrap_or(0.0),
        );
        Self {
            x_ticks: x_ticks.iter().map(|&v| (v, to_pixel(v, y_any).0)).collect(),
            y_ticks: y_ticks.iter().map(|&v| (v, to_pixel(x_any, v).1)).collect(),
            x,
            y,
        }
    }

    /// The grid: a line at every tick (draw it before the data).
    pub fn draw_grid(
        &self,
        root: &DrawingArea<BitMapBackend<'_>, Shift>,
        colour: RGBColor,
    ) -> Result<()> {
        let (x, y) = (&self.x, &self.y);
        for &(_, px) in &self.x_ticks {
            root.draw(&PathElement::new(vec![(px, y.start), (px, y.end)], colour))?;
        }
        for &(_, py) in &self.y_ticks {
            root.draw(&PathElement::new(vec![(x.start, py), (x.end, py)], colour))?;
        }
        Ok(())
    }

    /// The frame, tick marks, tick labels and axis titles (draw them after the data).
    pub fn draw_axes(
        &self,
        root: &DrawingArea<BitMapBackend<'_>, Shift>,
        (x_title, y_title): (&str, &str),
    ) -> Result<()> {
        let (x, y) = (&self.x, &self.y);
        let corners = vec![
            (x.start, y.start),
            (x.end, y.start),
            (x.end, y.end),
            (x.start, y.end),
            (x.start, y.start),
        ];
        root.draw(&PathElement::new(corners, AXIS))?;
        let below = y.end + TICK_LEN + 4;
        for &(v, px) in &self.x_ticks {
            root.draw(&PathElement::new(
                vec![(px, y.end), (px, y.end + TICK_LEN)],
                AXIS,
            ))?;
            font::draw(root, &label(v), (px, below), Anchor::TopCentre, TICK_LABEL)?;
        }
        let left = x.start - TICK_LEN - 4;
        let mut widest = 0.0f32;
        for &(v, py) in &self.y_ticks {
            root.draw(&PathElement::new(
                vec![(x.start - TICK_LEN, py), (x.start, py)],
                AXIS,
            ))?;
            let text = label(v);
            widest = widest.max(font::width(&text, TICK_LABEL.size)?);
            font::draw(root, &text, (left, py), Anchor::RightMiddle, TICK_LABEL)?;
        }
        let (mid_x, mid_y) = ((x.start + x.end) / 2, (y.start + y.end) / 2);
        font::draw(
            root,
            x_title,
            (mid_x, below + 24),
            Anchor::TopCentre,
            AXIS_TITLE,
        )?;
        let title_x = left - widest.ceil() as i32 - 16;
        font::draw(
            root,
            y_title,
            (title_x, mid_y),
            Anchor::Centre,
            AXIS_TITLE.upright(),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_are_round_and_inside() {
        assert_eq!(
            linear_ticks(&(-5.2..5.2), 10),
            vec![-4.0, -2.0, 0.0, 2.0, 4.0]
        );
        assert_eq!(
            linear_ticks(&(-5.0..5.0), 10),
            vec![-5.0, -4.0, -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
        );
        assert_eq!(linear_ticks(&(0.0..18.1), 8), vec![0.0, 5.0, 10.0, 15.0]);
        let t = linear_ticks(&(-170.0..170.0), 10);
        assert_eq!(t.first(), Some(&-150.0));
        assert!(t.windows(2).all(|w| w[1] - w[0] == 50.0), "{t:?}");
        assert_eq!(linear_ticks(&(1.0..1.0), 10), vec![1.0]);
        assert_eq!(round_step(0.0, 10), 1.0);
    }

    #[test]
    fn log_ticks_are_decades_or_1_2_5() {
        let labels = |r: Range<f64>| log_ticks(&r).into_iter().map(label).collect::<Vec<_>>();
        assert_eq!(
            labels(1e-4..10.0),
            ["0.0001", "0.001", "0.01", "0.1", "1", "10"]
        );
        assert_eq!(
            labels(0.01..1.0),
            ["0.01", "0.02", "0.05", "0.1", "0.2", "0.5", "1"]
        );
        assert_eq!(labels(0.015..0.3), ["0.02", "0.05", "0.1", "0.2"]);
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(label(0.001), "0.001");
        assert_eq!(label(10.0), "10");
        assert_eq!(label(-0.0), "0");
        assert_eq!(label(2.5), "2.5");
    }
}

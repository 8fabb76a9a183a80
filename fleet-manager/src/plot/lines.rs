//! Polylines without plotters' join artefacts.
//!
//! plotters draws a path wider than a pixel as one polygon with mitred joins: at a sharp turn
//! (an error that jumps up and falls back) the mitre spikes far off the chart, and a path that
//! crosses itself is filled even-odd. Wide lines are drawn here a segment at a time instead.

use anyhow::Result;
use plotters::coord::ranged1d::Ranged;
use plotters::prelude::*;

/// Draws `points` joined by lines in `style`.
pub fn draw<X, Y>(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<X, Y>>,
    points: impl Iterator<Item = (f64, f64)>,
    style: ShapeStyle,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    if style.stroke_width <= 1 {
        chart.draw_series(std::iter::once(PathElement::new(
            points.collect::<Vec<_>>(),
            style,
        )))?;
        return Ok(());
    }
    let mut previous = None;
    let segments = points.filter_map(|p| {
        let segment = previous.map(|q| PathElement::new(vec![q, p], style));
        previous = Some(p);
        segment
    });
    chart.draw_series(segments)?;
    Ok(())
}

//! The font, embedded, and the text drawn in it: the plots must render on a machine without
//! system fonts.
//!
//! plotters' own `ab_glyph` text drops each glyph's left side bearing (so "time" comes out as
//! "tim e"), so every label here is laid out and rasterised with ab_glyph directly, at
//! sub-pixel positions with kerning. The font is also registered with plotters, for any text
//! plotters draws itself.

use std::sync::LazyLock;

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

/// DejaVu Sans (assets/README.md gives its licence).
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

static FONT: LazyLock<Option<FontRef<'static>>> =
    LazyLock::new(|| FontRef::try_from_slice(DEJAVU_SANS).ok());

/// The family name plotters uses by default; registered as DejaVu Sans.
pub const FAMILY: &str = "sans-serif";

fn font() -> Result<&'static FontRef<'static>> {
    FONT.as_ref()
        .ok_or_else(|| anyhow!("the embedded font (DejaVu Sans) cannot be read"))
}

/// Checks the font and registers it with plotters.
pub fn register() -> Result<()> {
    font()?;
    register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS)
        .map_err(|_| anyhow!("the embedded font (DejaVu Sans) cannot be read"))
}

/// Where a label's anchor point is on the label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Anchor {
    LeftMiddle,
    Centre,
    RightMiddle,
    TopCentre,
    TopLeft,
}

impl Anchor {
    /// Fractions of the label's width and height left of and above the anchor.
    fn offsets(self) -> (f32, f32) {
        match self {
            Anchor::LeftMiddle => (0.0, 0.5),
            Anchor::Centre => (0.5, 0.5),
            Anchor::RightMiddle => (1.0, 0.5),
            Anchor::TopCentre => (0.5, 0.0),
            Anchor::TopLeft => (0.0, 0.0),
        }
    }
}

/// A label's style: size (px), colour, and whether it reads upwards (a y axis's title).
#[derive(Debug, Clone, Copy)]
pub struct Style {
    pub size: f32,
    pub colour: RGBColor,
    pub upright: bool,
}

impl Style {
    pub const fn new(size: f32) -> Self {
        Self {
            size,
            colour: RGBColor(0, 0, 0),
            upright: false,
        }
    }

    pub const fn upright(self) -> Self {
        Self {
            upright: true,
            ..self
        }
    }
}

/// The width of `text` in pixels.
pub fn width(text: &str, size: f32) -> Result<f32> {
    Ok(layout(font()?, text, size).1)
}

/// The glyphs of `text` placed from x = 0 on a baseline at y = ascent (snapped to a whole
/// pixel: a dot on a fractional baseline blurs into a comma), and its width.
fn layout(font: &FontRef<'static>, text: &str, size: f32) -> (Vec<ab_glyph::Glyph>, f32) {
    let scaled = font.as_scaled(PxScale::from(size));
    let mut caret = 0.0f32;
    let mut previous = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            caret += scaled.kern(p, id);
        }
        glyphs.push(id.with_scale_and_position(size, point(caret, scaled.ascent().round())));
        caret += scaled.h_advance(id);
        previous = Some(id);
    }
    (glyphs, caret)
}

/// Draws `text` with its `anchor` at `at` (pixels of `area`).
pub fn draw(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    text: &str,
    at: (i32, i32),
    anchor: Anchor,
    style: Style,
) -> Result<()> {
    let font = font()?;
    let (glyphs, width) = layout(font, text, style.size);
    let scaled = font.as_scaled(PxScale::from(style.size));
    let height = scaled.ascent() - scaled.descent();
    let (fx, fy) = anchor.offsets();
    // The label's top left corner along and across its own direction.
    let (u0, v0) = (-fx * width, (-fy * height).round());
    for glyph in glyphs {
        let Some(outline) = font.outline_glyph(glyph) else {
            continue; // a space
        };
        let mut result = Ok(());
        let bounds = outline.px_bounds();
        outline.draw(|x, y, coverage| {
            if coverage <= 0.0 || result.is_err() {
                return;
            }
            // (u, v): along the text and down across it.
            let u = (u0 + bounds.min.x).round() as i32 + x as i32;
            let v = (v0 + bounds.min.y).round() as i32 + y as i32;
            let (px, py) = if style.upright {
                (at.0 + v, at.1 - u)
            } else {
                (at.0 + u, at.1 + v)
            };
            let colour = style.colour.mix(f64::from(coverage.min(1.0)));
            result = area.draw_pixel((px, py), &colour);
        });
        result?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_font_reads_and_measures() {
        register().unwrap();
        let w = width("time (s)", 16.0).unwrap();
        assert!(w > 40.0 && w < 80.0, "{w}");
        assert!(width("mm", 16.0).unwrap() > width("ii", 16.0).unwrap());
        assert_eq!(width("", 16.0).unwrap(), 0.0);
    }
}

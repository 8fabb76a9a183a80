//! A legend drawn in its own panel beside a chart, so it never covers the data.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::{self, Anchor, Style};

/// What an entry's sample shows.
#[derive(Debug, Clone, Copy)]
pub enum Key {
    Line(RGBColor, u32),
    Dashed(RGBColor),
    Fill(RGBAColor),
    /// A start marker.
    Dot(RGBColor),
    /// A goal marker with its heading tick.
    Goal(RGBColor),
    Ring(RGBColor),
    /// Text only, set off as a heading.
    Heading,
    /// Text only.
    Note,
}

#[derive(Debug, Clone)]
pub struct Entry {
    pub key: Key,
    pub text: String,
}

impl Entry {
    pub fn new(key: Key, text: impl Into<String>) -> Self {
        Self {
            key,
            text: text.into(),
        }
    }
}

const ROW: i32 = 24;
const KEY_W: i32 = 34;
const LEFT: i32 = 8;

/// Draws `entries` top to bottom from `top` pixels down in `area`; rows that do not fit are
/// left out.
pub fn draw(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    top: i32,
    entries: &[Entry],
) -> Result<()> {
    let (_, height) = area.dim_in_pixel();
    let (text, heading) = (Style::new(15.0), Style::new(16.5));
    let mut y = top;
    for entry in entries {
        if y + ROW > height as i32 {
            break;
        }
        let mid = y + ROW / 2;
        let (x0, x1) = (LEFT, LEFT + KEY_W);
        let cx = (x0 + x1) / 2;
        match entry.key {
            Key::Line(c, w) => {
                area.draw(&PathElement::new(
                    vec![(x0, mid), (x1, mid)],
                    c.stroke_width(w),
                ))?;
            }
            Key::Dashed(c) => {
                for x in (x0..x1).step_by(13) {
                    let end = (x + 8).min(x1);
                    area.draw(&PathElement::new(
                        vec![(x, mid), (end, mid)],
                        c.stroke_width(2),
                    ))?;
                }
            }
            Key::Fill(c) => {
                area.draw(&Rectangle::new([(x0, mid - 7), (x1, mid + 7)], c.filled()))?;
            }
            Key::Dot(c) => {
                area.draw(&Circle::new((cx, mid), 5, c.filled()))?;
                area.draw(&Circle::new((cx, mid), 5, BLACK.stroke_width(1)))?;
            }
            Key::Goal(c) => {
                let heading = super::palette::darker(c, 0.5);
                area.draw(&PathElement::new(
                    vec![(cx - 6, mid), (cx + 12, mid)],
                    heading.stroke_width(2),
                ))?;
                area.draw(&Cross::new((cx - 6, mid), 6, c.stroke_width(2)))?;
            }
            Key::Ring(c) => {
                area.draw(&Circle::new((cx, mid), 8, c.stroke_width(2)))?;
            }
            Key::Heading | Key::Note => {}
        }
        let (style, x) = match entry.key {
            Key::Heading => (heading, LEFT),
            Key::Note => (text, LEFT),
            _ => (text, x1 + 8),
        };
        font::draw(area, &entry.text, (x, mid), Anchor::LeftMiddle, style)?;
        y += ROW;
    }
    Ok(())
}

/// Robot ids as lines of text: `per_line` ids a line, at most `max_lines` lines, the rest
/// counted ("… and 12 more").
pub fn id_lines(ids: &[usize], per_line: usize, max_lines: usize) -> Vec<String> {
    let shown = ids.len().min(per_line * max_lines);
    let mut lines: Vec<String> = ids[..shown]
        .chunks(per_line)
        .map(|c| {
            c.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect();
    if shown < ids.len() {
        lines.push(format!("… and {} more", ids.len() - shown));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_wrapped_and_the_rest_counted() {
        assert_eq!(id_lines(&[1, 2, 3], 2, 5), vec!["1, 2", "3"]);
        assert_eq!(
            id_lines(&[1, 2, 3, 4, 5], 2, 2),
            vec!["1, 2", "3, 4", "… and 1 more"]
        );
        assert!(id_lines(&[], 2, 2).is_empty());
    }
}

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
    /// A filled triangle: a robot that collided.
    Triangle(RGBColor),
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

const TEXT: Style = Style::new(15.0);
const HEADING: Style = Style::new(16.5);
const ROW: i32 = 24;
const KEY_W: i32 = 34;
const LEFT: i32 = 8;

/// The width left for a note's text in a panel `panel` pixels wide.
pub fn text_width(panel: u32) -> f32 {
    panel as f32 - LEFT as f32 - 8.0
}

/// Draws `entries` top to bottom from `top` pixels down in `area`; rows that do not fit are
/// left out.
pub fn draw(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    top: i32,
    entries: &[Entry],
) -> Result<()> {
    let (_, height) = area.dim_in_pixel();
    let (text, heading) = (TEXT, HEADING);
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
            Key::Triangle(c) => {
                area.draw(&TriangleMarker::new((cx, mid), 7, c.filled()))?;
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

/// "Not done: K of N" and the ids of those robots, wrapped to a legend panel `panel` pixels
/// wide, at most `max_lines` lines of ids.
pub fn not_done(failed: &[usize], n: usize, panel: u32, max_lines: usize) -> Result<Vec<Entry>> {
    let mut e = vec![
        Entry::new(Key::Note, ""),
        Entry::new(Key::Heading, format!("Not done: {} of {n}", failed.len())),
    ];
    for line in id_lines(failed, text_width(panel), max_lines)? {
        e.push(Entry::new(Key::Note, line));
    }
    Ok(e)
}

/// Robot ids as lines of text no wider than `width` pixels (in the legend's text), at most
/// `max_lines` lines, the rest counted ("… and 12 more").
pub fn id_lines(ids: &[usize], width: f32, max_lines: usize) -> Result<Vec<String>> {
    let size = TEXT.size;
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for (k, id) in ids.iter().enumerate() {
        let last = k + 1 == ids.len();
        let item = if last {
            id.to_string()
        } else {
            format!("{id},")
        };
        let candidate = if line.is_empty() {
            item.clone()
        } else {
            format!("{line} {item}")
        };
        if line.is_empty() || font::width(&candidate, size)? <= width {
            line = candidate;
            continue;
        }
        lines.push(std::mem::replace(&mut line, item));
        if lines.len() == max_lines {
            lines.push(format!("… and {} more", ids.len() - k));
            return Ok(lines);
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_wrapped_to_the_width_and_the_rest_counted() {
        let one = font::width("1000, 1001,", TEXT.size).unwrap();
        let ids: Vec<usize> = (1000..1010).collect();
        let lines = id_lines(&ids, one + 1.0, 3).unwrap();
        assert_eq!(
            lines,
            ["1000, 1001,", "1002, 1003,", "1004, 1005,", "… and 4 more"]
        );
        let lines = id_lines(&ids[..3], 1000.0, 3).unwrap();
        assert_eq!(lines, ["1000, 1001, 1002"]);
        let lines = id_lines(&ids[..5], one + 1.0, 3).unwrap();
        assert_eq!(lines, ["1000, 1001,", "1002, 1003,", "1004"]);
        assert!(id_lines(&[], 100.0, 2).unwrap().is_empty());
    }
}

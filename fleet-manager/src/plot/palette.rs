//! Colours: one per robot (never red: red marks the robots that are not done).

use plotters::style::{Color, HSLColor, RGBColor};

/// Robots that are not done.
pub const FAILED: RGBColor = RGBColor(214, 39, 40);
/// The mark of a robot that collided with another (a dark violet: not a grey of the text).
pub const COLLIDED: RGBColor = RGBColor(60, 0, 90);
pub const OBSTACLE: RGBColor = RGBColor(160, 160, 160);
pub const OBSTACLE_EDGE: RGBColor = RGBColor(110, 110, 110);
pub const ARENA: RGBColor = RGBColor(40, 40, 40);
pub const GRID: RGBColor = RGBColor(235, 235, 235);
/// The fleet's error spread (errors.png).
pub const SPREAD: RGBColor = RGBColor(31, 119, 180);

/// A categorical palette for small fleets (matplotlib's tab10 without its red).
const SMALL: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Robot `i`'s colour in a fleet of `n`: the palette above when it is enough, else hues
/// spread by the golden angle over everything but red.
pub fn robot(i: usize, n: usize) -> RGBColor {
    if n <= SMALL.len() {
        return SMALL[i % SMALL.len()];
    }
    let spread = (i as f64 * 0.618_033_988_75).fract();
    let hue = (25.0 + 300.0 * spread) / 360.0;
    let lightness = if i.is_multiple_of(2) { 0.42 } else { 0.55 };
    let c = HSLColor(hue, 0.7, lightness).to_backend_color().rgb;
    RGBColor(c.0, c.1, c.2)
}

/// `colour` mixed with black (`amount` 0..1), for a line drawn over one of its own colour.
pub fn darker(colour: RGBColor, amount: f64) -> RGBColor {
    let mix = |c: u8| (f64::from(c) * (1.0 - amount)).round() as u8;
    RGBColor(mix(colour.0), mix(colour.1), mix(colour.2))
}

/// `colour` mixed with white (`amount` 0..1), for a wide line under one of its own colour.
pub fn lighter(colour: RGBColor, amount: f64) -> RGBColor {
    let mix = |c: u8| (f64::from(c) + (255.0 - f64::from(c)) * amount).round() as u8;
    RGBColor(mix(colour.0), mix(colour.1), mix(colour.2))
}

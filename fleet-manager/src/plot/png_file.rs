//! A drawn picture to a PNG file. plotters draws into an RGB buffer; the png crate encodes it.
//! (plotters' own file output goes through the `image` crate, JPEG and BMP codecs included:
//! compile time for nothing here.)

use std::io::BufWriter;
use std::path::Path;

use anyhow::{Context, Result};

/// A white RGB buffer of `(width, height)` pixels, for `BitMapBackend::with_buffer`.
pub fn canvas((w, h): (u32, u32)) -> Vec<u8> {
    vec![255; w as usize * h as usize * 3]
}

/// Writes `rgb` (3 bytes a pixel, rows top to bottom) of `(width, height)` pixels to `path`.
pub fn write(path: &Path, (w, h): (u32, u32), rgb: &[u8]) -> Result<()> {
    let file = fleet_protocol::results_file::create_result_file(path)?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let writer = encoder
        .write_header()
        .and_then(|mut w| w.write_image_data(rgb).map(|()| w))
        .with_context(|| format!("cannot write {}", path.display()))?;
    writer
        .finish()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

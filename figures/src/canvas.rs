//! The in-memory RGB picture a figure is drawn on, its text styles and number formats, the
//! embedded font, and the atomic PNG write.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::style::{FontStyle, IntoFont, TextStyle, BLACK};

use crate::FigureError;

/// DejaVu Sans 2.37 (Bitstream Vera licence, `fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The family every text style names; plotters' own defaults name it too.
const FAMILY: &str = "sans-serif";

/// Registers the embedded font with plotters once per process.
pub(crate) fn register_font(path: &Path) -> Result<(), FigureError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(FigureError::Font {
            path: path.to_path_buf(),
        })
    }
}

/// Text of `px` pixels in the embedded font.
pub(crate) fn text(px: f64) -> TextStyle<'static> {
    (FAMILY, px).into_font().color(&BLACK)
}

/// An RGB picture, row-major from the top, 3 bytes per pixel.
pub(crate) struct Canvas {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The pixels.
    pub rgb: Vec<u8>,
}

impl Canvas {
    /// A white picture.
    pub fn white(width: u32, height: u32) -> Self {
        Canvas {
            width,
            height,
            rgb: vec![255; width as usize * height as usize * 3],
        }
    }

    /// Writes the picture as an 8-bit RGB PNG, atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), FigureError> {
        write_atomic(path, "png.tmp", |w| {
            let mut enc = png::Encoder::new(w, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            let encode = |e| FigureError::png(path, e);
            let mut writer = enc.write_header().map_err(encode)?;
            writer.write_image_data(&self.rgb).map_err(encode)?;
            writer.finish().map_err(encode)
        })
    }
}

/// Writes `path` through `path.with_extension(tmp_ext)`, renamed into place once `fill`
/// succeeded and the data is flushed; the temporary is removed on failure.
pub(crate) fn write_atomic(
    path: &Path,
    tmp_ext: &str,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<(), FigureError>,
) -> Result<(), FigureError> {
    let tmp: PathBuf = path.with_extension(tmp_ext);
    let io = |source| FigureError::Write {
        path: path.to_path_buf(),
        source,
    };
    let result = (|| {
        let mut w = BufWriter::new(File::create(&tmp).map_err(io)?);
        fill(&mut w)?;
        w.flush().map_err(io)?;
        drop(w);
        std::fs::rename(&tmp, path).map_err(io)
    })();
    if result.is_err() {
        // The temporary may not exist (creation failed); nothing else to clean up.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// A drawing failure of plotters as this crate's error.
pub(crate) fn draw_error(path: &Path, e: impl std::fmt::Display) -> FigureError {
    FigureError::Draw {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// A formatter for tick labels of an axis spanning `[lo, hi]`: as many decimals as a tick
/// step of about a tenth of the span needs, scientific notation for very large or small
/// values.
pub(crate) fn tick_format(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let span = (hi - lo).abs();
    let big = lo.abs().max(hi.abs());
    let scientific = big >= 1e5 || (span > 0.0 && span < 1e-4);
    let decimals = if span > 0.0 {
        (-(span / 10.0).log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        1
    };
    move |v: &f64| {
        let v = if v.abs() < span * 1e-9 { 0.0 } else { *v };
        if scientific {
            format!("{v:.1e}")
        } else {
            format!("{v:.decimals$}")
        }
    }
}

/// `title` followed by the simulated time, when given.
pub(crate) fn title_with_time(title: &str, time_s: Option<f64>) -> String {
    match time_s {
        None => title.to_string(),
        Some(t) if t == 0.0 || t.abs() >= 0.01 => format!("{title}    t = {t:.3} s"),
        Some(t) => format!("{title}    t = {t:.3e} s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_the_decimals_of_the_step() {
        assert_eq!(tick_format(0.0, 120.0)(&40.0), "40");
        assert_eq!(tick_format(0.0, 2.0)(&0.5), "0.5");
        assert_eq!(tick_format(0.0, 0.012)(&0.004), "0.004");
        assert_eq!(tick_format(0.0, 1e6)(&5e5), "5.0e5");
    }

    #[test]
    fn the_title_carries_the_time() {
        assert_eq!(title_with_time("a", None), "a");
        assert_eq!(title_with_time("a", Some(1.5)), "a    t = 1.500 s");
        assert_eq!(title_with_time("a", Some(2e-4)), "a    t = 2.000e-4 s");
    }
}

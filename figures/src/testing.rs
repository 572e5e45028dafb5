//! Helpers of the unit tests: a scratch directory and PNG decoding.

use std::path::{Path, PathBuf};

/// A fresh directory for the test `name`.
pub(crate) fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("figures-test-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A decoded 8-bit RGB PNG.
pub(crate) struct Png {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Png {
    /// Reads the PNG at `path`, which must be 8-bit RGB.
    pub fn read(path: &Path) -> Png {
        let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut rgb = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        rgb.truncate(info.buffer_size());
        Png {
            width: info.width,
            height: info.height,
            rgb,
        }
    }

    /// The pixel at `(x, y)`, y from the top.
    pub fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let o = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[o], self.rgb[o + 1], self.rgb[o + 2]]
    }
}

/// Whether two colours differ by at most `tol` in each channel.
pub(crate) fn close(a: [u8; 3], b: [u8; 3], tol: u8) -> bool {
    a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= tol)
}

/// Asserts that the strip of a colour bar runs from viridis(1) on top to viridis(0) at the
/// bottom.
pub(crate) fn assert_bar_ends(png: &Png, strip: crate::layout::Rect) {
    let cx = strip.x + strip.w / 2;
    let top = png.at(cx, strip.y);
    let bottom = png.at(cx, strip.y + strip.h - 1);
    assert!(close(top, crate::viridis(1.0), 2), "top of the bar {top:?}");
    assert!(
        close(bottom, crate::viridis(0.0), 2),
        "bottom of the bar {bottom:?}"
    );
}

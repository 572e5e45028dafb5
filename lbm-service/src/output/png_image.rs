//! PNG pictures of a scalar field on the lattice (row 0 at the bottom of the picture).

use std::path::Path;

use super::atomic::{self, WriteError};
use figures::viridis;

/// An RGB picture under construction.
#[derive(Debug, Clone)]
pub struct Picture {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Pixels, row-major from the top.
    pub rgb: Vec<u8>,
}

impl Picture {
    /// A picture of `field` (row-major `y·nx + x`, y up) scaled to `[0, max]`, each node an
    /// `s × s` block with `s` chosen so the picture is at least 512 pixels wide; `mask`
    /// nodes are drawn grey.
    pub fn of_field(field: &[f64], nx: usize, ny: usize, max: f64, mask: &[bool]) -> Self {
        let s = (512 / nx).max(1);
        let (width, height) = (nx * s, ny * s);
        let mut rgb = vec![0u8; width * height * 3];
        let scale = if max > 0.0 { 1.0 / max } else { 0.0 };
        for py in 0..height {
            let y = ny - 1 - py / s;
            for px in 0..width {
                let x = px / s;
                let c = if mask[y * nx + x] {
                    [128, 128, 128]
                } else {
                    viridis(field[y * nx + x] * scale)
                };
                rgb[(py * width + px) * 3..][..3].copy_from_slice(&c);
            }
        }
        Picture { width, height, rgb }
    }

    /// Draws the outline of a disk (lattice units: centre and radius in nodes) in white.
    pub fn circle(&mut self, nx: usize, ny: usize, cx: f64, cy: f64, r: f64) {
        let s = (self.width / nx.max(1)).max(1) as f64;
        let steps = ((2.0 * std::f64::consts::PI * r * s).ceil() as usize).max(16);
        for k in 0..steps {
            let a = 2.0 * std::f64::consts::PI * k as f64 / steps as f64;
            let px = ((cx + r * a.cos()) * s).floor();
            let py = ((ny as f64 - (cy + r * a.sin())) * s).floor();
            if px >= 0.0 && py >= 0.0 && (px as usize) < self.width && (py as usize) < self.height {
                let o = (py as usize * self.width + px as usize) * 3;
                self.rgb[o..o + 3].copy_from_slice(&[255, 255, 255]);
            }
        }
    }

    /// Writes the picture as an 8-bit RGB PNG.
    pub fn save(&self, path: &Path) -> Result<(), WriteError> {
        atomic::write(path, |w| {
            let mut enc = png::Encoder::new(w, self.width as u32, self.height as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(std::io::Error::other)?;
            writer
                .write_image_data(&self.rgb)
                .map_err(std::io::Error::other)
        })
    }
}

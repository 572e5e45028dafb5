//! A PNG picture of the packing: disks filled in grey shades by radius on white, the
//! container walls in black, y up. Anti-aliased by 2×2 supersampling of each pixel.

use std::io::BufWriter;
use std::path::Path;

/// Renders disks `[x, y, r]` in a `width × height` (m) container to an RGB image
/// `px_width` pixels wide; returns `(pixels, w, h)`.
pub fn render(
    disks: &[[f64; 3]],
    width: f64,
    height: f64,
    px_width: usize,
) -> (Vec<u8>, usize, usize) {
    let scale = px_width as f64 / width;
    let w = px_width.max(1);
    let h = ((height * scale).ceil() as usize).max(1);
    let mut cover = vec![0.0_f32; w * h];
    let mut shade = vec![0.0_f32; w * h];
    let (r_lo, r_hi) = disks
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), d| (a.min(d[2]), b.max(d[2])));
    let span = (r_hi - r_lo).max(f64::MIN_POSITIVE);
    let sub = [0.25, 0.75];
    for d in disks {
        let (cx, cy, r) = (d[0] * scale, (height - d[1]) * scale, d[2] * scale);
        let tone = (0.35 + 0.4 * (d[2] - r_lo) / span) as f32;
        let x0 = (cx - r).floor().max(0.0) as usize;
        let x1 = ((cx + r).ceil() as usize).min(w);
        let y0 = (cy - r).floor().max(0.0) as usize;
        let y1 = ((cy + r).ceil() as usize).min(h);
        for py in y0..y1 {
            for px in x0..x1 {
                let mut c = 0.0;
                for sy in sub {
                    for sx in sub {
                        let dx = px as f64 + sx - cx;
                        let dy = py as f64 + sy - cy;
                        if dx * dx + dy * dy <= r * r {
                            c += 0.25;
                        }
                    }
                }
                let k = py * w + px;
                if c > cover[k] {
                    cover[k] = c;
                    shade[k] = tone;
                }
            }
        }
    }
    let mut rgb = vec![255u8; w * h * 3];
    for k in 0..w * h {
        let v = 1.0 - cover[k] * (1.0 - shade[k]);
        let g = (v * 255.0).round() as u8;
        rgb[3 * k] = g;
        rgb[3 * k + 1] = g;
        rgb[3 * k + 2] = (g as f32 * 0.9 + 25.0) as u8;
    }
    // Walls: left, right, bottom, two pixels thick.
    for y in 0..h {
        for x in [0, 1, w.saturating_sub(2), w - 1] {
            rgb[3 * (y * w + x)..3 * (y * w + x) + 3].fill(0);
        }
    }
    for y in [h.saturating_sub(2), h - 1] {
        for x in 0..w {
            rgb[3 * (y * w + x)..3 * (y * w + x) + 3].fill(0);
        }
    }
    (rgb, w, h)
}

/// Writes the picture of disks `[x, y, r]` to `path`, cropped at `height` (m).
pub fn write_png(
    path: &Path,
    disks: &[[f64; 3]],
    width: f64,
    height: f64,
    px_width: usize,
) -> std::io::Result<()> {
    let (rgb, w, h) = render(disks, width, height, px_width);
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(BufWriter::new(&mut bytes), w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(std::io::Error::other)?;
        wr.write_image_data(&rgb).map_err(std::io::Error::other)?;
    }
    super::write_atomic(path, &bytes)
}

//! An animated GIF of PNG frames (e.g. one field map per output step), looping forever.
//! Each frame gets its own 256-colour palette (NeuQuant quantisation), which keeps the
//! viridis gradients smooth.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use crate::canvas::write_atomic;
use crate::layout::input_error;
use crate::FigureError;

/// NeuQuant sampling factor: 1 is best and slowest, 30 fastest; 10 is gif's default.
const QUANTISER_SPEED: i32 = 10;

/// An animated GIF from PNG frames (all the same size), `delay_ms` per frame (GIF keeps
/// hundredths of a second), looping, written atomically through `out.with_extension
/// ("gif.tmp")`.
pub fn animate(frames: &[PathBuf], out: &Path, delay_ms: u16) -> Result<(), FigureError> {
    let first = frames
        .first()
        .ok_or_else(|| input_error(out, "an animation needs at least one frame"))?;
    let (width, height, _) = read_rgb(first)?;
    let (w16, h16) = match (u16::try_from(width), u16::try_from(height)) {
        (Ok(w), Ok(h)) => (w, h),
        _ => {
            return Err(input_error(
                out,
                format!(
                    "{} is {width} × {height} px; a GIF is at most 65535 px a side",
                    first.display()
                ),
            ))
        }
    };
    write_atomic(out, "gif.tmp", |w| {
        let gif = |e| FigureError::gif(out, e);
        let mut encoder = gif::Encoder::new(w, w16, h16, &[]).map_err(gif)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(gif)?;
        for path in frames {
            let (fw, fh, rgb) = read_rgb(path)?;
            if (fw, fh) != (width, height) {
                return Err(input_error(
                    out,
                    format!(
                        "the frame {} is {fw} × {fh} px, the first frame {width} × {height} px; all frames must be the same size",
                        path.display()
                    ),
                ));
            }
            let mut frame = gif::Frame::from_rgb_speed(w16, h16, &rgb, QUANTISER_SPEED);
            frame.delay = delay_ms.div_ceil(10);
            encoder.write_frame(&frame).map_err(gif)?;
        }
        Ok(())
    })
}

/// Width, height and 8-bit RGB pixels of the PNG at `path`, whatever its colour type.
fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<u8>), FigureError> {
    let file = File::open(path).map_err(|e| FigureError::Frame {
        path: path.to_path_buf(),
        source: e.into(),
    })?;
    let frame_error = |source| FigureError::Frame {
        path: path.to_path_buf(),
        source,
    };
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().map_err(frame_error)?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(frame_error)?;
    buf.truncate(info.buffer_size());
    let rgb = match info.color_type {
        png::ColorType::Rgb => buf,
        png::ColorType::Rgba => buf
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        png::ColorType::Grayscale => buf.iter().flat_map(|&g| [g, g, g]).collect(),
        png::ColorType::GrayscaleAlpha => buf
            .chunks_exact(2)
            .flat_map(|p| [p[0], p[0], p[0]])
            .collect(),
        // normalize_to_color8 expands palettes, so this is not reached.
        png::ColorType::Indexed => {
            return Err(input_error(path, "an indexed PNG was not expanded to RGB"))
        }
    };
    Ok((info.width, info.height, rgb))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::scratch;
    use crate::{field_map, ColourBar, FieldMap};

    /// Writes three field maps of a bright stripe moving right, returns their paths.
    fn frames(dir: &Path) -> Vec<PathBuf> {
        (0..3)
            .map(|k| {
                let values: Vec<f64> = (0..200).map(|i| ((i % 20) / 5 == k) as u8 as f64).collect();
                let path = dir.join(format!("frame_{k}.png"));
                let fig = FieldMap {
                    title: "moving stripe",
                    time_s: Some(k as f64 * 0.1),
                    nx: 20,
                    ny: 10,
                    cell_mm: 1.0,
                    values: &values,
                    mask: &[],
                    bar: ColourBar {
                        label: "value (1)",
                        min: 0.0,
                        max: 1.0,
                    },
                    disks: &[],
                    disks_bar: None,
                    width_px: 400,
                };
                field_map(&path, &fig).unwrap();
                path
            })
            .collect()
    }

    #[test]
    fn three_frames_make_a_gif_of_three_frames() {
        let dir = scratch("animate");
        let frames = frames(&dir);
        let out = dir.join("stripe.gif");
        animate(&frames, &out, 200).unwrap();
        assert!(!out.with_extension("gif.tmp").exists());
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(File::open(&out).unwrap()).unwrap();
        assert_eq!(decoder.width(), 400);
        let mut count = 0;
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            assert_eq!(frame.delay, 20);
            count += 1;
        }
        assert_eq!(count, 3);
    }

    #[test]
    fn frames_of_different_sizes_are_refused() {
        let dir = scratch("animate-sizes");
        let mut frames = frames(&dir);
        let small = dir.join("small.png");
        let values = vec![0.0; 200];
        let fig = FieldMap {
            title: "small",
            time_s: None,
            nx: 20,
            ny: 10,
            cell_mm: 1.0,
            values: &values,
            mask: &[],
            bar: ColourBar {
                label: "value (1)",
                min: 0.0,
                max: 1.0,
            },
            disks: &[],
            disks_bar: None,
            width_px: 300,
        };
        field_map(&small, &fig).unwrap();
        frames.push(small.clone());
        let out = dir.join("bad.gif");
        let err = animate(&frames, &out, 100).unwrap_err();
        assert!(err.to_string().contains(&*small.to_string_lossy()), "{err}");
        assert!(!out.exists() && !out.with_extension("gif.tmp").exists());
    }

    #[test]
    fn a_missing_frame_or_directory_is_named_in_the_error() {
        let dir = scratch("animate-bad-path");
        let missing = dir.join("nope.png");
        let err = animate(std::slice::from_ref(&missing), &dir.join("a.gif"), 100).unwrap_err();
        assert!(
            err.to_string().contains(&*missing.to_string_lossy()),
            "{err}"
        );
        let frames = frames(&dir);
        let out = dir.join("no/such/dir/a.gif");
        let err = animate(&frames, &out, 100).unwrap_err();
        assert!(err.to_string().contains(&*out.to_string_lossy()), "{err}");
        assert!(animate(&[], &dir.join("a.gif"), 100).is_err());
    }
}

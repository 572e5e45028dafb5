//! A map of a scalar field on the lattice (e.g. the velocity magnitude), walls in grey,
//! disks drawn over it as outlines or filled by their own value.

use std::path::Path;

use plotters::prelude::*;

use crate::canvas::Canvas;
use crate::layout::{input_error, DrawResult, Layout, Root};
use crate::{colour_bar, raster, ColourBar, Disk, FigureError};

/// A scalar field on a regular grid (row-major, index `y*nx + x`, y up), cells of size
/// `cell_mm`, origin at (0,0); `mask[k]` true = solid wall cell drawn grey (an empty
/// `mask` has no walls); disks drawn over it: outlines only when `disks_bar` is None, else
/// filled by `value` on their own bar.
#[derive(Debug, Clone, Copy)]
pub struct FieldMap<'a> {
    /// Figure title; the simulated time is appended when given.
    pub title: &'a str,
    /// Simulated time (s).
    pub time_s: Option<f64>,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cell side (mm).
    pub cell_mm: f64,
    /// The field, `nx * ny` values.
    pub values: &'a [f64],
    /// Wall cells, `nx * ny` flags or none.
    pub mask: &'a [bool],
    /// The field's colour bar.
    pub bar: ColourBar<'a>,
    /// Disks drawn over the field (mm).
    pub disks: &'a [Disk],
    /// The disks' colour bar; `None` draws outlines only.
    pub disks_bar: Option<ColourBar<'a>>,
    /// Picture width; the height follows from the field's aspect ratio.
    pub width_px: u32,
}

/// Grey of wall cells.
const WALL: [u8; 3] = [128, 128, 128];
/// Fill of disks without a value.
const NO_VALUE: RGBColor = RGBColor(200, 200, 200);

/// Writes `fig` as a PNG at `path`.
pub fn field_map(path: &Path, fig: &FieldMap) -> Result<(), FigureError> {
    render(path, fig)?.0.save_png(path)
}

/// Draws `fig`; returns the picture and its layout.
pub(crate) fn render(path: &Path, fig: &FieldMap) -> Result<(Canvas, Layout), FigureError> {
    let n = fig.nx * fig.ny;
    if n == 0 {
        return Err(input_error(
            path,
            format!(
                "the field is {} × {} cells; it needs at least one",
                fig.nx, fig.ny
            ),
        ));
    }
    if fig.values.len() != n {
        return Err(input_error(
            path,
            format!(
                "{} values for a {} × {} field; expected {n}",
                fig.values.len(),
                fig.nx,
                fig.ny
            ),
        ));
    }
    if !fig.mask.is_empty() && fig.mask.len() != n {
        return Err(input_error(
            path,
            format!(
                "{} mask flags for a {} × {} field; expected {n} or none",
                fig.mask.len(),
                fig.nx,
                fig.ny
            ),
        ));
    }
    if !(fig.cell_mm.is_finite() && fig.cell_mm > 0.0) {
        return Err(input_error(
            path,
            format!("cell size {} mm; it must be positive", fig.cell_mm),
        ));
    }
    let bars = 1 + fig.disks_bar.is_some() as usize;
    let layout = Layout::new(fig.width_px, bars, fig.ny as f64 / fig.nx as f64, None)
        .map_err(|r| input_error(path, r))?;
    let title = crate::canvas::title_with_time(fig.title, fig.time_s);
    let canvas = layout.render(path, &title, |root| draw(root, &layout, fig))?;
    Ok((canvas, layout))
}

fn draw(root: &Root, layout: &Layout, fig: &FieldMap) -> DrawResult<()> {
    let (w_mm, h_mm) = (fig.nx as f64 * fig.cell_mm, fig.ny as f64 * fig.cell_mm);
    let chart = layout.chart(root, (0.0, w_mm), (0.0, h_mm), "x (mm)", "y (mm)")?;
    let cols = raster::uniform_index(layout.plot.w, fig.nx);
    let rows: Vec<usize> = raster::uniform_index(layout.plot.h, fig.ny)
        .into_iter()
        .rev()
        .collect();
    let rgb = raster::image(&cols, &rows, |x, y| {
        let k = y * fig.nx + x;
        if fig.mask.get(k).copied().unwrap_or(false) {
            WALL
        } else {
            fig.bar.colour(fig.values[k])
        }
    });
    let area = chart.plotting_area();
    if let Some(image) =
        BitMapElement::with_owned_buffer((0, 0), (layout.plot.w, layout.plot.h), rgb)
    {
        area.strip_coord_spec().draw(&image)?;
    }
    let px_per_mm = layout.plot.w as f64 / w_mm;
    match &fig.disks_bar {
        None => {
            for d in fig.disks {
                area.draw(&Circle::new(
                    (d.x_mm, d.y_mm),
                    d.r_mm * px_per_mm,
                    WHITE.stroke_width(1),
                ))?;
            }
        }
        Some(bar) => {
            for d in fig.disks {
                let fill = d.value.map_or(NO_VALUE, |v| {
                    let [r, g, b] = bar.colour(v);
                    RGBColor(r, g, b)
                });
                let r = d.r_mm * px_per_mm;
                area.draw(&Circle::new((d.x_mm, d.y_mm), r, fill.filled()))?;
                if r >= 3.0 {
                    area.draw(&Circle::new(
                        (d.x_mm, d.y_mm),
                        r,
                        BLACK.mix(0.6).stroke_width(1),
                    ))?;
                }
            }
        }
    }
    let p = layout.plot;
    root.draw(&Rectangle::new(
        [
            (p.x as i32, p.y as i32),
            ((p.x + p.w) as i32, (p.y + p.h) as i32),
        ],
        BLACK.stroke_width(1),
    ))?;
    colour_bar::draw(root, layout, layout.strips[0], &fig.bar)?;
    if let Some(bar) = &fig.disks_bar {
        colour_bar::draw(root, layout, layout.strips[1], bar)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{assert_bar_ends, close, scratch, Png};
    use crate::viridis;

    /// A field of `nx × ny` cells, 0 on the left half and 1 on the right half.
    fn halves(nx: usize, ny: usize) -> Vec<f64> {
        (0..nx * ny)
            .map(|k| if k % nx < nx / 2 { 0.0 } else { 1.0 })
            .collect()
    }

    fn fig<'a>(
        values: &'a [f64],
        mask: &'a [bool],
        disks: &'a [Disk],
        disks_bar: Option<ColourBar<'a>>,
    ) -> FieldMap<'a> {
        FieldMap {
            title: "test field",
            time_s: Some(0.25),
            nx: 40,
            ny: 20,
            cell_mm: 0.5,
            values,
            mask,
            bar: ColourBar {
                label: "|u| (m/s)",
                min: 0.0,
                max: 1.0,
            },
            disks,
            disks_bar,
            width_px: 700,
        }
    }

    #[test]
    fn writes_a_png_of_the_layout_size() {
        let dir = scratch("field-size");
        let values = halves(40, 20);
        let disks = [Disk {
            x_mm: 10.0,
            y_mm: 5.0,
            r_mm: 2.0,
            value: Some(0.5),
        }];
        let f = fig(&values, &[], &disks, None);
        let path = dir.join("f.png");
        field_map(&path, &f).unwrap();
        let png = Png::read(&path);
        let (_, layout) = render(&path, &f).unwrap();
        assert_eq!((png.width, png.height), (700, layout.height));
        assert!(!path.with_extension("png.tmp").exists());
    }

    #[test]
    fn the_colour_bar_runs_from_the_dark_to_the_bright_end_of_viridis() {
        let dir = scratch("field-bar");
        let values = halves(40, 20);
        let disks = [Disk {
            x_mm: 10.0,
            y_mm: 5.0,
            r_mm: 2.0,
            value: Some(3.0),
        }];
        let dbar = ColourBar {
            label: "d (mm)",
            min: 2.0,
            max: 4.0,
        };
        let f = fig(&values, &[], &disks, Some(dbar));
        let path = dir.join("f.png");
        field_map(&path, &f).unwrap();
        let (_, layout) = render(&path, &f).unwrap();
        let png = Png::read(&path);
        assert_eq!(layout.strips.len(), 2);
        for strip in &layout.strips {
            assert_bar_ends(&png, *strip);
        }
    }

    #[test]
    fn a_field_dark_on_the_left_and_bright_on_the_right_renders_so() {
        let dir = scratch("field-halves");
        let values = halves(40, 20);
        let f = fig(&values, &[], &[], None);
        let path = dir.join("f.png");
        field_map(&path, &f).unwrap();
        let (_, layout) = render(&path, &f).unwrap();
        let png = Png::read(&path);
        let p = layout.plot;
        let (y, left, right) = (p.y + p.h / 2, p.x + p.w / 4, p.x + 3 * p.w / 4);
        assert!(
            close(png.at(left, y), viridis(0.0), 0),
            "{:?}",
            png.at(left, y)
        );
        assert!(
            close(png.at(right, y), viridis(1.0), 0),
            "{:?}",
            png.at(right, y)
        );
    }

    #[test]
    fn wall_cells_are_grey() {
        let dir = scratch("field-walls");
        let values = halves(40, 20);
        let mask: Vec<bool> = (0..800).map(|k| k / 40 < 10).collect();
        let f = fig(&values, &mask, &[], None);
        let path = dir.join("f.png");
        let (canvas, layout) = render(&path, &f).unwrap();
        let p = layout.plot;
        let o = (((p.y + 3 * p.h / 4) * canvas.width + p.x + p.w / 4) * 3) as usize;
        assert_eq!(canvas.rgb[o..o + 3], WALL);
    }

    #[test]
    fn a_missing_directory_is_named_in_the_error() {
        let dir = scratch("field-bad-path");
        let values = halves(40, 20);
        let path = dir.join("no/such/dir/f.png");
        let err = field_map(&path, &fig(&values, &[], &[], None)).unwrap_err();
        assert!(matches!(err, FigureError::Write { .. }), "{err:?}");
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
    }

    #[test]
    fn values_that_do_not_fill_the_grid_are_refused() {
        let values = vec![0.0; 10];
        let err = field_map(Path::new("x.png"), &fig(&values, &[], &[], None)).unwrap_err();
        assert!(matches!(err, FigureError::Input { .. }), "{err:?}");
        assert!(
            err.to_string().contains("x.png") && err.to_string().contains("expected 800"),
            "{err}"
        );
    }

    /// Not a test: writes a full-size frame (1385 × 801 cells, 5000 disks) to
    /// `$TMPDIR/figures-demo-field.png` and prints the render time. Run with
    /// `cargo test --release -p figures -- --ignored --nocapture full_size`.
    #[test]
    #[ignore]
    fn full_size_frame() {
        let (nx, ny) = (1385, 801);
        let values: Vec<f64> = (0..nx * ny)
            .map(|k| {
                let (x, y) = ((k % nx) as f64 / nx as f64, (k / nx) as f64 / ny as f64);
                (6.0 * x).sin().abs() * y
            })
            .collect();
        let mask: Vec<bool> = (0..nx * ny)
            .map(|k| k % nx < 3 || k % nx >= nx - 3 || k / nx < 3)
            .collect();
        let mut disks = Vec::new();
        let (cols, cell) = (100, 0.2);
        for k in 0..5000 {
            let (i, j) = (k % cols, k / cols);
            disks.push(Disk {
                x_mm: (i as f64 + 0.5 + 0.5 * (j % 2) as f64) * 2.7,
                y_mm: (j as f64 + 0.5) * 2.4,
                r_mm: 1.0 + 0.2 * ((k * 7919) % 11) as f64 / 10.0,
                value: Some(k as f64),
            });
        }
        let f = FieldMap {
            title: "full-size frame",
            time_s: Some(1.5),
            nx,
            ny,
            cell_mm: cell,
            values: &values,
            mask: &mask,
            bar: ColourBar {
                label: "|u| (m/s)",
                min: 0.0,
                max: 1.0,
            },
            disks: &disks,
            disks_bar: None,
            width_px: 1600,
        };
        let path = std::env::temp_dir().join("figures-demo-field.png");
        let t = std::time::Instant::now();
        field_map(&path, &f).unwrap();
        println!(
            "outlines: {:.3} s -> {}",
            t.elapsed().as_secs_f64(),
            path.display()
        );
        let bar = ColourBar {
            label: "index",
            min: 0.0,
            max: 5000.0,
        };
        let path = std::env::temp_dir().join("figures-demo-field-filled.png");
        let t = std::time::Instant::now();
        field_map(
            &path,
            &FieldMap {
                disks_bar: Some(bar),
                ..f
            },
        )
        .unwrap();
        println!(
            "filled: {:.3} s -> {}",
            t.elapsed().as_secs_f64(),
            path.display()
        );
    }
}

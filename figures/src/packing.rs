//! A picture of a packing: disks in their container filled by a value (radius, speed, …)
//! on a colour bar, the container's walls as the plot's frame.

use std::path::Path;

use plotters::prelude::*;

use crate::canvas::{self, Canvas};
use crate::layout::{container_layout, DrawResult, Layout, Root};
use crate::{colour_bar, ColourBar, Disk, FigureError};

/// Disks in a `width_mm` × `height_mm` container (origin at its lower-left corner), each
/// filled by its `value` on `bar` (light grey without one).
#[derive(Debug, Clone, Copy)]
pub struct Packing<'a> {
    /// Figure title; the simulated time is appended when given.
    pub title: &'a str,
    /// Simulated time (s).
    pub time_s: Option<f64>,
    /// Container width (mm).
    pub width_mm: f64,
    /// Container height drawn (mm).
    pub height_mm: f64,
    /// The disks (mm).
    pub disks: &'a [Disk],
    /// The disks' colour bar.
    pub bar: ColourBar<'a>,
    /// Picture width; the height follows from the container's aspect ratio.
    pub width_px: u32,
}

/// Fill of disks without a value.
const NO_VALUE: RGBColor = RGBColor(200, 200, 200);

/// Writes `fig` as a PNG at `path`.
pub fn packing(path: &Path, fig: &Packing) -> Result<(), FigureError> {
    render(path, fig)?.0.save_png(path)
}

/// Draws `fig`; returns the picture and its layout.
pub(crate) fn render(path: &Path, fig: &Packing) -> Result<(Canvas, Layout), FigureError> {
    let layout = container_layout(path, fig.width_px, fig.width_mm, fig.height_mm)?;
    let title = canvas::title_with_time(fig.title, fig.time_s);
    let canvas = layout.render(path, &title, |root| draw(root, &layout, fig))?;
    Ok((canvas, layout))
}

fn draw(root: &Root, layout: &Layout, fig: &Packing) -> DrawResult<()> {
    let chart = layout.chart(
        root,
        (0.0, fig.width_mm),
        (0.0, fig.height_mm),
        "x (mm)",
        "y (mm)",
    )?;
    let area = chart.plotting_area();
    let px_per_mm = layout.plot.w as f64 / fig.width_mm;
    for d in fig.disks {
        let fill = d.value.map_or(NO_VALUE, |v| {
            let [r, g, b] = fig.bar.colour(v);
            RGBColor(r, g, b)
        });
        let r = d.r_mm * px_per_mm;
        area.draw(&Circle::new((d.x_mm, d.y_mm), r, fill.filled()))?;
        if r >= 4.0 {
            area.draw(&Circle::new(
                (d.x_mm, d.y_mm),
                r,
                BLACK.mix(0.5).stroke_width(1),
            ))?;
        }
    }
    let p = layout.plot;
    let wall = (2.0 * layout.scale).round() as u32;
    root.draw(&Rectangle::new(
        [
            (p.x as i32, p.y as i32),
            ((p.x + p.w) as i32, (p.y + p.h) as i32),
        ],
        BLACK.stroke_width(wall),
    ))?;
    colour_bar::draw(root, layout, layout.strips[0], &fig.bar)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{assert_bar_ends, close, scratch, Png};
    use crate::viridis;

    #[test]
    fn writes_a_png_with_disks_in_their_colours() {
        let disks = [
            Disk {
                x_mm: 10.0,
                y_mm: 10.0,
                r_mm: 4.0,
                value: Some(4.0),
            },
            Disk {
                x_mm: 30.0,
                y_mm: 10.0,
                r_mm: 2.0,
                value: Some(2.0),
            },
        ];
        let f = Packing {
            title: "packing",
            time_s: None,
            width_mm: 40.0,
            height_mm: 20.0,
            disks: &disks,
            bar: ColourBar {
                label: "radius (mm)",
                min: 2.0,
                max: 4.0,
            },
            width_px: 600,
        };
        let path = scratch("packing").join("packing.png");
        packing(&path, &f).unwrap();
        let png = Png::read(&path);
        let (_, layout) = render(&path, &f).unwrap();
        assert_eq!((png.width, png.height), (600, layout.height));
        assert_bar_ends(&png, layout.strips[0]);
        let p = layout.plot;
        let at = |x: f64, y: f64| {
            png.at(
                p.x + (x / 40.0 * p.w as f64) as u32,
                p.y + p.h - (y / 20.0 * p.h as f64) as u32,
            )
        };
        assert!(close(at(10.0, 10.0), viridis(1.0), 0));
        assert!(close(at(30.0, 10.0), viridis(0.0), 0));
        assert_eq!(at(20.0, 15.0), [255, 255, 255]);
    }

    #[test]
    fn a_missing_directory_is_named_in_the_error() {
        let f = Packing {
            title: "packing",
            time_s: None,
            width_mm: 40.0,
            height_mm: 20.0,
            disks: &[],
            bar: ColourBar {
                label: "radius (mm)",
                min: 2.0,
                max: 4.0,
            },
            width_px: 600,
        };
        let path = scratch("packing-bad-path").join("missing/packing.png");
        let err = packing(&path, &f).unwrap_err();
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
    }
}

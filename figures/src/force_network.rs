//! The normal contact-force network (Ngoma et al., Phys. Rev. E 97, 052902 (2018),
//! Fig. 12): a segment between the centres of each pair of touching disks, as wide as its
//! force relative to the largest and coloured by it, over faint disk outlines.

use std::path::Path;

use plotters::prelude::*;

use crate::canvas::{self, Canvas};
use crate::layout::{container_layout, DrawResult, Layout, Root};
use crate::{colour_bar, ColourBar, Disk, FigureError};

/// Normal contact-force network (paper Fig. 12): segments `(from, to, force)` between the
/// centres of touching disks (mm), line width proportional to the force (widest =
/// `max_width_px`), coloured by force on a colour bar; optional faint disk outlines;
/// container `width_mm` × `height_mm`.
#[derive(Debug, Clone, Copy)]
pub struct ForceNetwork<'a> {
    /// Figure title; the simulated time is appended when given.
    pub title: &'a str,
    /// Simulated time (s).
    pub time_s: Option<f64>,
    /// Container width (mm).
    pub width_mm: f64,
    /// Container height drawn (mm).
    pub height_mm: f64,
    /// Contacts: centre, centre (mm) and normal force (the bar's units).
    pub segments: &'a [([f64; 2], [f64; 2], f64)],
    /// Disks drawn as faint outlines (may be empty).
    pub disks: &'a [Disk],
    /// The forces' colour bar.
    pub bar: ColourBar<'a>,
    /// Line width of the largest force (pixels, at least 1).
    pub max_width_px: u32,
    /// Picture width; the height follows from the container's aspect ratio.
    pub width_px: u32,
}

/// Outline colour of the disks.
const OUTLINE: RGBColor = RGBColor(190, 190, 190);

/// Writes `fig` as a PNG at `path`.
pub fn force_network(path: &Path, fig: &ForceNetwork) -> Result<(), FigureError> {
    render(path, fig)?.0.save_png(path)
}

/// Draws `fig`; returns the picture and its layout.
pub(crate) fn render(path: &Path, fig: &ForceNetwork) -> Result<(Canvas, Layout), FigureError> {
    let layout = container_layout(path, fig.width_px, fig.width_mm, fig.height_mm)?;
    let title = canvas::title_with_time(fig.title, fig.time_s);
    let canvas = layout.render(path, &title, |root| draw(root, &layout, fig))?;
    Ok((canvas, layout))
}

fn draw(root: &Root, layout: &Layout, fig: &ForceNetwork) -> DrawResult<()> {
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
        area.draw(&Circle::new(
            (d.x_mm, d.y_mm),
            d.r_mm * px_per_mm,
            OUTLINE.stroke_width(1),
        ))?;
    }
    let finite = |s: &&([f64; 2], [f64; 2], f64)| s.2.is_finite();
    let largest = fig
        .segments
        .iter()
        .filter(finite)
        .fold(0.0_f64, |m, s| m.max(s.2.abs()));
    let mut order: Vec<_> = fig.segments.iter().filter(finite).collect();
    // The strongest chains drawn last, on top.
    order.sort_by(|a, b| a.2.abs().total_cmp(&b.2.abs()));
    let widest = fig.max_width_px.max(1) as f64;
    for (a, b, f) in order {
        let width = if largest > 0.0 {
            (f.abs() / largest * widest).round().max(1.0) as u32
        } else {
            1
        };
        let [r, g, bl] = fig.bar.colour(*f);
        area.draw(&PathElement::new(
            vec![(a[0], a[1]), (b[0], b[1])],
            RGBColor(r, g, bl).stroke_width(width),
        ))?;
    }
    let p = layout.plot;
    root.draw(&Rectangle::new(
        [
            (p.x as i32, p.y as i32),
            ((p.x + p.w) as i32, (p.y + p.h) as i32),
        ],
        BLACK.stroke_width(1),
    ))?;
    colour_bar::draw(root, layout, layout.strips[0], &fig.bar)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{assert_bar_ends, close, scratch, Png};
    use crate::viridis;

    fn fig<'a>(segments: &'a [([f64; 2], [f64; 2], f64)], disks: &'a [Disk]) -> ForceNetwork<'a> {
        ForceNetwork {
            title: "normal contact forces",
            time_s: Some(2.0),
            width_mm: 40.0,
            height_mm: 30.0,
            segments,
            disks,
            bar: ColourBar {
                label: "normal force (N/m)",
                min: 0.0,
                max: 4.0,
            },
            max_width_px: 9,
            width_px: 640,
        }
    }

    #[test]
    fn writes_a_png_whose_strongest_chain_is_wide_and_bright() {
        let disks = [
            Disk {
                x_mm: 10.0,
                y_mm: 10.0,
                r_mm: 5.0,
                value: None,
            },
            Disk {
                x_mm: 20.0,
                y_mm: 10.0,
                r_mm: 5.0,
                value: None,
            },
            Disk {
                x_mm: 15.0,
                y_mm: 18.7,
                r_mm: 5.0,
                value: None,
            },
        ];
        let segments = [
            ([10.0, 10.0], [20.0, 10.0], 4.0),
            ([10.0, 10.0], [15.0, 18.7], 1.0),
            ([20.0, 10.0], [15.0, 18.7], f64::NAN),
        ];
        let path = scratch("force-network").join("forces.png");
        let f = fig(&segments, &disks);
        force_network(&path, &f).unwrap();
        let png = Png::read(&path);
        let (_, layout) = render(&path, &f).unwrap();
        assert_eq!((png.width, png.height), (640, layout.height));
        assert_bar_ends(&png, layout.strips[0]);
        // Midpoint of the strongest segment and 3 px off its axis: still the line.
        let p = layout.plot;
        let x = p.x + (15.0 / 40.0 * p.w as f64) as u32;
        let y = p.y + p.h - (10.0 / 30.0 * p.h as f64) as u32;
        assert!(close(png.at(x, y), viridis(1.0), 0), "{:?}", png.at(x, y));
        assert!(
            close(png.at(x, y - 3), viridis(1.0), 0),
            "{:?}",
            png.at(x, y - 3)
        );
    }

    #[test]
    fn a_missing_directory_is_named_in_the_error() {
        let path = scratch("force-network-bad-path").join("missing/forces.png");
        let err = force_network(&path, &fig(&[], &[])).unwrap_err();
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
    }

    #[test]
    fn an_empty_container_is_refused() {
        let f = ForceNetwork {
            width_mm: 0.0,
            ..fig(&[], &[])
        };
        let err = force_network(Path::new("forces.png"), &f).unwrap_err();
        assert!(matches!(err, FigureError::Input { .. }), "{err:?}");
    }
}

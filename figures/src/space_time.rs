//! The space–time diagram of the fluidized zone (Ngoma et al., Phys. Rev. E 97, 052902
//! (2018), Fig. 13b): the void fraction above the aperture against time and height, with
//! the fluidized height `h_f(t)`, the bed height `H_0` and the onset time `t_0` drawn over
//! it.

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::canvas::{self, Canvas};
use crate::layout::{input_error, DrawResult, Layout, Root};
use crate::{colour_bar, raster, ColourBar, FigureError};

/// Width and height of a space–time diagram (pixels).
pub const SPACE_TIME_SIZE_PX: (u32, u32) = (1200, 720);

/// Space–time diagram (paper Fig. 13b): x axis time (s), y axis height above the aperture
/// (mm), colour = `values[t * heights_mm.len() + row]` (void fraction, 0..1), with the
/// curve `hf_mm[t]` (fluidized height; empty for none, NaN entries break it) drawn over
/// it, a horizontal dashed line at `h0_mm`, and a vertical marker with label at `t0_s`
/// when Some. `times_s` and `heights_mm` ascend; the picture is [`SPACE_TIME_SIZE_PX`].
#[derive(Debug, Clone, Copy)]
pub struct SpaceTime<'a> {
    /// Figure title.
    pub title: &'a str,
    /// Sample times (s), ascending.
    pub times_s: &'a [f64],
    /// Sample heights above the aperture (mm), ascending.
    pub heights_mm: &'a [f64],
    /// `times_s.len() * heights_mm.len()` values, time-major.
    pub values: &'a [f64],
    /// The values' colour bar.
    pub bar: ColourBar<'a>,
    /// Fluidized height at each time (mm), or empty.
    pub hf_mm: &'a [f64],
    /// Bed height (mm).
    pub h0_mm: f64,
    /// Fluidization onset (s), if reached.
    pub t0_s: Option<f64>,
}

/// Colour of the fluidized-height curve.
const HF: RGBColor = RGBColor(230, 40, 40);

/// Writes `fig` as a PNG at `path`.
pub fn space_time(path: &Path, fig: &SpaceTime) -> Result<(), FigureError> {
    render(path, fig)?.0.save_png(path)
}

/// `[first, last]` of ascending `v`, widened by a unit when it is a single point.
fn span(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = (v[0], v[v.len() - 1]);
    if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    }
}

fn check_axis(path: &Path, name: &str, v: &[f64]) -> Result<(), FigureError> {
    if v.is_empty() {
        return Err(input_error(path, format!("`{name}` is empty")));
    }
    if v.iter().any(|x| !x.is_finite()) || v.windows(2).any(|w| w[1] < w[0]) {
        return Err(input_error(
            path,
            format!("`{name}` must be finite and ascending"),
        ));
    }
    Ok(())
}

/// Draws `fig`; returns the picture and its layout.
pub(crate) fn render(path: &Path, fig: &SpaceTime) -> Result<(Canvas, Layout), FigureError> {
    check_axis(path, "times_s", fig.times_s)?;
    check_axis(path, "heights_mm", fig.heights_mm)?;
    let (nt, nh) = (fig.times_s.len(), fig.heights_mm.len());
    if fig.values.len() != nt * nh {
        return Err(input_error(
            path,
            format!(
                "{} values for {nt} times × {nh} heights; expected {}",
                fig.values.len(),
                nt * nh
            ),
        ));
    }
    if !fig.hf_mm.is_empty() && fig.hf_mm.len() != nt {
        return Err(input_error(
            path,
            format!(
                "{} fluidized heights for {nt} times; expected {nt} or none",
                fig.hf_mm.len()
            ),
        ));
    }
    let (w, h) = SPACE_TIME_SIZE_PX;
    let layout = Layout::new(w, 1, 0.0, Some(h)).map_err(|r| input_error(path, r))?;
    let canvas = layout.render(path, fig.title, |root| draw(root, &layout, fig))?;
    Ok((canvas, layout))
}

fn draw(root: &Root, layout: &Layout, fig: &SpaceTime) -> DrawResult<()> {
    let (t, z) = (span(fig.times_s), span(fig.heights_mm));
    let mut chart = layout.chart(root, t, z, "time (s)", "height above the aperture (mm)")?;
    let nh = fig.heights_mm.len();
    let cols = raster::nearest_index(layout.plot.w, t.0, t.1, fig.times_s);
    let rows = raster::nearest_index(layout.plot.h, -z.1, -z.0, &descending(fig.heights_mm));
    let rgb = raster::image(&cols, &rows, |it, ir| {
        fig.bar.colour(fig.values[it * nh + (nh - 1 - ir)])
    });
    if let Some(image) =
        BitMapElement::with_owned_buffer((0, 0), (layout.plot.w, layout.plot.h), rgb)
    {
        chart.plotting_area().strip_coord_spec().draw(&image)?;
    }
    let line = (2.0 * layout.scale).round() as u32;
    let label = canvas::text(layout.label_px()).color(&BLACK);
    // The curve, broken where h_f is not a number.
    let mut labelled = false;
    for run in fig
        .times_s
        .iter()
        .zip(fig.hf_mm)
        .map(|(&t, &h)| (t, h))
        .collect::<Vec<_>>()
        .split(|p| !p.1.is_finite())
        .filter(|r| !r.is_empty())
    {
        let s = chart.draw_series(std::iter::once(PathElement::new(
            run.to_vec(),
            HF.stroke_width(line),
        )))?;
        if !labelled {
            s.label("fluidized height h_f").legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], HF.stroke_width(line))
            });
            labelled = true;
        }
    }
    if fig.h0_mm.is_finite() {
        let dash = (8.0 * layout.scale) as u32;
        chart
            .draw_series(std::iter::once(DashedPathElement::new(
                vec![(t.0, fig.h0_mm), (t.1, fig.h0_mm)],
                dash,
                dash / 2,
                WHITE.stroke_width(line),
            )))?
            .label(format!("bed height H₀ = {:.1} mm", fig.h0_mm))
            .legend(move |(x, y)| {
                DashedPathElement::new(vec![(x, y), (x + 20, y)], 6, 3, BLACK.stroke_width(line))
            });
    }
    if let Some(t0) = fig.t0_s.filter(|t0| t0.is_finite()) {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(t0, z.0), (t0, z.1)],
            WHITE.stroke_width(line),
        )))?;
        let at = chart.backend_coord(&(t0, z.1));
        let text = format!("t₀ = {t0:.2} s");
        let (tw, th) = root.estimate_text_size(&text, &label)?;
        let pad = (4.0 * layout.scale) as i32;
        // Right of the marker, or left of it when the label would leave the plot.
        let right_edge = chart
            .backend_coord(&(fig.times_s[fig.times_s.len() - 1], z.1))
            .0;
        let x = if at.0 + 3 * pad + tw as i32 > right_edge {
            at.0 - 2 * pad - tw as i32
        } else {
            at.0 + 2 * pad
        };
        // At the foot of the marker, clear of the legend in the upper corner.
        let y = chart.backend_coord(&(t0, z.0)).1 - 3 * pad - th as i32;
        root.draw(&Rectangle::new(
            [
                (x - pad, y - pad),
                (x + tw as i32 + pad, y + th as i32 + pad),
            ],
            WHITE.mix(0.85).filled(),
        ))?;
        root.draw(&Text::new(text, (x, y), label.clone()))?;
    }
    if !fig.hf_mm.is_empty() || fig.h0_mm.is_finite() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin((10.0 * layout.scale) as u32)
            .label_font(label)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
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

/// `v` reversed, negated: ascending coordinates of the rows from the top.
fn descending(v: &[f64]) -> Vec<f64> {
    v.iter().rev().map(|x| -x).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{assert_bar_ends, close, scratch, Png};
    use crate::viridis;

    /// 50 times × 30 heights; void fraction 1 below the fluidized height, 0.2 above.
    fn data() -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let times: Vec<f64> = (0..50).map(|k| 0.1 * k as f64).collect();
        let heights: Vec<f64> = (0..30).map(|k| 2.0 * k as f64).collect();
        let hf: Vec<f64> = times.iter().map(|t| (12.0 * t).min(58.0)).collect();
        let mut values = Vec::new();
        for &h_f in &hf {
            for &z in &heights {
                values.push(if z < h_f { 1.0 } else { 0.0 });
            }
        }
        (times, heights, values, hf)
    }

    fn fig<'a>(d: &'a (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>)) -> SpaceTime<'a> {
        SpaceTime {
            title: "void fraction above the aperture",
            times_s: &d.0,
            heights_mm: &d.1,
            values: &d.2,
            bar: ColourBar {
                label: "void fraction",
                min: 0.0,
                max: 1.0,
            },
            hf_mm: &d.3,
            h0_mm: 40.0,
            t0_s: Some(1.2),
        }
    }

    #[test]
    fn writes_a_png_of_the_fixed_size_with_its_bar() {
        let dir = scratch("space-time");
        let d = data();
        let path = dir.join("st.png");
        space_time(&path, &fig(&d)).unwrap();
        let png = Png::read(&path);
        assert_eq!((png.width, png.height), SPACE_TIME_SIZE_PX);
        let (_, layout) = render(&path, &fig(&d)).unwrap();
        assert_bar_ends(&png, layout.strips[0]);
        // Early times at the top are above h_f: dark; late times at the bottom: bright.
        let p = layout.plot;
        let (x_early, x_late) = (p.x + p.w / 20, p.x + 19 * p.w / 20);
        assert!(close(png.at(x_late, p.y + p.h - 5), viridis(1.0), 0));
        assert!(close(png.at(x_early + 40, p.y + p.h / 2), viridis(0.0), 0));
    }

    #[test]
    fn mismatched_lengths_are_refused_naming_the_file() {
        let mut d = data();
        d.2.pop();
        let err = space_time(Path::new("st.png"), &fig(&d)).unwrap_err();
        assert!(
            err.to_string().contains("st.png") && err.to_string().contains("expected 1500"),
            "{err}"
        );
        let mut d = data();
        d.0.swap(0, 1);
        let err = space_time(Path::new("st.png"), &fig(&d)).unwrap_err();
        assert!(err.to_string().contains("ascending"), "{err}");
    }

    #[test]
    fn a_missing_directory_is_named_in_the_error() {
        let d = data();
        let path = scratch("space-time-bad-path").join("missing/st.png");
        let err = space_time(&path, &fig(&d)).unwrap_err();
        assert!(err.to_string().contains(&*path.to_string_lossy()), "{err}");
    }
}

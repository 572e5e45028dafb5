//! Where the parts of a figure go, in pixels: a title band on top, the plot with its axis
//! label areas, and colour-bar columns on the right. Sizes grow with the figure's width so
//! text keeps its proportion to the picture.

use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::canvas::{self, Canvas};
use crate::FigureError;

/// The drawing area of a whole figure.
pub(crate) type Root<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// A chart with f64 axes.
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// What plotters' drawing calls return.
pub(crate) type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// A pixel rectangle, `x`/`y` of its top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Rect {
    pub x: u32,
    pub y: u32,
    pub w: u32,
    pub h: u32,
}

/// The pixel layout of a figure.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Layout {
    /// Picture width.
    pub width: u32,
    /// Picture height.
    pub height: u32,
    /// Size factor of text and margins (1 at 1000 px wide).
    pub scale: f64,
    /// Centre line of the title band.
    pub title_y: u32,
    /// The plotting area.
    pub plot: Rect,
    /// The colour strips of the bars, left to right.
    pub strips: Vec<Rect>,
}

/// Unscaled sizes (pixels at a 1000 px wide figure).
const TITLE_H: f64 = 44.0;
const Y_LABELS_W: f64 = 86.0;
const X_LABELS_H: f64 = 62.0;
const RIGHT_PAD: f64 = 26.0;
const BOTTOM_PAD: f64 = 8.0;
const BAR_GAP: f64 = 20.0;
const BAR_STRIP: f64 = 22.0;
const BAR_LABELS_W: f64 = 100.0;
/// The shortest colour bar (unscaled): room for its ticks and its label, so a flat plot
/// gets a bar taller than itself.
const MIN_BAR_H: f64 = 260.0;
/// The smallest plot side drawn, in pixels.
const MIN_PLOT: u32 = 40;

fn px(v: f64, s: f64) -> u32 {
    (v * s).round() as u32
}

impl Layout {
    /// A figure `width` pixels wide with `bars` colour bars whose plot has the aspect
    /// ratio `aspect` (height / width) of the data, or the fixed `height` when given.
    pub fn new(
        width: u32,
        bars: usize,
        aspect: f64,
        height: Option<u32>,
    ) -> Result<Layout, String> {
        let s = (width as f64 / 1000.0).clamp(0.8, 2.0);
        let bar_w = px(BAR_GAP, s) + px(BAR_STRIP, s) + px(BAR_LABELS_W, s);
        let fixed = px(Y_LABELS_W, s) + px(RIGHT_PAD, s) + bars as u32 * bar_w;
        let plot_w = width.saturating_sub(fixed);
        if plot_w < MIN_PLOT {
            return Err(format!(
                "a width of {width} px leaves a plot {plot_w} px wide; give at least {} px",
                fixed + MIN_PLOT
            ));
        }
        let above = px(TITLE_H, s);
        let below = px(X_LABELS_H, s) + px(BOTTOM_PAD, s);
        let bar_h = if bars > 0 { px(MIN_BAR_H, s) } else { 0 };
        let (plot_h, height) = match height {
            Some(h) => {
                let plot_h = h.saturating_sub(above + below);
                if plot_h < MIN_PLOT.max(bar_h) {
                    return Err(format!("a height of {h} px leaves no room for the plot"));
                }
                (plot_h, h)
            }
            None => {
                if !(aspect.is_finite() && aspect > 0.0) {
                    return Err(format!(
                        "the plotted region's aspect ratio {aspect} is not a positive number"
                    ));
                }
                let plot_h = ((plot_w as f64 * aspect).round() as u32).max(1);
                if plot_h > 16 * width {
                    return Err(format!("the plotted region is {aspect} times taller than wide; a {plot_h} px tall plot is too large"));
                }
                (plot_h, above + plot_h.max(bar_h) + below)
            }
        };
        // Plot and bars share a band between the title and the x labels, centred in it.
        let band = height - above - below;
        let plot = Rect {
            x: px(Y_LABELS_W, s),
            y: above + (band - plot_h) / 2,
            w: plot_w,
            h: plot_h,
        };
        let strip_h = plot_h.max(bar_h);
        let main_w = plot.x + plot.w + px(RIGHT_PAD, s);
        let strips = (0..bars as u32)
            .map(|i| Rect {
                x: main_w + i * bar_w + px(BAR_GAP, s),
                y: above + (band - strip_h) / 2,
                w: px(BAR_STRIP, s),
                h: strip_h,
            })
            .collect();
        Ok(Layout {
            width,
            height,
            scale: s,
            title_y: above / 2,
            plot,
            strips,
        })
    }

    /// Width of a bar's tick labels and title, right of its strip.
    pub fn bar_labels_w(&self) -> u32 {
        px(BAR_LABELS_W, self.scale)
    }

    /// Tick-label text size.
    pub fn label_px(&self) -> f64 {
        15.0 * self.scale
    }

    /// Axis-title text size.
    pub fn desc_px(&self) -> f64 {
        17.0 * self.scale
    }

    /// Figure-title text size.
    pub fn title_px(&self) -> f64 {
        21.0 * self.scale
    }

    /// The chart of the plot: axes over `x` × `y` (data units) with tick labels and the
    /// axis titles `x_title`, `y_title`.
    pub fn chart<'a, 'b>(
        &self,
        root: &'a Root<'b>,
        x: (f64, f64),
        y: (f64, f64),
        x_title: &str,
        y_title: &str,
    ) -> DrawResult<Chart<'a, 'b>> {
        let s = self.scale;
        let below = self.height - self.plot.y - self.plot.h;
        let mut chart = ChartBuilder::on(root)
            .margin_top(self.plot.y)
            .margin_bottom(below - px(X_LABELS_H, s))
            .margin_right(self.width - self.plot.x - self.plot.w)
            .x_label_area_size(px(X_LABELS_H, s))
            .y_label_area_size(self.plot.x)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
        let (fx, fy) = (canvas::tick_format(x.0, x.1), canvas::tick_format(y.0, y.1));
        let x_labels = (self.plot.w / px(110.0, s)).clamp(2, 10) as usize;
        let y_labels = (self.plot.h / px(70.0, s)).clamp(2, 10) as usize;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(x_labels)
            .y_labels(y_labels)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(canvas::text(self.label_px()))
            .draw()?;
        let p = self.plot;
        let x_at = (p.x + p.w / 2, p.y + p.h + px(44.0, s));
        self.centred(root, x_title, x_at, self.desc_px(), false)?;
        self.centred(
            root,
            y_title,
            (px(20.0, s), p.y + p.h / 2),
            self.desc_px(),
            true,
        )?;
        Ok(chart)
    }

    /// Draws `text` centred on `at`, rotated to read upwards when `upright`.
    pub fn centred(
        &self,
        root: &Root,
        text: &str,
        at: (u32, u32),
        size: f64,
        upright: bool,
    ) -> DrawResult<()> {
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let mut style = canvas::text(size).pos(Pos::new(HPos::Center, VPos::Center));
        if upright {
            style = style.transform(FontTransform::Rotate270);
        }
        root.draw(&Text::new(
            text.to_string(),
            (at.0 as i32, at.1 as i32),
            style,
        ))?;
        Ok(())
    }

    /// Draws a figure: a white picture with `title` centred in the title band, then `body`.
    pub fn render(
        &self,
        path: &Path,
        title: &str,
        body: impl FnOnce(&Root) -> DrawResult<()>,
    ) -> Result<Canvas, FigureError> {
        canvas::register_font(path)?;
        let mut canvas = Canvas::white(self.width, self.height);
        {
            let root = BitMapBackend::with_buffer(&mut canvas.rgb, (self.width, self.height))
                .into_drawing_area();
            let drawn = (|| -> DrawResult<()> {
                let centre = (self.plot.x + self.plot.w / 2, self.title_y);
                self.centred(&root, title, centre, self.title_px(), false)?;
                body(&root)?;
                root.present()?;
                Ok(())
            })();
            drawn.map_err(|e| canvas::draw_error(path, e))?;
        }
        Ok(canvas)
    }
}

/// An input error about the figure `path`.
/// The layout of a picture of a container `w_mm × h_mm` (one plot, its aspect the
/// container's), or the error naming a container without area.
pub(crate) fn container_layout(
    path: &Path,
    width_px: u32,
    w_mm: f64,
    h_mm: f64,
) -> Result<Layout, FigureError> {
    if !(w_mm.is_finite() && h_mm.is_finite() && w_mm > 0.0 && h_mm > 0.0) {
        return Err(input_error(
            path,
            format!("the container is {w_mm} × {h_mm} mm; both sides must be positive"),
        ));
    }
    Layout::new(width_px, 1, h_mm / w_mm, None).map_err(|r| input_error(path, r))
}

pub(crate) fn input_error(path: &Path, reason: impl Into<String>) -> FigureError {
    FigureError::Input {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plot_keeps_the_data_aspect_and_the_bars_sit_beside_it() {
        let l = Layout::new(1600, 2, 801.0 / 1385.0, None).unwrap();
        assert_eq!(l.width, 1600);
        let aspect = l.plot.h as f64 / l.plot.w as f64;
        assert!((aspect - 801.0 / 1385.0).abs() < 2.0 / l.plot.w as f64);
        assert_eq!(l.strips.len(), 2);
        assert!(l.strips[0].x > l.plot.x + l.plot.w);
        assert!(l.strips[1].x + l.strips[1].w < l.width);
        assert_eq!(l.strips[0].y, l.plot.y);
        assert_eq!(l.strips[0].h, l.plot.h);
    }

    #[test]
    fn a_flat_plot_gets_a_bar_taller_than_itself() {
        let l = Layout::new(1600, 1, 0.07, None).unwrap();
        let (p, b) = (l.plot, l.strips[0]);
        assert!(b.h > 3 * p.h);
        assert!(b.y < p.y && b.y + b.h > p.y + p.h);
        assert!(b.y + b.h < l.height);
    }

    #[test]
    fn a_figure_too_narrow_for_its_plot_is_refused() {
        assert!(Layout::new(150, 1, 1.0, None).is_err());
        assert!(Layout::new(800, 1, f64::NAN, None).is_err());
    }
}

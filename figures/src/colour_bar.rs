//! A vertical colour bar beside the plot: a viridis strip from the bar's minimum (bottom)
//! to its maximum (top), with tick labels and the bar's label on its right.

use plotters::prelude::*;

use crate::canvas;
use crate::layout::{DrawResult, Layout, Rect, Root};
use crate::{viridis, ColourBar};

/// Draws `bar` with its colour strip in `strip`.
pub(crate) fn draw(root: &Root, layout: &Layout, strip: Rect, bar: &ColourBar) -> DrawResult<()> {
    let (lo, hi) = bar.range();
    let labels_w = layout.bar_labels_w();
    let mut chart = ChartBuilder::on(root)
        .margin_left(strip.x)
        .margin_top(strip.y)
        .margin_bottom(layout.height - strip.y - strip.h)
        .margin_right(layout.width - strip.x - strip.w - labels_w)
        .right_y_label_area_size(labels_w)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let fmt = canvas::tick_format(lo, hi);
    let labels = (strip.h / 60).clamp(2, 8) as usize;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(labels)
        .y_label_formatter(&fmt)
        .label_style(canvas::text(layout.label_px()))
        .draw()?;
    let title_x = strip.x + strip.w + labels_w - (layout.desc_px() * 1.1) as u32;
    layout.centred(
        root,
        bar.label,
        (title_x, strip.y + strip.h / 2),
        layout.desc_px(),
        true,
    )?;
    // Top row exactly the maximum's colour, bottom row the minimum's.
    let last = strip.h.saturating_sub(1).max(1) as f64;
    let mut rgb = Vec::with_capacity(strip.w as usize * strip.h as usize * 3);
    for row in 0..strip.h {
        let c = viridis(1.0 - row as f64 / last);
        for _ in 0..strip.w {
            rgb.extend_from_slice(&c);
        }
    }
    let area = chart.plotting_area().strip_coord_spec();
    if let Some(image) = BitMapElement::with_owned_buffer((0, 0), (strip.w, strip.h), rgb) {
        area.draw(&image)?;
    }
    Ok(())
}

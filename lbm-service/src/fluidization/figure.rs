//! The space–time diagram of a fluidization run as a picture (paper Fig. 13b, c): the void
//! fraction of the ROI's rows over time, with the detected fluidized height `H_f(t)`, the
//! bed height `H_0` and `t_0` marked; `space_time.png` next to `space_time.csv`.

use std::path::Path;

use super::detect::Analysis;

/// Name of the picture.
pub const SPACE_TIME_PNG: &str = "space_time.png";

/// Writes `out/space_time.png` from the profiles (`profiles[k]` at `times[k]`, rows of
/// height `row_m`) and their analysis.
pub fn write_space_time(
    out: &Path,
    title: &str,
    times: &[f64],
    profiles: &[Vec<f64>],
    row_m: f64,
    analysis: &Analysis,
) -> Result<(), figures::FigureError> {
    let rows = profiles.first().map_or(0, Vec::len);
    let heights: Vec<f64> = (0..rows).map(|r| (r as f64 + 0.5) * row_m * 1e3).collect();
    let values: Vec<f64> = profiles
        .iter()
        .flat_map(|p| p.iter().copied().chain(std::iter::repeat(1.0)).take(rows))
        .collect();
    let hf: Vec<f64> = analysis
        .fluidized_height_m
        .iter()
        .map(|h| h * 1e3)
        .collect();
    figures::space_time(
        &out.join(SPACE_TIME_PNG),
        &figures::SpaceTime {
            title,
            times_s: times,
            heights_mm: &heights,
            values: &values,
            bar: figures::ColourBar {
                label: "void fraction of the row (–)",
                min: 0.0,
                max: 1.0,
            },
            hf_mm: &hf,
            h0_mm: analysis.h0_m * 1e3,
            t0_s: analysis.t0_s,
        },
    )
}

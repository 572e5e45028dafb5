//! `series.csv`: one row per output interval with the global quantities of the run.

use std::io::Write;

use crate::model::Dem;

/// The header row.
pub const HEADER: &str =
    "step,time_s,kinetic_energy_j_m,max_overlap_m,max_overlap_fraction,contacts,rebuilds";

/// Appends the current row of `dem` to `out`.
pub fn row(out: &mut impl Write, dem: &Dem) -> std::io::Result<()> {
    let s = dem.stats();
    writeln!(
        out,
        "{},{:e},{:e},{:e},{:e},{},{}",
        dem.step_count(),
        dem.time(),
        dem.kinetic_energy(),
        s.max_overlap,
        s.max_overlap_fraction,
        s.contacts,
        s.rebuilds
    )
}

//! Publication-style PNG figures of chimney runs, shared by the fluid service and the DEM
//! adapter: scalar field maps over the lattice, the space–time diagram of the fluidized
//! zone (Ngoma et al., Phys. Rev. E 97, 052902 (2018), Fig. 13b), the normal contact-force
//! network (ibid., Fig. 12), pictures of a packing, and GIF animations of PNG frames.
//!
//! Every figure has axes in mm (or s for time) with tick labels and titles, a title that
//! carries the simulated time when one is given, and a viridis colour bar with its label
//! and units. Text is drawn with DejaVu Sans embedded in the crate, so figures render the
//! same on a machine without system fonts. Files are written under a temporary name and
//! renamed when complete.
//!
//! Drawing uses `plotters` on an in-memory RGB buffer; scalar fields are rasterised into
//! the plotting area's pixels directly (nearest cell), so a 1385 × 801 field costs one pass
//! over the picture rather than one rectangle per cell.

mod animate;
mod canvas;
pub mod colormap;
mod colour_bar;
mod error;
mod field_map;
mod force_network;
mod layout;
mod packing;
mod raster;
mod space_time;
#[cfg(test)]
mod testing;

pub use animate::animate;
pub use colormap::viridis;
pub use error::{full_disk_advice, FigureError};
pub use field_map::{field_map, FieldMap};
pub use force_network::{force_network, ForceNetwork};
pub use packing::{packing, Packing};
pub use space_time::{space_time, SpaceTime, SPACE_TIME_SIZE_PX};

/// A disk drawn over a figure, in mm; `value` colours it where the figure fills disks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    /// Centre x (mm).
    pub x_mm: f64,
    /// Centre y (mm).
    pub y_mm: f64,
    /// Radius (mm).
    pub r_mm: f64,
    /// The value the disk is coloured by, if any (drawn light grey when `None`).
    pub value: Option<f64>,
}

/// A colour bar: the range mapped onto viridis and its label, units included
/// (e.g. `"|u| (m/s)"`). A range with `max <= min` is widened so it can be drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourBar<'a> {
    /// Label beside the bar, with units.
    pub label: &'a str,
    /// Value drawn in the darkest colour.
    pub min: f64,
    /// Value drawn in the brightest colour.
    pub max: f64,
}

impl ColourBar<'_> {
    /// The drawable range: `[min, max]`, widened when empty or not finite.
    pub(crate) fn range(&self) -> (f64, f64) {
        let (lo, hi) = (self.min, self.max);
        if !lo.is_finite() || !hi.is_finite() {
            return (0.0, 1.0);
        }
        if hi > lo {
            return (lo, hi);
        }
        if lo == 0.0 {
            (0.0, 1.0)
        } else {
            let d = 0.05 * lo.abs();
            (lo - d, lo + d)
        }
    }

    /// The viridis colour of `v` on this bar.
    pub(crate) fn colour(&self, v: f64) -> [u8; 3] {
        let (lo, hi) = self.range();
        viridis((v - lo) / (hi - lo))
    }
}

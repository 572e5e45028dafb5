//! Output of DEM-only runs: `series.csv`, VTK XML PolyData particles (`.vtp`), a PNG
//! picture of the packing. Files are written to a temporary name and renamed into place,
//! so a partial file is never left behind as if complete.

pub mod picture;
pub mod series;
pub mod vtp;

use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

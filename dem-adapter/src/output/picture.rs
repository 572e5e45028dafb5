//! The PNG picture of a packing (`packing.png`): the disks in their container, filled by
//! radius or by speed on a viridis colour bar, axes in mm, drawn by [`figures::packing`].

use std::path::Path;

use figures::{ColourBar, Disk, FigureError, Packing};

/// What the disks are coloured by.
#[derive(Debug, Clone, Copy)]
pub enum Colouring<'a> {
    /// The disk radius (mm).
    Radius,
    /// The speed `|v|` (mm/s) of each disk's velocity (m/s), one per disk.
    Speed(&'a [[f64; 2]]),
}

/// The message of a picture that could not be written, with the advice both programs give
/// for a full disk ([`figures::full_disk_advice`]; `elsewhere` names the option that moves
/// the picture, e.g. "--png a path").
pub fn failure(e: &FigureError, elsewhere: &str) -> String {
    match e.full_disk_advice(elsewhere) {
        Some(advice) => format!("{e} ({advice})"),
        None => e.to_string(),
    }
}

/// Picture width (pixels).
pub const WIDTH_PX: u32 = 1600;

/// Writes the picture of disks `[x, y, r]` (m) in a container `size_m = [width, height]`
/// (cropped at `height`) to `path`, titled `title` at the simulated time `time_s`.
pub fn write_png(
    path: &Path,
    title: &str,
    time_s: Option<f64>,
    disks: &[[f64; 3]],
    colouring: Colouring,
    size_m: [f64; 2],
) -> Result<(), FigureError> {
    let value = |k: usize, d: &[f64; 3]| match colouring {
        Colouring::Radius => Some(d[2] * 1e3),
        Colouring::Speed(v) => v.get(k).map(|v| v[0].hypot(v[1]) * 1e3),
    };
    let shown: Vec<Disk> = disks
        .iter()
        .enumerate()
        .map(|(k, d)| Disk {
            x_mm: d[0] * 1e3,
            y_mm: d[1] * 1e3,
            r_mm: d[2] * 1e3,
            value: value(k, d),
        })
        .collect();
    let (min, max) = shown
        .iter()
        .filter_map(|d| d.value)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (label, min) = match colouring {
        Colouring::Radius => ("disk radius (mm)", min),
        Colouring::Speed(_) => ("speed (mm/s)", 0.0),
    };
    figures::packing(
        path,
        &Packing {
            title,
            time_s,
            width_mm: size_m[0] * 1e3,
            height_mm: size_m[1] * 1e3,
            disks: &shown,
            bar: ColourBar { label, min, max },
            width_px: WIDTH_PX,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (issue 11): a picture on a full disk said only "cannot write …: No space
    /// left on device"; it now gives the advice lbm-service gives, in the same words.
    #[test]
    fn a_picture_on_a_full_disk_gives_the_advice() {
        let e = FigureError::Write {
            path: "out/packing.png".into(),
            source: std::io::ErrorKind::StorageFull.into(),
        };
        let said = failure(&e, "--out a directory");
        assert!(said.starts_with("cannot write out/packing.png: "), "{said}");
        assert!(
            said.ends_with(
                "(the disk is full: free some space on it, or give --out a directory on another disk)"
            ),
            "{said}"
        );
        let other = FigureError::Write {
            path: "out/packing.png".into(),
            source: std::io::ErrorKind::PermissionDenied.into(),
        };
        assert_eq!(failure(&other, "--out a directory"), other.to_string());
    }
}

//! VTK XML image data (`.vti`), point data on the lattice nodes, raw little-endian f64 in
//! an appended block with UInt64 size headers (VTK file format 1.0, which ParaView and
//! VTK ≥ 6 read). Node `(i, j)` sits at `((i + ½) h, (j + ½) h)` in SI.
//!
//! Written here rather than with a crate: the format is a fixed header and raw arrays, and
//! the maintained VTK crates are XML object models that would copy every field once more.

use std::io::Write;
use std::path::Path;

use super::atomic::{self, WriteError};

/// A named point-data array with 1 or 3 components (3: x, y, z interleaved).
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// Name shown in ParaView.
    pub name: &'a str,
    /// 1 (scalar) or 3 (vector).
    pub components: usize,
    /// Values, node-major, row-major `y·nx + x`.
    pub data: &'a [f64],
}

/// Writes an `nx × ny` image with spacing `h` (m) and the given fields.
pub fn write(
    path: &Path,
    nx: usize,
    ny: usize,
    h: f64,
    fields: &[Field],
) -> Result<(), WriteError> {
    atomic::write(path, |w| {
        let extent = format!("0 {} 0 {} 0 0", nx - 1, ny - 1);
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        )?;
        writeln!(
            w,
            r#"<ImageData WholeExtent="{extent}" Origin="{o:e} {o:e} 0" Spacing="{h:e} {h:e} {h:e}">"#,
            o = 0.5 * h
        )?;
        writeln!(w, r#"<Piece Extent="{extent}">"#)?;
        writeln!(w, "<PointData>")?;
        let mut offset = 0usize;
        for f in fields {
            writeln!(
                w,
                r#"<DataArray type="Float64" Name="{}" NumberOfComponents="{}" format="appended" offset="{offset}"/>"#,
                f.name, f.components
            )?;
            offset += 8 + 8 * f.data.len();
        }
        writeln!(w, "</PointData>\n</Piece>\n</ImageData>")?;
        write!(w, r#"<AppendedData encoding="raw">"#)?;
        write!(w, "\n_")?;
        for f in fields {
            w.write_all(&((8 * f.data.len()) as u64).to_le_bytes())?;
            for v in f.data {
                w.write_all(&v.to_le_bytes())?;
            }
        }
        writeln!(w, "\n</AppendedData>\n</VTKFile>")
    })
}

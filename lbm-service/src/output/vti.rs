//! VTK XML image data (`.vti`), point data on the lattice nodes, little-endian f64 in
//! zlib-compressed appended blocks with UInt64 headers (VTK file format 1.0, which ParaView
//! and VTK ≥ 6 read; [`super::zlib`]). Node `(i, j)` sits at `((i + ½) h, (j + ½) h)` in SI.
//!
//! Written here rather than with a crate: the format is a fixed header and arrays, and the
//! maintained VTK crates are XML object models that would copy every field once more.

use std::io::Write;
use std::path::Path;

use super::atomic::{self, WriteError};
use super::zlib::{self, Appended, Array};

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
    write_at_level(path, nx, ny, h, fields, zlib::LEVEL)
}

/// [`write`] at zlib `level` (0–9).
pub fn write_at_level(
    path: &Path,
    nx: usize,
    ny: usize,
    h: f64,
    fields: &[Field],
    level: u32,
) -> Result<(), WriteError> {
    let arrays: Vec<Array> = fields.iter().map(|f| Array::F64(f.data)).collect();
    let data = Appended::compress(&arrays, level);
    atomic::write(path, |w| {
        let extent = format!("0 {} 0 {} 0 0", nx - 1, ny - 1);
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64" compressor="{}">"#,
            zlib::COMPRESSOR
        )?;
        writeln!(
            w,
            r#"<ImageData WholeExtent="{extent}" Origin="{o:e} {o:e} 0" Spacing="{h:e} {h:e} {h:e}">"#,
            o = 0.5 * h
        )?;
        writeln!(w, r#"<Piece Extent="{extent}">"#)?;
        writeln!(w, "<PointData>")?;
        for (f, offset) in fields.iter().zip(data.offsets()) {
            writeln!(
                w,
                r#"<DataArray type="Float64" Name="{}" NumberOfComponents="{}" format="appended" offset="{offset}"/>"#,
                f.name, f.components
            )?;
        }
        writeln!(w, "</PointData>\n</Piece>\n</ImageData>")?;
        data.write_to(w)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::zlib::VtkFile;

    #[test]
    fn fields_read_back_bit_for_bit_with_their_extent() {
        let (nx, ny) = (37, 11);
        let rho: Vec<f64> = (0..nx * ny)
            .map(|k| 1000.0 + 1e-3 * (k as f64).sin())
            .collect();
        let u: Vec<f64> = (0..3 * nx * ny).map(|k| 1e-4 * (k as f64).cos()).collect();
        let path = std::env::temp_dir().join(format!("chimney-vti-{}.vti", std::process::id()));
        let fields = [
            Field {
                name: "density",
                components: 1,
                data: &rho,
            },
            Field {
                name: "velocity",
                components: 3,
                data: &u,
            },
        ];
        write(&path, nx, ny, 1.6e-4, &fields).expect("writes");
        let f = VtkFile::read(&path).expect("reads");
        assert!(f.is_compressed());
        assert!(f.header.contains(r#"WholeExtent="0 36 0 10 0 0""#));
        let names: Vec<_> = f.arrays().into_iter().map(|a| (a.0, a.2)).collect();
        assert_eq!(names, [("density".into(), 1), ("velocity".into(), 3)]);
        for field in &fields {
            let back = f.f64s(field.name).expect("field");
            assert_eq!(
                back.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                field.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
        }
        let _ = std::fs::remove_file(&path);
    }
}

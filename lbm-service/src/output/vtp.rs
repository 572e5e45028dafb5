//! VTK XML poly data (`.vtp`) of disks as vertices with point data (radius, velocity,
//! force), raw little-endian appended arrays, as ParaView reads them (glyph by `radius`).

use std::io::Write;
use std::path::Path;

use super::atomic::{self, WriteError};

/// One disk to write (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DiskRecord {
    /// Centre (m).
    pub position: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Angular velocity (rad/s).
    pub omega: f64,
    /// Hydrodynamic force (N/m).
    pub force: [f64; 2],
}

/// Writes the disks as a `.vtp` file.
pub fn write(path: &Path, disks: &[DiskRecord]) -> Result<(), WriteError> {
    let n = disks.len();
    let xyz = |f: &dyn Fn(&DiskRecord) -> [f64; 2]| -> Vec<f64> {
        disks
            .iter()
            .flat_map(|d| {
                let v = f(d);
                [v[0], v[1], 0.0]
            })
            .collect()
    };
    let points = xyz(&|d| d.position);
    let velocity = xyz(&|d| d.velocity);
    let force = xyz(&|d| d.force);
    let radius: Vec<f64> = disks.iter().map(|d| d.radius).collect();
    let omega: Vec<f64> = disks.iter().map(|d| d.omega).collect();
    let conn: Vec<i64> = (0..n as i64).collect();
    let offs: Vec<i64> = (1..=n as i64).collect();
    atomic::write(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        )?;
        writeln!(
            w,
            r#"<PolyData><Piece NumberOfPoints="{n}" NumberOfVerts="{n}">"#
        )?;
        let mut off = 0usize;
        let mut arr = |w: &mut dyn Write,
                       ty: &str,
                       name: &str,
                       comps: usize,
                       len: usize|
         -> std::io::Result<()> {
            writeln!(
                w,
                r#"<DataArray type="{ty}" Name="{name}" NumberOfComponents="{comps}" format="appended" offset="{off}"/>"#
            )?;
            off += 8 + 8 * len;
            Ok(())
        };
        writeln!(w, r#"<PointData Scalars="radius" Vectors="velocity">"#)?;
        arr(w, "Float64", "radius", 1, n)?;
        arr(w, "Float64", "velocity", 3, 3 * n)?;
        arr(w, "Float64", "omega", 1, n)?;
        arr(w, "Float64", "force", 3, 3 * n)?;
        writeln!(w, "</PointData>\n<Points>")?;
        arr(w, "Float64", "points", 3, 3 * n)?;
        writeln!(w, "</Points>\n<Verts>")?;
        arr(w, "Int64", "connectivity", 1, n)?;
        arr(w, "Int64", "offsets", 1, n)?;
        writeln!(w, "</Verts>\n</Piece></PolyData>")?;
        write!(w, "<AppendedData encoding=\"raw\">\n_")?;
        for block in [&radius, &velocity, &omega, &force, &points] {
            w.write_all(&((8 * block.len()) as u64).to_le_bytes())?;
            for v in block.iter() {
                w.write_all(&v.to_le_bytes())?;
            }
        }
        for block in [&conn, &offs] {
            w.write_all(&((8 * block.len()) as u64).to_le_bytes())?;
            for v in block.iter() {
                w.write_all(&v.to_le_bytes())?;
            }
        }
        writeln!(w, "\n</AppendedData>\n</VTKFile>")
    })
}

//! VTK XML poly data (`.vtp`) of disks as vertices with point data (radius, velocity,
//! force), little-endian arrays appended zlib-compressed ([`super::zlib`]), as ParaView
//! reads them (glyph by `radius`).

use std::io::Write;
use std::path::Path;

use super::atomic::{self, WriteError};
use super::zlib::{self, Appended, Array};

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
    // In the order the arrays are declared below.
    let data = Appended::compress(
        &[
            Array::F64(&radius),
            Array::F64(&velocity),
            Array::F64(&omega),
            Array::F64(&force),
            Array::F64(&points),
            Array::I64(&conn),
            Array::I64(&offs),
        ],
        zlib::LEVEL,
    );
    let offsets = data.offsets();
    atomic::write(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64" compressor="{}">"#,
            zlib::COMPRESSOR
        )?;
        writeln!(
            w,
            r#"<PolyData><Piece NumberOfPoints="{n}" NumberOfVerts="{n}">"#
        )?;
        let mut next = offsets.iter();
        let mut arr = |w: &mut dyn Write, ty: &str, name: &str, comps: usize| {
            let off = next.next().copied().unwrap_or_default();
            writeln!(
                w,
                r#"<DataArray type="{ty}" Name="{name}" NumberOfComponents="{comps}" format="appended" offset="{off}"/>"#
            )
        };
        writeln!(w, r#"<PointData Scalars="radius" Vectors="velocity">"#)?;
        arr(w, "Float64", "radius", 1)?;
        arr(w, "Float64", "velocity", 3)?;
        arr(w, "Float64", "omega", 1)?;
        arr(w, "Float64", "force", 3)?;
        writeln!(w, "</PointData>\n<Points>")?;
        arr(w, "Float64", "points", 3)?;
        writeln!(w, "</Points>\n<Verts>")?;
        arr(w, "Int64", "connectivity", 1)?;
        arr(w, "Int64", "offsets", 1)?;
        writeln!(w, "</Verts>\n</Piece></PolyData>")?;
        data.write_to(w)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::zlib::VtkFile;

    #[test]
    fn disks_read_back_with_their_vertices() {
        let disks: Vec<DiskRecord> = (0..5000)
            .map(|k| DiskRecord {
                position: [1e-4 * k as f64, 0.05 + 1e-7 * k as f64],
                radius: 1e-3 * (0.8 + 0.4 * ((k * 37 % 101) as f64 / 100.0)),
                velocity: [1e-3 * (k as f64).sin(), -1e-3],
                omega: 0.1 * (k as f64).cos(),
                force: [0.0, 1e-2 * k as f64],
            })
            .collect();
        let path = std::env::temp_dir().join(format!("chimney-vtp-{}.vtp", std::process::id()));
        write(&path, &disks).expect("writes");
        let f = VtkFile::read(&path).expect("reads");
        assert!(f.is_compressed());
        let points = f.f64s("points").expect("points");
        let radius = f.f64s("radius").expect("radius");
        let omega = f.f64s("omega").expect("omega");
        for (k, d) in disks.iter().enumerate() {
            assert_eq!(
                points[3 * k..3 * k + 3],
                [d.position[0], d.position[1], 0.0]
            );
            assert_eq!((radius[k], omega[k]), (d.radius, d.omega));
        }
        assert_eq!(
            f.i64s("connectivity").expect("conn"),
            (0..5000).collect::<Vec<_>>()
        );
        assert_eq!(
            f.i64s("offsets").expect("offs"),
            (1..=5000).collect::<Vec<_>>()
        );
        let _ = std::fs::remove_file(&path);
    }
}

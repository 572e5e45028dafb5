//! VTK XML PolyData (`.vtp`, ASCII) of the particles: one vertex per disk with the point
//! data `id`, `radius`, `velocity`, `angular_velocity` and `force` (contact plus external,
//! per unit depth). ParaView opens it; show the disks with the "Point Gaussian"
//! representation scaled by `radius`, or a Glyph filter (sphere, scale by `radius`).

use std::fmt::Write as _;

use crate::model::Dem;

fn array(s: &mut String, name: &str, comps: usize, values: impl Iterator<Item = f64>) {
    let _ = writeln!(
        s,
        "        <DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
    );
    for (k, v) in values.enumerate() {
        let sep = if (k + 1) % (3 * comps.max(1)) == 0 {
            '\n'
        } else {
            ' '
        };
        let _ = write!(s, "{v:e}{sep}");
    }
    s.push_str("\n        </DataArray>\n");
}

/// The `.vtp` text of the model's current state.
pub fn to_string(dem: &Dem) -> String {
    let n = dem.len();
    let mut s = String::with_capacity(200 * n + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    s.push_str("  <PolyData>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    array(&mut s, "id", 1, (0..n).map(|k| k as f64));
    array(&mut s, "radius", 1, dem.radii().iter().copied());
    array(
        &mut s,
        "velocity",
        3,
        dem.velocities().iter().flat_map(|v| [v[0], v[1], 0.0]),
    );
    array(&mut s, "angular_velocity", 1, dem.omegas().iter().copied());
    array(
        &mut s,
        "force",
        3,
        dem.contact_forces()
            .iter()
            .zip(dem.external())
            .flat_map(|(f, e)| [f[0] + e[0], f[1] + e[1], 0.0]),
    );
    s.push_str("      </PointData>\n      <Points>\n");
    array(
        &mut s,
        "Points",
        3,
        dem.positions().iter().flat_map(|p| [p[0], p[1], 0.0]),
    );
    s.push_str("      </Points>\n      <Verts>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(s, "{k}{}", if (k + 1) % 16 == 0 { '\n' } else { ' ' });
    }
    s.push_str("\n        </DataArray>\n");
    s.push_str("        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(s, "{}{}", k + 1, if (k + 1) % 16 == 0 { '\n' } else { ' ' });
    }
    s.push_str("\n        </DataArray>\n      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    s
}

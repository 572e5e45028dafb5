//! `[fluid.initial_field]`: reads the density and velocity of every node from a `.vti` this
//! program wrote or from a CSV on the lattice (`scene::fluid::InitialField`), checked
//! against the scene's lattice, and converted to lattice units.

use std::path::{Path, PathBuf};

use scene::fluid::{FieldFormat, FluidSection, InitialField};
use scene::SceneError;

use crate::output::zlib::{ReadError, VtkFile};

/// Density and velocity of every node in lattice units, node `y·nx + x`.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeStates {
    /// ρ / ρ_f.
    pub rho: Vec<f64>,
    /// u / c.
    pub u: Vec<[f64; 2]>,
}

/// Why an initial field cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum InitialFieldError {
    /// The `.vti` could not be read or is not one this program writes.
    #[error("fluid.initial_field: {0}")]
    Vtk(#[from] ReadError),
    /// The CSV could not be read.
    #[error("fluid.initial_field: cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file's content does not fit the scene.
    #[error("fluid.initial_field: {path}: {what}; {fix}")]
    Content {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        what: String,
        /// What to do.
        fix: String,
    },
    /// A velocity beyond the Mach limit of prescribed speeds.
    #[error("{0}")]
    Velocity(#[from] SceneError),
}

/// Reads `field` (its path as the scene holds it, resolved against `base_dir`) for the
/// lattice of `fluid`.
pub fn read(
    field: &InitialField,
    fluid: &FluidSection,
    base_dir: &Path,
) -> Result<NodeStates, InitialFieldError> {
    let path = scene::Scene::resolve(base_dir, &field.path);
    let (rho, u) = match field.format() {
        Some(FieldFormat::Vti) => read_vti(&path, fluid)?,
        Some(FieldFormat::Csv) => read_csv(&path, fluid)?,
        None => {
            return Err(content(
                &path,
                "neither `.vti` nor `.csv`".into(),
                "name a `fluid_*.vti` or a CSV",
            ))
        }
    };
    let units = fluid.units();
    let nx = fluid.nodes_x;
    for (k, (&r, v)) in rho.iter().zip(&u).enumerate() {
        let (x, y) = (k % nx, k / nx);
        if fluid.obstacle_at(x, y).is_some() {
            continue;
        }
        let at = format!("node ({x}, {y})");
        if !(r.is_finite() && r > 0.0) {
            return Err(content(
                &path,
                format!("{at} has density {r}"),
                "every density must be finite and positive (kg/m³)",
            ));
        }
        fluid.validate_velocity(&format!("fluid.initial_field ({at})"), *v, &units)?;
    }
    Ok(NodeStates {
        rho: rho.iter().map(|r| r / units.rho).collect(),
        u: u.iter()
            .map(|v| v.map(|c| units.velocity_to_lattice(c)))
            .collect(),
    })
}

fn content(path: &Path, what: String, fix: &str) -> InitialFieldError {
    InitialFieldError::Content {
        path: path.to_path_buf(),
        what,
        fix: fix.into(),
    }
}

/// `(density, velocity)` per node (SI) of a `.vti` of the scene's extent and spacing.
fn read_vti(
    path: &Path,
    fluid: &FluidSection,
) -> Result<(Vec<f64>, Vec<[f64; 2]>), InitialFieldError> {
    let (nx, ny) = (fluid.nodes_x, fluid.nodes_y);
    let file = VtkFile::read(path)?;
    let attr = |key: &str| {
        file.header
            .split(&format!(" {key}=\""))
            .nth(1)
            .and_then(|s| s.split('"').next())
            .map(|s| s.split_whitespace().map(str::to_owned).collect::<Vec<_>>())
    };
    let extent = attr("WholeExtent").unwrap_or_default();
    let want = [
        "0".to_string(),
        (nx - 1).to_string(),
        "0".into(),
        (ny - 1).to_string(),
        "0".into(),
        "0".into(),
    ];
    if extent != want {
        return Err(content(
            path,
            format!(
                "its extent is {:?}, the scene's lattice {nx} × {ny} nodes",
                extent.join(" ")
            ),
            "use a field of a run on the same lattice",
        ));
    }
    let h = attr("Spacing")
        .and_then(|s| s.first().and_then(|v| v.parse::<f64>().ok()))
        .unwrap_or(f64::NAN);
    let same = (h - fluid.spacing_m).abs() <= 1e-9 * fluid.spacing_m; // false for NaN
    if !same {
        return Err(content(
            path,
            format!(
                "its spacing is {h:e} m, the scene's `fluid.spacing_m` {:e} m",
                fluid.spacing_m
            ),
            "use a field of a run with the same spacing",
        ));
    }
    let n = nx * ny;
    let array = |name: &str, components: usize| -> Result<Vec<f64>, InitialFieldError> {
        let values = file.f64s(name)?;
        if values.len() != components * n {
            return Err(content(
                path,
                format!(
                    "array `{name}` holds {} values, the lattice needs {}",
                    values.len(),
                    components * n
                ),
                "use a field this program wrote",
            ));
        }
        Ok(values)
    };
    let density = array("density", 1)?;
    let velocity = array("velocity", 3)?;
    let u = velocity.chunks_exact(3).map(|v| [v[0], v[1]]).collect();
    Ok((density, u))
}

/// `(density, velocity)` per node (SI) of a CSV with the header `i,j,ux,uy,rho` and one row
/// per node.
fn read_csv(
    path: &Path,
    fluid: &FluidSection,
) -> Result<(Vec<f64>, Vec<[f64; 2]>), InitialFieldError> {
    let (nx, ny) = (fluid.nodes_x, fluid.nodes_y);
    let text = std::fs::read_to_string(path).map_err(|source| InitialFieldError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l.trim());
    if header != Some("i,j,ux,uy,rho") {
        return Err(content(
            path,
            format!("its first line is {:?}", header.unwrap_or("")),
            "start the file with the header `i,j,ux,uy,rho`",
        ));
    }
    let n = nx * ny;
    let (mut rho, mut u) = (vec![f64::NAN; n], vec![[f64::NAN; 2]; n]);
    let mut seen = vec![false; n];
    for (k, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        let row = k + 1;
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = |what: String| {
            content(
                path,
                format!("line {row}: {what}"),
                "write rows `i,j,ux,uy,rho` (indices from 0, m/s, kg/m³)",
            )
        };
        if cells.len() != 5 {
            return Err(bad(format!("{} columns, not 5", cells.len())));
        }
        let index = |c: &str, len: usize| c.parse::<usize>().ok().filter(|&v| v < len);
        let (Some(i), Some(j)) = (index(cells[0], nx), index(cells[1], ny)) else {
            return Err(bad(format!(
                "node ({}, {}) is not on the {nx} × {ny} lattice",
                cells[0], cells[1]
            )));
        };
        let value = |c: &str| {
            c.parse::<f64>()
                .map_err(|_| bad(format!("{c:?} is not a number")))
        };
        let node = j * nx + i;
        if std::mem::replace(&mut seen[node], true) {
            return Err(bad(format!("node ({i}, {j}) appears twice")));
        }
        u[node] = [value(cells[2])?, value(cells[3])?];
        rho[node] = value(cells[4])?;
    }
    if let Some(missing) = seen.iter().position(|&s| !s) {
        return Err(content(
            path,
            format!(
                "node ({}, {}) has no row ({} of {n} nodes given)",
                missing % nx,
                missing / nx,
                seen.iter().filter(|&&s| s).count()
            ),
            "give every node of the lattice one row",
        ));
    }
    Ok((rho, u))
}

//! ParaView collections (`.pvd`): `fluid.pvd` lists the `fluid_<step>.vti` fields of a run
//! directory and `particles.pvd` its `particles_<step>.vtp`, each at its simulated time, so
//! ParaView opens the whole series as one time-dependent data set. The collection is made
//! from the files in the directory after every field written (a resumed run's earlier
//! fields stay listed) and written atomically.

use std::path::Path;

use super::atomic::{self, WriteError};

/// Rewrites `out/<stem>.pvd` from the files `out/<stem>_<step>.<ext>`, the time of each
/// being `step · dt` seconds.
pub fn write_collection(out: &Path, stem: &str, ext: &str, dt: f64) -> Result<(), WriteError> {
    let prefix = format!("{stem}_");
    let suffix = format!(".{ext}");
    let mut entries: Vec<(u64, String)> = std::fs::read_dir(out)
        .map_err(|source| WriteError {
            path: out.to_path_buf(),
            source,
        })?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter_map(|name| {
            let step = name.strip_prefix(&prefix)?.strip_suffix(&suffix)?;
            Some((step.parse().ok()?, name))
        })
        .collect();
    entries.sort();
    atomic::write(&out.join(format!("{stem}.pvd")), |w| {
        use std::io::Write;
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">"#
        )?;
        writeln!(w, "<Collection>")?;
        for (step, name) in &entries {
            let t = *step as f64 * dt;
            writeln!(w, r#"<DataSet timestep="{t:e}" part="0" file="{name}"/>"#)?;
        }
        writeln!(w, "</Collection>\n</VTKFile>")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_the_series_in_step_order_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("chimney-pvd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        for name in [
            "fluid_000000200.vti",
            "fluid_000000100.vti",
            "fluid_final.vti",
            "fluid_000000300.vti.partial",
            "particles_000000100.vtp",
        ] {
            std::fs::write(dir.join(name), "").expect("file");
        }
        write_collection(&dir, "fluid", "vti", 1e-3).expect("pvd");
        let text = std::fs::read_to_string(dir.join("fluid.pvd")).expect("read");
        let files: Vec<&str> = text
            .lines()
            .filter_map(|l| l.split("file=\"").nth(1)?.split('"').next())
            .collect();
        assert_eq!(files, ["fluid_000000100.vti", "fluid_000000200.vti"]);
        assert!(text.contains(r#"timestep="1e-1""#), "{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! The memory a scene's fluid run will need, estimated before anything is allocated, and
//! the refusal of a scene that cannot fit in the machine's available memory (rather than
//! an abort on allocation half-way into the run). The DEM adapter estimates its particles'
//! side the same way (`dem::setup`); both take the available memory from
//! [`scene::memory`].

use scene::fluid::Precision;
use scene::Scene;

pub use scene::memory::{available_bytes, human};

/// Peak resident bytes per lattice node of a run in f64: the populations, the geometry
/// and the output fields, from the peak RSS of fluid-only cavity
/// runs (docs/benchmarks.md, "Memory per lattice node"), rounded up so that the estimate errs high.
const BYTES_PER_NODE_F64: f64 = 170.0;
/// The same in f32 storage.
const BYTES_PER_NODE_F32: f64 = 130.0;
/// Bytes per lattice node a coupled run adds while it writes a checkpoint: the copy of
/// the populations as f64 in the checkpoint's order (`Fluid::stored_values`; measured in
/// docs/benchmarks.md, "Memory per lattice node").
const CHECKPOINT_BYTES_PER_NODE: f64 = 72.0;
/// Resident bytes independent of the lattice (program, threads, buffers), rounded up.
const BASE_BYTES: f64 = 16e6;
/// Bytes per line-probe point: its sample (position and state, 40 B) and its CSV row.
const BYTES_PER_PROBE_POINT: f64 = 160.0;

/// Estimated peak resident bytes of the fluid side of `scene`'s run.
pub fn estimate_bytes(scene: &Scene) -> f64 {
    let lattice = scene.fluid.as_ref().map_or(0.0, |f| {
        let per_node = match f.precision {
            Precision::F64 => BYTES_PER_NODE_F64,
            Precision::F32 => BYTES_PER_NODE_F32,
        } + if scene.coupling.is_some() {
            CHECKPOINT_BYTES_PER_NODE
        } else {
            0.0
        };
        f.nodes_x as f64 * f.nodes_y as f64 * per_node
    });
    let probes: f64 = scene
        .probe
        .iter()
        .map(|p| p.points as f64 * BYTES_PER_PROBE_POINT)
        .sum();
    BASE_BYTES + lattice + probes
}

/// Refuses `scene` when its estimated memory exceeds `available` bytes, with both figures
/// and what to change.
pub fn check_fits(scene: &Scene, available: Option<f64>) -> Result<(), String> {
    let need = estimate_bytes(scene);
    match available {
        Some(have) if need > have => Err(format!(
            "the run needs about {} of memory and this machine has {} available: reduce \
             `fluid.nodes_x` × `fluid.nodes_y` (or a probe's `points`), or set \
             `fluid.precision = \"f32\"` where the lattice dominates",
            human(need),
            human(have)
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cavity(n: usize) -> Scene {
        let text = include_str!("../../scenarios/cavity/re100.toml")
            .replace("nodes_x = 129", &format!("nodes_x = {n}"))
            .replace("nodes_y = 129", &format!("nodes_y = {n}"));
        Scene::from_toml_str(&text, std::path::Path::new("re100.toml")).expect("cavity scene")
    }

    #[test]
    fn a_lattice_beyond_the_available_memory_is_refused_with_both_figures() {
        let e = check_fits(&cavity(100_000), Some(24e9)).unwrap_err();
        assert!(e.contains("1.70 TB") && e.contains("24.0 GB"), "{e}");
        assert!(e.contains("nodes_x"), "{e}");
    }

    #[test]
    fn a_lattice_that_fits_passes() {
        assert!(check_fits(&cavity(1000), Some(24e9)).is_ok());
        // Unknown availability (no /proc/meminfo) refuses nothing.
        assert!(check_fits(&cavity(100_000), None).is_ok());
    }
}

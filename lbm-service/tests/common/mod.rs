//! Shared helpers of the validation tests: reference tables, scenes, scratch directories.
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use scene::Scene;

/// The repository root (the workspace).
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Published reference data: `shared/reference/` beside the repository, or the copy the
/// CI script puts at `$CHIMNEY_REFERENCE`.
pub fn reference_dir() -> PathBuf {
    if let Ok(d) = std::env::var("CHIMNEY_REFERENCE") {
        return PathBuf::from(d);
    }
    let local = workspace().join("reference");
    if local.is_dir() {
        return local;
    }
    workspace().join("../shared/reference")
}

/// A CSV table with `#` comment lines and a header: column name → values (as text).
pub struct Table {
    pub columns: HashMap<String, Vec<String>>,
    pub rows: usize,
}

impl Table {
    pub fn read(path: &Path) -> Table {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("reference table {} missing: {e}", path.display()));
        let mut lines = text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
        let header: Vec<String> = lines
            .next()
            .expect("header")
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut columns: HashMap<String, Vec<String>> =
            header.iter().map(|h| (h.clone(), Vec::new())).collect();
        let mut rows = 0;
        for l in lines {
            let cells: Vec<&str> = l.split(',').collect();
            for (k, h) in header.iter().enumerate() {
                columns
                    .get_mut(h)
                    .expect("column")
                    .push(cells.get(k).unwrap_or(&"").trim().to_string());
            }
            rows += 1;
        }
        Table { columns, rows }
    }

    pub fn reference(name: &str) -> Table {
        Table::read(&reference_dir().join(name))
    }

    pub fn text(&self, col: &str) -> &[String] {
        self.columns
            .get(col)
            .unwrap_or_else(|| panic!("no column {col}"))
    }

    pub fn num(&self, col: &str) -> Vec<f64> {
        self.text(col)
            .iter()
            .map(|s| s.parse().unwrap_or(f64::NAN))
            .collect()
    }
}

/// A fresh scratch directory, unique per process and call.
pub fn scratch(tag: &str) -> PathBuf {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!(
        "chimney-{tag}-{}-{nanos}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Loads a scene of `scenarios/`.
pub fn scenario(rel: &str) -> Scene {
    let p = workspace().join("scenarios").join(rel);
    Scene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// Parses a scene from text (relative paths against the workspace).
pub fn scene_from(text: &str) -> Scene {
    Scene::from_toml_str(text, &workspace().join("inline.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// Linear interpolation of `(xs, ys)` (xs increasing) at `x`.
pub fn lerp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let k = xs.partition_point(|&v| v < x).clamp(1, xs.len() - 1);
    let t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
    ys[k - 1] + t * (ys[k] - ys[k - 1])
}

/// The largest of `values` (0 for none), NaN as soon as one is NaN: `f64::max` returns the
/// other operand when one is NaN, so a maximum folded with it passes a field that blew up.
pub fn max_or_nan(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().fold(0.0, |m: f64, v| {
        if m.is_nan() || v.is_nan() {
            f64::NAN
        } else {
            m.max(v)
        }
    })
}

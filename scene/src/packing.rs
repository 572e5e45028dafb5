//! Packing files: the initial disks of a scene (`dem.packing_file`), read by both the DEM
//! adapter (to build its model) and the LBM service (to know the particle count and the
//! particle data the handshake compares, `protocol::messages::particles_hash` of
//! [`Packing::disks`]).
//!
//! A packing file is plain text: `#` header lines `# key: value` (what the packing is,
//! how it was made, and its measured bed height and solid fraction), then one line per
//! disk, `id x_m y_m radius_m`, SI, ids `0..N` in order. Numbers are written in Rust's
//! shortest round-trip form, so reading a file gives back the same bits.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A packing read from or written to a file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Packing {
    /// Header entries in file order.
    pub header: Vec<(String, String)>,
    /// `[x, y, radius]` per disk, index = id.
    pub disks: Vec<[f64; 3]>,
}

/// Why a packing file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum PackingError {
    /// The operating system refused.
    #[error("packing file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The reason.
        source: std::io::Error,
    },
    /// A line is not `id x y radius` or the ids are not `0, 1, 2, …`.
    #[error("packing file {path}, line {line}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl Packing {
    /// The value of a header key.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The file's text.
    pub fn to_text(&self) -> String {
        let mut s = String::with_capacity(64 * self.disks.len() + 512);
        s.push_str("# chimney packing v1 (id x_m y_m radius_m, SI)\n");
        for (k, v) in &self.header {
            let _ = writeln!(s, "# {k}: {v}");
        }
        for (id, d) in self.disks.iter().enumerate() {
            let _ = writeln!(s, "{id} {:e} {:e} {:e}", d[0], d[1], d[2]);
        }
        s
    }

    /// Writes the file atomically (a temporary file renamed into place), so that a
    /// partial file is never left behind as if complete.
    pub fn write(&self, path: &Path) -> Result<(), PackingError> {
        let io = |source| PackingError::Io {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(io)?;
            }
        }
        let tmp = path.with_extension("partial");
        std::fs::write(&tmp, self.to_text()).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Parses a packing file's text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, PackingError> {
        let mut p = Packing::default();
        let err = |line: usize, message: String| PackingError::Format {
            path: path.to_path_buf(),
            line,
            message,
        };
        for (k, line) in text.lines().enumerate() {
            let t = line.trim();
            if t.is_empty() {
                continue;
            }
            if let Some(h) = t.strip_prefix('#') {
                if let Some((key, value)) = h.split_once(':') {
                    let key = key.trim();
                    if !key.contains(' ') {
                        p.header.push((key.to_string(), value.trim().to_string()));
                    }
                }
                continue;
            }
            let f: Vec<&str> = t.split_whitespace().collect();
            if f.len() != 4 {
                return Err(err(
                    k + 1,
                    format!("expected `id x y radius`, found {} fields", f.len()),
                ));
            }
            let id: usize = f[0]
                .parse()
                .map_err(|_| err(k + 1, format!("id `{}` is not an integer", f[0])))?;
            if id != p.disks.len() {
                return Err(err(
                    k + 1,
                    format!("id {id} out of order: expected {}", p.disks.len()),
                ));
            }
            let mut v = [0.0; 3];
            for (slot, s) in v.iter_mut().zip(&f[1..]) {
                *slot = s
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| err(k + 1, format!("`{s}` is not a finite number")))?;
            }
            if v[2] <= 0.0 {
                return Err(err(k + 1, format!("radius {} must be positive", v[2])));
            }
            p.disks.push(v);
        }
        Ok(p)
    }

    /// Reads a packing file.
    pub fn read(path: &Path) -> Result<Self, PackingError> {
        let text = std::fs::read_to_string(path).map_err(|source| PackingError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let p = Packing {
            header: vec![("count".into(), "2".into())],
            disks: vec![[0.1, 1.0 / 3.0, 1e-3], [std::f64::consts::PI, 2e-3, 9.9e-4]],
        };
        let q = Packing::parse(&p.to_text(), Path::new("mem")).expect("parses");
        assert_eq!(p, q);
    }

    #[test]
    fn bad_lines_are_refused_with_line_number() {
        let e = Packing::parse("0 1 2 3\n2 1 2 3\n", Path::new("f")).unwrap_err();
        assert!(matches!(e, PackingError::Format { line: 2, .. }), "{e}");
    }
}

//! Whole-file writes that appear atomically: data goes to `NAME.partial`, which is renamed
//! to `NAME` only once it is completely written and flushed.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An I/O failure on a named file.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// The operating system's reason.
    #[source]
    pub source: std::io::Error,
}

fn partial(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `path` with `fill`, atomically.
pub fn write(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let tmp = partial(path);
    let err = |source| WriteError {
        path: path.to_path_buf(),
        source,
    };
    let file = File::create(&tmp).map_err(err)?;
    let mut w = BufWriter::new(file);
    fill(&mut w).and_then(|_| w.flush()).map_err(err)?;
    drop(w);
    std::fs::rename(&tmp, path).map_err(err)
}

/// A file written row by row over a run (e.g. `series.csv`): it lives as `NAME.partial`
/// until [`Appender::finish`] flushes and renames it.
#[derive(Debug)]
pub struct Appender {
    path: PathBuf,
    tmp: PathBuf,
    w: BufWriter<File>,
}

impl Appender {
    /// Creates the file and writes its first line.
    pub fn create(path: &Path, header: &str) -> Result<Self, WriteError> {
        let tmp = partial(path);
        let err = |source| WriteError {
            path: path.to_path_buf(),
            source,
        };
        let mut w = BufWriter::new(File::create(&tmp).map_err(err)?);
        writeln!(w, "{header}").map_err(err)?;
        Ok(Appender {
            path: path.to_path_buf(),
            tmp,
            w,
        })
    }

    /// Appends one line.
    pub fn line(&mut self, text: &str) -> Result<(), WriteError> {
        writeln!(self.w, "{text}").map_err(|source| WriteError {
            path: self.path.clone(),
            source,
        })
    }

    /// Hands the lines so far to the operating system, so that a killed run keeps them in
    /// `NAME.partial`.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.w.flush().map_err(|source| WriteError {
            path: self.path.clone(),
            source,
        })
    }

    /// Flushes and gives the file its final name.
    pub fn finish(mut self) -> Result<(), WriteError> {
        let err = |source| WriteError {
            path: self.path.clone(),
            source,
        };
        self.w.flush().map_err(err)?;
        std::fs::rename(&self.tmp, &self.path).map_err(err)
    }
}

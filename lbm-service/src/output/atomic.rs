//! Whole-file writes that appear atomically: data goes to `NAME.partial`, which is renamed
//! to `NAME` only once it is completely written and flushed. A file written row by row
//! ([`Appender`]) can be resumed after a restart from a checkpoint: cut back to the length
//! it had at the checkpoint, then appended to.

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
    /// Bytes written so far (buffered ones included).
    len: u64,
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
            len: header.len() as u64 + 1,
        })
    }

    /// Reopens the file of a run resumed from a checkpoint: `NAME.partial` (or `NAME`, if
    /// the run closed it when it stopped), cut back to the `len` bytes it had at the
    /// checkpoint (rows written after it are dropped), appended to from there.
    pub fn resume(path: &Path, len: u64) -> Result<Self, WriteError> {
        let tmp = partial(path);
        let err = |source| WriteError {
            path: path.to_path_buf(),
            source,
        };
        if !tmp.exists() && path.exists() {
            std::fs::rename(path, &tmp).map_err(err)?;
        }
        let file = std::fs::OpenOptions::new()
            .write(true)
            .open(&tmp)
            .map_err(err)?;
        let found = file.metadata().map_err(err)?.len();
        if found < len {
            return Err(err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "it holds {found} bytes, fewer than the {len} it had at the checkpoint: \
                     the run's outputs were cut or replaced; start the run anew"
                ),
            )));
        }
        file.set_len(len).map_err(err)?;
        let mut w = BufWriter::new(file);
        std::io::Seek::seek(&mut w, std::io::SeekFrom::Start(len)).map_err(err)?;
        Ok(Appender {
            path: path.to_path_buf(),
            tmp,
            w,
            len,
        })
    }

    /// Bytes written so far.
    pub fn len(&self) -> u64 {
        self.len
    }

    /// Whether nothing was written (never: the header is).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends one line.
    pub fn line(&mut self, text: &str) -> Result<(), WriteError> {
        self.len += text.len() as u64 + 1;
        writeln!(self.w, "{text}").map_err(|source| WriteError {
            path: self.path.clone(),
            source,
        })
    }

    /// Flushes and syncs the lines so far to disk (before a checkpoint records the
    /// file's length).
    pub fn sync(&mut self) -> Result<(), WriteError> {
        let err = |source| WriteError {
            path: self.path.clone(),
            source,
        };
        self.w.flush().map_err(err)?;
        self.w.get_ref().sync_data().map_err(err)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A resumed file drops the rows written after the checkpoint and goes on from there,
    /// whether the stopped run left it as `NAME.partial` or closed it as `NAME`.
    #[test]
    fn resumed_appender_cuts_back_to_the_checkpoint() {
        let dir = std::env::temp_dir().join(format!("chimney-append-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("series.csv");
        let mut a = Appender::create(&path, "step,x").expect("create");
        a.line("1,0.5").expect("line");
        a.sync().expect("sync");
        let at = a.len();
        a.line("2,0.7").expect("line");
        a.finish().expect("finish");
        let mut b = Appender::resume(&path, at).expect("resume");
        assert_eq!(b.len(), at);
        b.line("2,0.7").expect("line");
        b.finish().expect("finish");
        assert_eq!(
            std::fs::read_to_string(&path).expect("read"),
            "step,x\n1,0.5\n2,0.7\n"
        );
        let e = Appender::resume(&path, 1000).expect_err("too short");
        assert!(e.to_string().contains("fewer than"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

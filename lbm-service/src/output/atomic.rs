//! Whole-file writes that appear atomically: data goes to `NAME.partial`, which is renamed
//! to `NAME` only once it is completely written and flushed, and removed if the write
//! fails. A file written row by row ([`Appender`]) can be resumed after a restart from a
//! checkpoint: cut back to the length it had at the checkpoint, then appended to; one whose
//! write fails (a full disk) is closed at its last complete row. [`Reserved`] holds the
//! space of a file that must be written even once the disk is full (`summary.json`).

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long rows of an [`Appender`] wait in its buffer at most before they are handed to
/// the operating system (checked at every row and by [`Appender::flush_if_due`]): a
/// killed run keeps its rows up to about this long before its death.
pub const FLUSH_INTERVAL: Duration = Duration::from_secs(1);

/// An I/O failure on a named file.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}{}", remedy(source))]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// The operating system's reason.
    #[source]
    pub source: std::io::Error,
}

/// What to do about `e`, for the failures a user can mend: a full disk or quota
/// ([`figures::full_disk_advice`], the advice `dem-adapter` gives too), empty for others.
/// Every output writer of the run appends it to its message ([`figure_remedy`] for
/// pictures).
pub(crate) fn remedy(e: &std::io::Error) -> String {
    in_parentheses(figures::full_disk_advice(e, OUT_ELSEWHERE))
}

/// [`remedy`] for a picture that could not be written (empty for one that could not be
/// drawn).
pub(crate) fn figure_remedy(e: &figures::FigureError) -> String {
    in_parentheses(e.full_disk_advice(OUT_ELSEWHERE))
}

/// Where a run's outputs go instead, for [`figures::full_disk_advice`].
const OUT_ELSEWHERE: &str = "--out a directory";

fn in_parentheses(advice: Option<String>) -> String {
    advice.map_or(String::new(), |a| {
        format!(" ({a}; what the run wrote before is kept)")
    })
}

fn partial(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `path` with `fill`, atomically; on failure `NAME.partial` is removed and an
/// earlier `NAME` is left as it was.
pub fn write(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let tmp = partial(path);
    let result = File::create(&tmp).and_then(|file| {
        let mut w = BufWriter::new(file);
        fill(&mut w)?;
        w.flush()?;
        drop(w);
        std::fs::rename(&tmp, path)
    });
    result.map_err(|source| {
        // It may not exist (its creation failed).
        let _ = std::fs::remove_file(&tmp);
        WriteError {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// The space of a small file that is written at the end of a run, held from its start
/// (`NAME.partial` filled with zeros) so that the file can still be written once the disk
/// has filled up: [`Reserved::write`] overwrites the held bytes in place, which needs no
/// new space, cuts the file to its content and renames it to `NAME`. A run killed before
/// that leaves `NAME.partial`.
#[derive(Debug)]
pub struct Reserved {
    path: PathBuf,
    tmp: PathBuf,
    file: File,
}

impl Reserved {
    /// Holds `bytes` bytes for `path`.
    pub fn create(path: &Path, bytes: usize) -> Result<Self, WriteError> {
        let tmp = partial(path);
        let err = |source| WriteError {
            path: path.to_path_buf(),
            source,
        };
        let mut file = File::create(&tmp).map_err(err)?;
        file.write_all(&vec![0; bytes])
            .and_then(|()| file.flush())
            .map_err(|source| {
                let _ = std::fs::remove_file(&tmp);
                err(source)
            })?;
        Ok(Reserved {
            path: path.to_path_buf(),
            tmp,
            file,
        })
    }

    /// Writes `content` and gives the file its final name.
    pub fn write(mut self, content: &[u8]) -> Result<(), WriteError> {
        let file = &mut self.file;
        file.seek(SeekFrom::Start(0))
            .and_then(|_| file.write_all(content))
            .and_then(|()| file.set_len(content.len() as u64))
            .and_then(|()| std::fs::rename(&self.tmp, &self.path))
            .map_err(|source| WriteError {
                path: self.path.clone(),
                source,
            })
    }
}

/// A file written row by row over a run (e.g. `series.csv`): it lives as `NAME.partial`
/// until [`Appender::finish`] flushes and renames it. Rows are buffered, and handed to
/// the operating system once the last hand-over is [`FLUSH_INTERVAL`] ago (or on
/// [`Appender::flush`]), so that a killed run loses at most the last second of rows
/// without paying a system call per row. The buffer reaches the file in whole rows
/// (unless a row is longer than the buffer, 8 KiB).
#[derive(Debug)]
pub struct Appender {
    path: PathBuf,
    tmp: PathBuf,
    w: BufWriter<File>,
    /// Bytes written so far (buffered ones included).
    len: u64,
    /// Bytes in the file after the last hand-over that succeeded: whole rows.
    handed_over: u64,
    /// When the buffer was last handed to the operating system.
    flushed: Instant,
    /// [`FLUSH_INTERVAL`], or another for a test.
    interval: Duration,
}

impl Appender {
    /// Creates the file and writes its first line.
    pub fn create(path: &Path, header: &str) -> Result<Self, WriteError> {
        let tmp = partial(path);
        let err = |source| WriteError {
            path: path.to_path_buf(),
            source,
        };
        // Readable too: a failed write is cut back to its last row ([`Appender::finish`]).
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&tmp)
            .map_err(err)?;
        let mut w = BufWriter::new(file);
        writeln!(w, "{header}").map_err(err)?;
        Ok(Appender {
            path: path.to_path_buf(),
            tmp,
            w,
            len: header.len() as u64 + 1,
            handed_over: 0,
            flushed: Instant::now(),
            interval: FLUSH_INTERVAL,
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
            .read(true)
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
            handed_over: len,
            flushed: Instant::now(),
            interval: FLUSH_INTERVAL,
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

    /// The same appender with rows handed over every `interval` instead of
    /// [`FLUSH_INTERVAL`].
    pub fn with_flush_interval(mut self, interval: Duration) -> Self {
        self.interval = interval;
        self
    }

    /// Appends one line (and hands the buffer over if that is due). A line that does not
    /// fit into what is left of the buffer is preceded by a hand-over of the buffer, so the
    /// buffer never reaches the file with a line cut in two.
    pub fn line(&mut self, text: &str) -> Result<(), WriteError> {
        if self.w.capacity() - self.w.buffer().len() < text.len() + 1 {
            self.flush()?;
        }
        self.len += text.len() as u64 + 1;
        self.w
            .write_all(text.as_bytes())
            .and_then(|()| self.w.write_all(b"\n"))
            .map_err(|source| WriteError {
                path: self.path.clone(),
                source,
            })?;
        self.flush_if_due()
    }

    /// Hands the buffered rows to the operating system if the last hand-over is
    /// [`FLUSH_INTERVAL`] ago; a run loop calls it once per step, so that rows do not wait
    /// longer than that when rows are rare and steps slow. Costs a clock read otherwise.
    pub fn flush_if_due(&mut self) -> Result<(), WriteError> {
        if self.flushed.elapsed() >= self.interval {
            self.flush()
        } else {
            Ok(())
        }
    }

    /// Flushes and syncs the lines so far to disk (before a checkpoint records the
    /// file's length).
    pub fn sync(&mut self) -> Result<(), WriteError> {
        self.flush()?;
        self.w.get_ref().sync_data().map_err(|source| WriteError {
            path: self.path.clone(),
            source,
        })
    }

    /// Hands the lines so far to the operating system, so that a killed run keeps them in
    /// `NAME.partial`, and fails if that file is no longer there (its directory removed).
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.flushed = Instant::now();
        self.w.flush().map_err(|source| WriteError {
            path: self.path.clone(),
            source,
        })?;
        self.handed_over = self.len;
        // Writes to a removed file succeed and are lost: say so at once rather than when
        // the run ends and renames it.
        if !self.tmp.exists() {
            return Err(WriteError {
                path: self.path.clone(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "the file was removed while the run wrote it (was the output directory \
                     removed?)",
                ),
            });
        }
        Ok(())
    }

    /// Flushes and gives the file its final name. If the flush fails (a full disk), the
    /// file still gets its final name, cut back to its last complete row (the rows not
    /// handed over are lost), and the flush's error is returned.
    pub fn finish(mut self) -> Result<(), WriteError> {
        let err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| WriteError { path, source }
        };
        let flushed = self.w.flush();
        // The file without a further flush: dropping the writer would try again.
        let (mut file, _) = self.w.into_parts();
        if let Err(e) = flushed {
            // Keep what the error spares; the first error is the one to report.
            let _ = cut_to_last_row(&mut file, self.handed_over)
                .and_then(|()| std::fs::rename(&self.tmp, &self.path));
            return Err(err(&self.path)(e));
        }
        std::fs::rename(&self.tmp, &self.path).map_err(err(&self.path))
    }
}

/// Cuts `file` after its last newline, which lies at `from` bytes or beyond (a failed
/// write may have added whole rows and part of one after `from`).
fn cut_to_last_row(file: &mut File, from: u64) -> std::io::Result<()> {
    let mut tail = Vec::new();
    file.seek(SeekFrom::Start(from))?;
    file.read_to_end(&mut tail)?;
    let keep = tail.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    file.set_len(from + keep as u64)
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

    /// A file whose directory is removed mid-run fails its next flush, saying so.
    #[test]
    fn a_removed_directory_fails_the_next_flush() {
        let dir = std::env::temp_dir().join(format!("chimney-removed-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let mut a = Appender::create(&dir.join("series.csv"), "step,x").expect("create");
        a.line("1,0.5").expect("line");
        a.flush().expect("flush while the directory is there");
        std::fs::remove_dir_all(&dir).expect("remove");
        a.line("2,0.7").expect("line");
        let e = a.flush().expect_err("the file is gone");
        assert!(e.to_string().contains("output directory"), "{e}");
    }

    /// Rows stay in the buffer until the interval has passed since the last hand-over,
    /// then reach `NAME.partial` whole, without `finish` (a killed run keeps them).
    #[test]
    fn rows_reach_the_file_once_the_interval_has_passed() {
        let dir = std::env::temp_dir().join(format!("chimney-flush-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("series.csv");
        let on_disk = || std::fs::read_to_string(partial(&path)).expect("read");
        let interval = Duration::from_millis(200);
        let mut a = Appender::create(&path, "step,x")
            .expect("create")
            .with_flush_interval(interval);
        a.line("1,0.5").expect("line");
        a.flush_if_due().expect("not due");
        assert_eq!(on_disk(), "", "handed over before the interval");
        std::thread::sleep(interval);
        a.flush_if_due().expect("due");
        assert_eq!(on_disk(), "step,x\n1,0.5\n");
        a.line("2,0.7").expect("line");
        assert_eq!(on_disk(), "step,x\n1,0.5\n", "handed over per row");
        std::thread::sleep(interval);
        a.line("3,0.9").expect("line");
        assert_eq!(on_disk(), "step,x\n1,0.5\n2,0.7\n3,0.9\n");
        a.line("4,1.1").expect("line");
        a.flush().expect("flush");
        assert!(on_disk().ends_with("4,1.1\n"));
        drop(a);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A write that fails leaves no `NAME.partial` and an earlier `NAME` as it was.
    #[test]
    fn a_failed_write_leaves_no_partial_file() {
        let dir = std::env::temp_dir().join(format!("chimney-failed-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("a.vti");
        write(&path, |w| w.write_all(b"old")).expect("write");
        let e = write(&path, |w| {
            w.write_all(b"new, cut")?;
            Err(std::io::Error::from(std::io::ErrorKind::StorageFull))
        })
        .expect_err("fails");
        assert!(e.to_string().contains("free some space"), "{e}");
        assert!(!partial(&path).exists());
        let picture = crate::run::RunError::from(figures::FigureError::Write {
            path: dir.join("velocity.png"),
            source: std::io::Error::from(std::io::ErrorKind::StorageFull),
        });
        assert!(picture.to_string().contains("free some space"), "{picture}");
        assert_eq!(std::fs::read(&path).expect("read"), b"old");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A reserved file is written over its held bytes and cut to its content; a file cut
    /// back to its last row keeps the rows before a part-written one.
    #[test]
    fn reserved_files_and_cut_rows() {
        let dir = std::env::temp_dir().join(format!("chimney-reserved-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("summary.json");
        let r = Reserved::create(&path, 4096).expect("reserve");
        assert_eq!(std::fs::metadata(partial(&path)).expect("held").len(), 4096);
        r.write(b"{}").expect("write");
        assert_eq!(std::fs::read(&path).expect("read"), b"{}");
        assert!(!partial(&path).exists());

        let rows = dir.join("rows");
        std::fs::write(&rows, "h\n1\n2\n3,pa").expect("write");
        let mut f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&rows)
            .expect("open");
        cut_to_last_row(&mut f, 2).expect("cut");
        assert_eq!(std::fs::read_to_string(&rows).expect("read"), "h\n1\n2\n");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

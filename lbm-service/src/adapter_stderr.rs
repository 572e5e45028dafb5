//! The spawned DEM adapter's stderr: written into `dem_adapter.log` of the run directory,
//! which this process follows and passes through to its own stderr line by line, keeping
//! the last lines, so that the service's report of a failed adapter (on the terminal and in
//! `summary.json`) quotes what the adapter said, also where nobody watched the terminal (a
//! batch task's log, a detached run). A file rather than a pipe: the adapter's messages
//! outlive a service that is killed (they are in the log, where a pipe would break under
//! the adapter's writes), whatever program `--dem-command` names.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// The adapter's stderr in the run directory.
pub const LOG: &str = "dem_adapter.log";
/// At most this many of the last lines are kept.
const MAX_LINES: usize = 12;
/// A kept line is cut to this many bytes (a scene error can quote a long value).
const MAX_LINE_BYTES: usize = 400;
/// How often the log is read for new lines.
const POLL: Duration = Duration::from_millis(50);

/// The last lines of a log.
#[derive(Default)]
struct Kept {
    lines: VecDeque<String>,
    /// The bytes after the last newline so far.
    partial: Vec<u8>,
}

impl Kept {
    /// Takes `bytes` read from the log: passes their complete lines to `sink` and keeps
    /// them, holding a last incomplete line until its end comes.
    fn take(&mut self, bytes: &[u8], sink: &mut impl Write) {
        self.partial.extend_from_slice(bytes);
        while let Some(end) = self.partial.iter().position(|&b| b == b'\n') {
            let line: Vec<u8> = self.partial.drain(..=end).collect();
            self.push(&line[..end], sink);
        }
    }

    /// Ends the log: its last line, if it had no newline.
    fn finish(&mut self, sink: &mut impl Write) {
        if !self.partial.is_empty() {
            let line = std::mem::take(&mut self.partial);
            self.push(&line, sink);
        }
    }

    fn push(&mut self, line: &[u8], sink: &mut impl Write) {
        let text = String::from_utf8_lossy(line);
        let text = text.trim_end_matches('\r');
        let _ = writeln!(sink, "{text}");
        if text.trim().is_empty() {
            return;
        }
        if self.lines.len() == MAX_LINES {
            self.lines.pop_front();
        }
        self.lines.push_back(cut(text, MAX_LINE_BYTES));
    }
}

/// `line` cut to at most `max` bytes at a character boundary, marked where it was cut.
fn cut(line: &str, max: usize) -> String {
    if line.len() <= max {
        return line.to_string();
    }
    let mut end = max;
    while !line.is_char_boundary(end) {
        end -= 1;
    }
    format!("{} […]", &line[..end])
}

/// Follows a child's stderr log from a thread of its own, until [`StderrTail::lines`]
/// takes the last lines or the follower is dropped (a child that could not be started).
pub struct StderrTail {
    stop: Arc<AtomicBool>,
    reader: Option<JoinHandle<Vec<String>>>,
}

impl StderrTail {
    /// Opens `path` (made, with its directory, where missing) for appending and returns it
    /// for the child's stderr, with the follower that passes what the child writes there
    /// from now on through to this process's stderr. A resumed run's adapter appends to
    /// the log of the earlier ones. A write error on our own stderr (closed) is ignored:
    /// the lines are still kept.
    pub fn create(path: &Path) -> std::io::Result<(File, Self)> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let child_end = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)?;
        let mut log = File::open(path)?;
        log.seek(SeekFrom::End(0))?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopped = Arc::clone(&stop);
        let reader = std::thread::spawn(move || {
            let mut kept = Kept::default();
            let mut buf = vec![0; 8192];
            loop {
                // Read the stop flag before the log, so that the last read follows the
                // child's last write.
                let last = stopped.load(Ordering::Acquire);
                loop {
                    match log.read(&mut buf) {
                        Ok(0) | Err(_) => break,
                        Ok(n) => kept.take(&buf[..n], &mut std::io::stderr().lock()),
                    }
                }
                if last {
                    kept.finish(&mut std::io::stderr().lock());
                    return kept.lines.into();
                }
                std::thread::sleep(POLL);
            }
        });
        Ok((
            child_end,
            StderrTail {
                stop,
                reader: Some(reader),
            },
        ))
    }

    /// The last lines of the log, once the child has ended (everything it wrote is then
    /// in the log): the follower reads to the end, passes the rest through and stops.
    pub fn lines(mut self) -> Vec<String> {
        self.stop.store(true, Ordering::Release);
        self.reader
            .take()
            .and_then(|r| r.join().ok())
            .unwrap_or_default()
    }
}

impl Drop for StderrTail {
    /// Ends the follower (after its last read) where [`StderrTail::lines`] was not called.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
    }
}

/// The adapter's last lines as a clause of the service's report: `; its last lines on
/// stderr: …`, `; nothing reached its stderr log (dem_adapter.log)`, or nothing where its
/// stderr was not followed (`None`: it went to this process's own stderr).
pub fn quoted(lines: Option<&[String]>) -> String {
    let Some(lines) = lines else {
        return String::new();
    };
    if lines.is_empty() {
        format!("; nothing reached its stderr log ({LOG})")
    } else {
        let mut s = String::from("; its last lines on stderr:");
        for l in lines {
            s.push_str("\n  | ");
            s.push_str(l);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_last_lines_and_passes_each_through() {
        let mut kept = Kept::default();
        let mut sink = Vec::new();
        let text: String = (0..20).map(|i| format!("line {i}\r\n")).collect();
        // In pieces that cut lines, as reads of a growing file do; no newline at the end.
        for piece in text.as_bytes().chunks(7) {
            kept.take(piece, &mut sink);
        }
        kept.take(b"\nlast", &mut sink);
        kept.finish(&mut sink);
        let mut expected: Vec<String> = (9..20).map(|i| format!("line {i}")).collect();
        expected.push("last".into());
        assert_eq!(Vec::from(kept.lines), expected);
        let passed: String = (0..20).map(|i| format!("line {i}\n")).collect();
        assert_eq!(String::from_utf8_lossy(&sink), passed + "\nlast\n");
    }

    #[test]
    fn follows_what_a_child_writes_into_the_log() {
        let dir = std::env::temp_dir().join(format!("stderr-tail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join(LOG);
        let (file, tail) = StderrTail::create(&path).expect("log");
        let status = std::process::Command::new("sh")
            .args([
                "-c",
                "echo first >&2; sleep 0.2; printf 'second\\nthird' >&2",
            ])
            .stderr(file)
            .status()
            .expect("sh");
        assert!(status.success());
        assert_eq!(tail.lines(), ["first", "second", "third"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn cuts_a_long_line_at_a_character_boundary() {
        let long = "é".repeat(300);
        let c = cut(&long, MAX_LINE_BYTES);
        assert!(c.ends_with(" […]"), "{c}");
        assert_eq!(c.trim_end_matches(" […]").len(), MAX_LINE_BYTES);
        assert_eq!(cut("short", MAX_LINE_BYTES), "short");
    }

    #[test]
    fn quotes_every_kept_line_or_says_that_there_were_none() {
        assert_eq!(quoted(None), "");
        assert_eq!(
            quoted(Some(&[])),
            "; nothing reached its stderr log (dem_adapter.log)"
        );
        let q = quoted(Some(&["a".into(), "b".into()]));
        assert_eq!(q, "; its last lines on stderr:\n  | a\n  | b");
    }
}

//! The files of a fluidization run's analysis:
//!
//! - `space_time.csv`: the space–time diagram (paper Fig. 13b), one line per sample:
//!   `time_s` after `t = 0`, then the void fraction of ROI rows `row_0`, `row_1`, … from the
//!   bottom up (row `r` centred at `(r + ½) h` above the aperture). Written line by line
//!   and flushed after each, as `space_time.csv.partial` until the run ends, so that an
//!   interrupted or killed run keeps every sample taken.
//! - `fluidized_height.csv`: `time_s,fluidized_height_m`, one line per sample.

use std::path::{Path, PathBuf};

use crate::output::atomic::{self, Appender, WriteError};

/// Name of the space–time diagram's data file.
pub const SPACE_TIME: &str = "space_time.csv";
/// Name of the fluidized height's data file.
pub const HEIGHTS: &str = "fluidized_height.csv";

/// Appends the ROI's profiles to `space_time.csv`.
#[derive(Debug)]
pub struct SpaceTimeWriter {
    file: Appender,
    rows: usize,
}

impl SpaceTimeWriter {
    /// Creates `out/space_time.csv` (as `.partial`) for profiles of `rows` rows.
    pub fn create(out: &Path, rows: usize) -> Result<Self, WriteError> {
        let mut header = String::from("time_s");
        for r in 0..rows {
            header.push_str(&format!(",row_{r}"));
        }
        Ok(SpaceTimeWriter {
            file: Appender::create(&out.join(SPACE_TIME), &header)?,
            rows,
        })
    }

    /// The writer of a resumed run, over the reopened file ([`Appender::resume`]).
    pub fn resumed(file: Appender, rows: usize) -> Self {
        SpaceTimeWriter { file, rows }
    }

    /// Bytes written so far.
    pub fn len(&self) -> u64 {
        self.file.len()
    }

    /// Whether nothing was written (never: the header is).
    pub fn is_empty(&self) -> bool {
        self.file.is_empty()
    }

    /// Syncs the lines so far to disk.
    pub fn sync(&mut self) -> Result<(), WriteError> {
        self.file.sync()
    }

    /// Appends the profile at time `t` (s after `t = 0`) and flushes it.
    pub fn sample(&mut self, t: f64, profile: &[f64]) -> Result<(), WriteError> {
        let mut line = format!("{t:.6e}");
        for v in &profile[..self.rows.min(profile.len())] {
            line.push_str(&format!(",{v:.6}"));
        }
        self.file.line(&line)?;
        self.file.flush()
    }

    /// Closes the file under its final name.
    pub fn finish(self) -> Result<(), WriteError> {
        self.file.finish()
    }
}

/// Why a run's space–time diagram could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Neither the file nor its partial copy exists or can be read.
    #[error("cannot read {path}: {source}; is this the directory of a fluidization run?")]
    Io {
        /// The file.
        path: PathBuf,
        /// The reason.
        source: std::io::Error,
    },
    /// A line is malformed.
    #[error("{path}, line {line}: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The file holds no sample.
    #[error("{0} holds no sample: the injection had not started when the run ended")]
    Empty(PathBuf),
}

/// A space–time diagram read back from a run directory.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceTime {
    /// The file it came from (`space_time.csv`, or its `.partial` copy of an unfinished run).
    pub path: PathBuf,
    /// Sample times, s after `t = 0`.
    pub times: Vec<f64>,
    /// Void-fraction profiles, one per sample.
    pub profiles: Vec<Vec<f64>>,
}

/// Reads `dir/space_time.csv`, or `dir/space_time.csv.partial` when the run was stopped
/// before it could close the file. A last line cut short by a kill is dropped.
pub fn read_space_time(dir: &Path) -> Result<SpaceTime, ReadError> {
    let done = dir.join(SPACE_TIME);
    let partial = dir.join(format!("{SPACE_TIME}.partial"));
    let path = if done.is_file() { done } else { partial };
    let text = std::fs::read_to_string(&path).map_err(|source| ReadError::Io {
        path: path.clone(),
        source,
    })?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    let rows = header.split(',').count().saturating_sub(1);
    if !header.starts_with("time_s") || rows == 0 {
        return Err(ReadError::Malformed {
            path,
            line: 1,
            reason: format!("expected the header `time_s,row_0,…`, found `{header}`"),
        });
    }
    let complete = text.ends_with('\n');
    let all: Vec<&str> = lines.collect();
    let mut times = Vec::new();
    let mut profiles = Vec::new();
    for (k, line) in all.iter().enumerate() {
        let values: Result<Vec<f64>, _> = line.split(',').map(str::parse::<f64>).collect();
        let last = k + 1 == all.len();
        match values {
            Ok(v) if v.len() == rows + 1 => {
                times.push(v[0]);
                profiles.push(v[1..].to_vec());
            }
            _ if last && !complete => break,
            _ => {
                return Err(ReadError::Malformed {
                    path,
                    line: k + 2,
                    reason: format!("expected {} numbers", rows + 1),
                })
            }
        }
    }
    if times.is_empty() {
        return Err(ReadError::Empty(path));
    }
    Ok(SpaceTime {
        path,
        times,
        profiles,
    })
}

/// Writes `out/fluidized_height.csv`.
pub fn write_heights(out: &Path, times: &[f64], heights: &[f64]) -> Result<(), WriteError> {
    atomic::write(&out.join(HEIGHTS), |w| {
        use std::io::Write;
        writeln!(w, "time_s,fluidized_height_m")?;
        for (t, h) in times.iter().zip(heights) {
            writeln!(w, "{t:.6e},{h:.6e}")?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("chimney-record-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        dir
    }

    #[test]
    fn written_profiles_read_back_from_the_partial_file_and_the_final_one() {
        let dir = scratch("roundtrip");
        let mut w = SpaceTimeWriter::create(&dir, 3).expect("create");
        w.sample(0.0, &[0.5, 0.25, 1.0]).expect("sample");
        w.sample(0.01, &[0.75, 0.5, 1.0]).expect("sample");
        // Before finish: only the partial file, and it already holds both samples.
        let st = read_space_time(&dir).expect("partial");
        assert!(st.path.ends_with("space_time.csv.partial"));
        assert_eq!(st.times, vec![0.0, 0.01]);
        assert_eq!(st.profiles[1], vec![0.75, 0.5, 1.0]);
        w.finish().expect("finish");
        let st = read_space_time(&dir).expect("final");
        assert!(st.path.ends_with("space_time.csv"));
        assert_eq!(st.profiles.len(), 2);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_line_cut_by_a_kill_is_dropped_and_a_bad_line_is_named() {
        let dir = scratch("cut");
        let p = dir.join("space_time.csv.partial");
        std::fs::write(&p, "time_s,row_0,row_1\n0,0.5,1\n1e-2,0.6,1\n2e-2,0.").expect("write");
        let st = read_space_time(&dir).expect("read");
        assert_eq!(st.times.len(), 2);
        std::fs::write(&p, "time_s,row_0,row_1\n0,0.5,1\nx,0.6,1\n2e-2,0.7,1\n").expect("write");
        let msg = read_space_time(&dir).expect_err("bad").to_string();
        assert!(msg.contains("line 3"), "{msg}");
        let _ = std::fs::remove_dir_all(&dir);
        let msg = read_space_time(&dir).expect_err("missing").to_string();
        assert!(msg.contains("space_time.csv"), "{msg}");
    }
}

//! Workspace-level tests that start the real `lbm-service` and `dem-adapter` processes.
//! The tests live in `tests/tests/`; this library holds what they share: the binaries,
//! unique run ids and scratch directories, and processes that are always ended.

pub mod slurm;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// The repository root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Path of a workspace binary built in the same profile as this test (`target/<profile>/`).
/// `cargo test --workspace` builds every binary before it runs any test.
pub fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>/<name>
    let dir = exe.parent().and_then(Path::parent).expect("target dir");
    let p = dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        p.is_file(),
        "{} not built; run `cargo build --release --workspace` (or `cargo test --workspace --release`)",
        p.display()
    );
    p
}

/// A name unique to this process and call: pid, nanoseconds, counter.
pub fn unique(tag: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    format!(
        "{tag}-{}-{nanos:x}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// A fresh scratch directory, removed when dropped.
pub struct Scratch(pub PathBuf);

impl Scratch {
    /// Creates `$TMPDIR/chimney-<unique>`.
    pub fn new(tag: &str) -> Self {
        let d = std::env::temp_dir().join(format!("chimney-{}", unique(tag)));
        std::fs::create_dir_all(&d).expect("scratch dir");
        Scratch(d)
    }

    /// A path inside.
    pub fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A child process that is killed and reaped when dropped, whatever the test does.
pub struct Proc(pub Option<Child>);

impl Proc {
    /// Starts `cmd` with stdout and stderr captured.
    pub fn spawn(cmd: &mut Command) -> Self {
        Proc(Some(
            cmd.stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .expect("spawn"),
        ))
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.0.as_ref().map(|c| c.id()).unwrap_or(0)
    }

    /// Waits up to `limit` for exit; `None` if it is still running.
    pub fn wait_for(&mut self, limit: Duration) -> Option<(ExitStatus, String)> {
        let t = Instant::now();
        while t.elapsed() < limit {
            let done = self.0.as_mut().and_then(|c| c.try_wait().ok().flatten());
            if done.is_some() {
                let child = self.0.take()?;
                let out: Output = child.wait_with_output().ok()?;
                let text = String::from_utf8_lossy(&out.stdout).to_string()
                    + &String::from_utf8_lossy(&out.stderr);
                return Some((out.status, text));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }

    /// Sends SIGINT (as Ctrl-C would) and checks that it was delivered.
    pub fn interrupt(&self) {
        let st = Command::new("kill")
            .args(["-INT", &self.pid().to_string()])
            .status()
            .expect("kill -INT");
        assert!(st.success(), "kill -INT {} failed", self.pid());
    }

    /// Sends SIGKILL.
    pub fn kill(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Runs `cmd` to completion within `limit` (killed otherwise); returns status and output.
pub fn run_within(cmd: &mut Command, limit: Duration) -> (ExitStatus, String) {
    let mut p = Proc::spawn(cmd);
    p.wait_for(limit)
        .unwrap_or_else(|| panic!("process did not finish within {limit:?}"))
}

/// Reads a CSV with a header into rows of cells.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// The column `name` of a CSV as numbers.
pub fn column(path: &Path, name: &str) -> Vec<f64> {
    let (h, rows) = read_csv(path);
    let k = h
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {}", path.display()));
    rows.iter()
        .map(|r| r[k].parse().unwrap_or(f64::NAN))
        .collect()
}

/// Writes a packing file (`id x y radius`, SI) of the given disks.
pub fn write_packing(path: &Path, disks: &[[f64; 3]]) {
    let mut s = format!(
        "# chimney packing v1 (id x_m y_m radius_m, SI)\n# count: {}\n",
        disks.len()
    );
    for (k, d) in disks.iter().enumerate() {
        s.push_str(&format!("{k} {} {} {}\n", d[0], d[1], d[2]));
    }
    std::fs::write(path, s).expect("packing");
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

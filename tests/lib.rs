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

/// Whether processes can run here in a private user and mount namespace (`unshare -rm`),
/// where a test mounts file systems of its own (tmpfs on `/dev/shm` to see a run's
/// shared-memory files alone, a small one to fill up). Where they cannot (unprivileged
/// user namespaces disabled, no `unshare`), prints that `test` is skipped and why, and
/// returns false.
pub fn private_mounts_or_skip(test: &str) -> bool {
    let probe = Command::new("unshare").args(["-rm", "true"]).output();
    let why = match probe {
        Ok(o) if o.status.success() => return true,
        Ok(o) => format!(
            "`unshare -rm true` failed ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => format!("cannot run `unshare`: {e}"),
    };
    println!(
        "SKIPPED {test}: it needs unprivileged user namespaces with private mounts, and {why}"
    );
    false
}

/// The start of a shell script run by `unshare -rm sh -c`: fresh tmpfs mounts on
/// `/dev/shm` and `/tmp/iceoryx2`, so that every shared-memory file there belongs to the
/// script's run and no other run of the machine is seen or touched (exit 90 or 91 where a
/// mount fails).
#[macro_export]
macro_rules! private_shm {
    () => {
        r#"
set -u
mount -t tmpfs tmpfs /dev/shm || exit 90
mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /tmp/iceoryx2 || exit 91
"#
    };
}

/// Sends `sig` (e.g. `-KILL`) to `pid`, and checks that it was delivered.
pub fn signal(pid: u32, sig: &str) {
    let st = Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .expect("run kill");
    assert!(st.success(), "kill {sig} {pid} failed");
}

/// Pids of the processes whose command line holds the arguments `needle` and `word` (a
/// test's run id is unique, so these are that test's processes: `word` is `run` for the
/// service, `serve` for the adapter).
pub fn pids_with(needle: &str, word: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|b| *b == 0)
            .map(|a| String::from_utf8_lossy(a).to_string())
            .collect();
        if args.iter().any(|a| a == needle) && args.iter().any(|a| a == word) {
            out.push(pid);
        }
    }
    out
}

/// SIGKILLs, on drop, every service (`run`) and adapter (`serve`) process left whose command
/// line holds the run id: a test that ends however it ends leaves none of its run.
pub struct EndRun(pub String);

impl Drop for EndRun {
    fn drop(&mut self) {
        for word in ["run", "serve"] {
            for pid in pids_with(&self.0, word) {
                let _ = Command::new("kill")
                    .args(["-KILL", &pid.to_string()])
                    .status();
            }
        }
    }
}

/// iceoryx2's one machine-wide file, `iox2_<hash>_node.<…>.global_mgmt` (16 bytes, the
/// counter the node ids are drawn from): every iceoryx2 process shares it, none removes
/// it, and a run that ends normally leaves it too. It holds nothing of a run.
pub fn is_machine_wide(file: &str) -> bool {
    file.ends_with(".global_mgmt")
}

/// The files of `path`'s listing that belong to a run.
pub fn run_files(path: &Path) -> Vec<String> {
    lines(path)
        .into_iter()
        .filter(|f| !is_machine_wide(f))
        .collect()
}

/// The lines of the file at `path`.
pub fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(str::to_string)
        .collect()
}

/// Waits up to `limit` for `path` to exist.
pub fn wait_for_file(path: &Path, limit: Duration) -> bool {
    let t = Instant::now();
    while !path.exists() {
        if t.elapsed() > limit {
            return false;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    true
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

/// Writes the small coupled scene the process tests run when they need an exchange going
/// on, not its physics: `DIR/NAME.toml` and its packing `DIR/NAME.txt`, one free disk of
/// radius 4 mm at the centre of a periodic box of `nodes` × `nodes` nodes of 1 mm (c =
/// 1 m/s, ν = 1e-4 m²/s: τ = 0.8) driven by a body force of 1 N/m³, a soft contact law,
/// `steps` coupling steps. `output` is the body of its `[output]` table, the last one (so
/// tables after it, e.g. `[coupling]`, may follow). Returns the scene's path.
pub fn coupled_box(dir: &Path, name: &str, nodes: u32, steps: u64, output: &str) -> PathBuf {
    let side = f64::from(nodes) * 1e-3;
    write_packing(
        &dir.join(format!("{name}.txt")),
        &[[side / 2.0, side / 2.0, 0.004]],
    );
    let path = dir.join(format!("{name}.toml"));
    let text = format!(
        r#"title = "{name}"
[run]
steps = {steps}
[fluid]
nodes_x = {nodes}
nodes_y = {nodes}
spacing_m = 1e-3
lattice_speed_m_s = 1.0
density_kg_m3 = 1000.0
viscosity_m2_s = 1e-4
body_force_n_m3 = [1.0, 0.0]
[fluid.boundaries]
left = {{ kind = "periodic" }}
right = {{ kind = "periodic" }}
bottom = {{ kind = "periodic" }}
top = {{ kind = "periodic" }}
[dem]
density_kg_m3 = 2000.0
gravity_m_s2 = [0.0, 0.0]
substeps = 4
packing_file = "{name}.txt"
[dem.contact]
normal_stiffness_n_m2 = 1.0e5
restitution = 0.5
friction = 0.3
[dem.container]
width_m = {side}
height_m = {side}
[output]
{output}
"#
    );
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path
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

/// `summary.json` of the run directory `out`; `log` (what the run said) is shown if it is
/// missing or does not parse.
pub fn read_summary(out: &Path, log: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("summary.json"))
        .unwrap_or_else(|e| panic!("summary.json: {e}: {log}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("summary.json: {e}: {text}"))
}

/// Every file and directory under `dir` whose name ends in `.partial`, recursively (a
/// checkpoint's partial directory as well as a file's temporary).
pub fn partials(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.to_string_lossy().ends_with(".partial") {
            out.push(p.clone());
        }
        if p.is_dir() {
            out.extend(partials(&p));
        }
    }
    out
}

/// Whether `path` is a whole file of its kind: VTK closed by its end tag, PNG by IEND,
/// anything else not empty.
pub fn complete(path: &Path) -> bool {
    let Ok(bytes) = std::fs::read(path) else {
        return false;
    };
    match path.extension().and_then(|e| e.to_str()) {
        Some("vti" | "vtp") => bytes.ends_with(b"</VTKFile>\n"),
        // The IEND chunk (its length, type and CRC) closes every PNG.
        Some("png") => bytes.len() > 12 && &bytes[bytes.len() - 8..bytes.len() - 4] == b"IEND",
        _ => !bytes.is_empty(),
    }
}

/// The outputs an interrupted coupled run with pictures writes at its end, besides
/// `summary.json`.
pub const INTERRUPT_FINALS: [&str; 6] = [
    "series.csv",
    "fluid_final.vti",
    "particles_final.vtp",
    "particles_final.csv",
    "velocity.png",
    "force_network.png",
];

/// What a coupled run interrupted by SIGINT/SIGTERM keeps (README, "Exit status"): its
/// `summary` says `interrupted` without an error, [`INTERRUPT_FINALS`] are whole in
/// `finals` (the run directory, or a copy of its finals), and the run directory `out` holds
/// the checkpoint of the step it stopped at, both halves and the manifest. `log` is shown
/// when a check fails.
pub fn assert_kept_after_interrupt(
    summary: &serde_json::Value,
    finals: &Path,
    out: &Path,
    log: &str,
) {
    assert_eq!(summary["status"], "interrupted", "{summary}\n{log}");
    assert!(summary["error"].is_null(), "{summary}");
    for name in INTERRUPT_FINALS {
        assert!(
            complete(&finals.join(name)),
            "{name} missing or cut off: {log}"
        );
    }
    let steps = summary["steps"].as_u64().expect("steps");
    let checkpoint = summary["last_checkpoint"]
        .as_str()
        .unwrap_or_else(|| panic!("no checkpoint at the interrupt: {summary}"));
    assert_eq!(checkpoint, format!("checkpoints/step_{steps}"), "{summary}");
    for name in ["fluid.bin", "dem.bin", "manifest.json"] {
        assert!(
            out.join(checkpoint).join(name).is_file(),
            "{checkpoint} lacks {name}"
        );
    }
}

/// Whether process `pid` has installed a handler for SIGINT (`SigCgt` in
/// `/proc/PID/status`): from then on SIGINT cannot kill it before it decides what to do,
/// so that a test signalling a program that has just started tests the program, not the
/// moment before its `main` runs.
pub fn catches_sigint(pid: u32) -> bool {
    let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status")) else {
        return false;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("SigCgt:"))
        .and_then(|mask| u64::from_str_radix(mask.trim(), 16).ok())
        // Signal n is bit n − 1; SIGINT is 2.
        .is_some_and(|mask| mask & (1 << 1) != 0)
}

/// Writes an executable shell script (a stand-in for a program, e.g. a DEM adapter that
/// fails in a given way) at `path`.
pub fn write_script(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let made_executable = Command::new("chmod").arg("+x").arg(path).status();
    assert!(
        made_executable.is_ok_and(|s| s.success()),
        "chmod +x {}",
        path.display()
    );
}

//! A second-language peer: the Python DEM adapter `adapters/python/fixed_dem.py`, written
//! from `docs/protocol.md` alone with the iceoryx2 Python bindings, against the real
//! `lbm-service`. Its run of a fixed disk in a channel gives outputs byte-identical to the
//! run with `dem-adapter`; a wrong particle count, a wrong scene and a killed Python peer
//! are reported by the service as for the Rust adapter (the peer named by the backend it
//! announced), a Python peer given SIGINT ends the run as an interrupt, and none leaves a
//! service or node of the run behind.
//!
//! Needs the bindings pinned in `adapters/python/requirements.txt`, in
//! `adapters/python/.venv` (what `.ci/run` installs, and these tests on first use when it
//! is missing) or in the Python named by `CHIMNEY_PYTHON`; without them every test here
//! fails, saying how to install them.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{binary, unique, workspace, write_packing, Proc, Scratch};
use protocol::transport::ipc::{leftover_nodes, leftover_services};
use protocol::transport::RunId;

/// The iceoryx2 version of the Rust side (Cargo.lock), which the bindings must match.
const ICEORYX2_VERSION: &str = "0.10.0";

const INSTALL: &str = "python3 -m venv adapters/python/.venv && \
     adapters/python/.venv/bin/pip install -r adapters/python/requirements.txt";

/// The version of the iceoryx2 bindings that `py` imports, or why it has none.
fn bindings_of(py: &Path) -> String {
    let probe = Command::new(py)
        .args([
            "-c",
            "import importlib.metadata as m, iceoryx2; print(m.version('iceoryx2'))",
        ])
        .output();
    match &probe {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).trim().to_string(),
        Ok(out) => format!(
            "no usable bindings: {}",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
                .trim()
        ),
        Err(e) => format!("cannot run {}: {e}", py.display()),
    }
}

/// Creates `adapters/python/.venv` with the pinned bindings (what `.ci/run` does), so that
/// the README's test command works on a fresh machine; the failure's output otherwise.
fn install_venv() -> Result<(), String> {
    let ws = workspace();
    let venv = ws.join("adapters/python/.venv");
    let run = |c: &mut Command| -> Result<(), String> {
        let out = c.output().map_err(|e| format!("cannot run {c:?}: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(String::from_utf8_lossy(&out.stderr).trim().to_string())
        }
    };
    run(Command::new("python3").arg("-m").arg("venv").arg(&venv))?;
    run(Command::new(venv.join("bin/pip"))
        .args(["install", "--quiet", "--disable-pip-version-check", "-r"])
        .arg(ws.join("adapters/python/requirements.txt")))
}

/// The Python that has the pinned bindings: `CHIMNEY_PYTHON`, or the repository's venv,
/// installed on first use; panics with the install command if neither works. Found once
/// per test process (the tests run in parallel).
fn python() -> PathBuf {
    static PYTHON: std::sync::OnceLock<Result<PathBuf, String>> = std::sync::OnceLock::new();
    let found = PYTHON.get_or_init(|| {
        let (py, may_install) = match std::env::var_os("CHIMNEY_PYTHON") {
            Some(p) => (PathBuf::from(p), false),
            None => (workspace().join("adapters/python/.venv/bin/python"), true),
        };
        let mut found = bindings_of(&py);
        let mut install = String::new();
        if found != ICEORYX2_VERSION && may_install {
            if let Err(e) = install_venv() {
                install = format!("; installing them failed: {e}");
            }
            found = bindings_of(&py);
        }
        if found == ICEORYX2_VERSION {
            Ok(py)
        } else {
            Err(format!(
                "the Python interoperability test needs the iceoryx2 Python bindings \
                 {ICEORYX2_VERSION} in {} (found: {found}{install}); install them from the \
                 repository root with `{INSTALL}` (.ci/run does), or set CHIMNEY_PYTHON to a \
                 Python that has them",
                py.display()
            ))
        }
    });
    match found {
        Ok(py) => py.clone(),
        Err(e) => panic!("{e}"),
    }
}

fn python_adapter(scene: &Path, run_id: &str) -> Command {
    let mut c = Command::new(python());
    c.arg(workspace().join("adapters/python/fixed_dem.py"))
        .arg("serve")
        .arg(scene)
        .args(["--run-id", run_id]);
    c
}

fn rust_adapter(scene: &Path, run_id: &str) -> Command {
    let mut c = Command::new(binary("dem-adapter"));
    c.arg("serve").arg(scene).args(["--run-id", run_id]);
    c
}

fn service(scene: &Path, out: &Path, run_id: &str) -> Command {
    let mut c = Command::new(binary("lbm-service"));
    c.arg("run")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(["--dem", "connect", "--run-id", run_id]);
    c
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Peer {
    Rust,
    Python,
}

fn adapter(peer: Peer, scene: &Path, run_id: &str) -> Command {
    match peer {
        Peer::Rust => rust_adapter(scene, run_id),
        Peer::Python => python_adapter(scene, run_id),
    }
}

/// The channel of `scenarios/channel/fixed_disk.toml` with `disks` fixed disks and `steps`
/// steps.
fn channel(dir: &Scratch, name: &str, steps: u64, disks: &[[f64; 3]]) -> PathBuf {
    write_packing(&dir.join(&format!("{name}.txt")), disks);
    let fixed: Vec<String> = (0..disks.len()).map(|k| k.to_string()).collect();
    let text = format!(
        r#"title = "fixed disk in a force-driven channel"
[run]
steps = {steps}
[fluid]
nodes_x = 80
nodes_y = 41
spacing_m = 1e-3
lattice_speed_m_s = 1.0
density_kg_m3 = 1000.0
viscosity_m2_s = 1e-4
body_force_n_m3 = [2.0, 0.0]
[fluid.boundaries]
left = {{ kind = "periodic" }}
right = {{ kind = "periodic" }}
bottom = {{ kind = "wall" }}
top = {{ kind = "wall" }}
[dem]
density_kg_m3 = 2500.0
gravity_m_s2 = [0.0, 0.0]
packing_file = "{name}.txt"
[dem.contact]
normal_stiffness_n_m2 = 1.0e5
restitution = 0.5
friction = 0.3
[dem.container]
width_m = 0.08
height_m = 0.041
[coupling]
hydraulic_radius_factor = 1.0
fixed_particles = [{}]
[output]
series_every_steps = 50
vtk_every_steps = 250
"#,
        fixed.join(", ")
    );
    let path = dir.join(&format!("{name}.toml"));
    std::fs::write(&path, text).expect("scene");
    path
}

const DISK: [f64; 3] = [0.04, 0.0205, 0.006];

fn assert_nothing_left(id: &str, when: &str) {
    let id = RunId::new(id).expect("run id");
    let left = leftover_services(&id).expect("list services");
    assert!(left.is_empty(), "stale services {when}: {left:?}");
    let nodes = leftover_nodes(&id).expect("list nodes");
    assert!(nodes.is_empty(), "stale nodes {when}: {nodes:?}");
}

/// Runs the service with `peer` on `scene` to the end; returns the run directory.
fn run_pair(peer: Peer, scene: &Path, out: &Path) -> Duration {
    let id = unique("interop");
    let start = Instant::now();
    let mut svc = Proc::spawn(&mut service(scene, out, &id));
    let mut dem = Proc::spawn(&mut adapter(peer, scene, &id));
    let (st, text) = svc
        .wait_for(Duration::from_secs(120))
        .unwrap_or_else(|| panic!("service with the {peer:?} adapter did not finish"));
    assert!(st.success(), "service with the {peer:?} adapter: {text}");
    let (st, text) = dem
        .wait_for(Duration::from_secs(10))
        .unwrap_or_else(|| panic!("{peer:?} adapter did not exit after the run"));
    assert!(st.success(), "{peer:?} adapter: {text}");
    let took = start.elapsed();
    assert_nothing_left(&id, &format!("after the run with the {peer:?} adapter"));
    took
}

/// Every file of a run directory but `summary.json` (wall times, the backend's name).
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("run dir").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).expect("inside").display().to_string();
                if rel != "summary.json" {
                    files.push((rel, std::fs::read(&p).expect("output")));
                }
            }
        }
    }
    files.sort();
    files
}

/// `scenarios/channel/fixed_disk.toml` (4000 steps) with `dem-adapter` and with
/// `fixed_dem.py`: every output file of the service is byte-identical (`series.csv`,
/// `particles_final.csv`, `fluid_final.vti`, the fields every 1000 steps, the ParaView
/// collections, `velocity.png`), and both summaries say completed.
#[test]
fn python_adapter_gives_outputs_byte_identical_to_dem_adapter() {
    let _ = python();
    let dir = Scratch::new("interop");
    let scene = workspace().join("scenarios/channel/fixed_disk.toml");
    let t_rust = run_pair(Peer::Rust, &scene, &dir.join("rust"));
    let t_py = run_pair(Peer::Python, &scene, &dir.join("python"));
    println!("fixed_disk.toml: with dem-adapter {t_rust:?}, with fixed_dem.py {t_py:?}");
    let (rust, py) = (outputs(&dir.join("rust")), outputs(&dir.join("python")));
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&rust), names(&py), "different output files");
    for name in ["series.csv", "particles_final.csv", "fluid_final.vti"] {
        assert!(names(&rust).iter().any(|n| n == name), "no {name}");
    }
    for ((name, a), (_, b)) in rust.iter().zip(&py) {
        assert!(
            a == b,
            "{name} differs between dem-adapter and fixed_dem.py"
        );
    }
    for (peer, backend) in [("rust", "cell_list"), ("python", "fixed_dem.py")] {
        let summary =
            std::fs::read_to_string(dir.join(peer).join("summary.json")).expect("summary");
        assert!(summary.contains("\"status\": \"completed\""), "{summary}");
        assert!(
            summary.contains(&format!("\"dem_backend\": \"{backend}\"")),
            "{summary}"
        );
    }
}

/// The service's message about a refused adapter, and the adapter's output.
fn refusal(
    peer: Peer,
    service_scene: &Path,
    adapter_scene: &Path,
    dir: &Scratch,
) -> (String, String) {
    let id = unique("refuse");
    let out = dir.join(&format!("out-{peer:?}-{id}"));
    let mut svc = Proc::spawn(&mut service(service_scene, &out, &id));
    let mut dem = Proc::spawn(&mut adapter(peer, adapter_scene, &id));
    let (st, stext) = svc.wait_for(Duration::from_secs(30)).expect("service ends");
    assert!(
        !st.success(),
        "service accepted the {peer:?} adapter: {stext}"
    );
    let (st, dtext) = dem.wait_for(Duration::from_secs(10)).expect("adapter ends");
    assert!(!st.success(), "{peer:?} adapter: {dtext}");
    assert!(
        dtext.contains("the LBM service refused this adapter at the handshake"),
        "{peer:?} adapter: {dtext}"
    );
    assert_nothing_left(&id, &format!("after refusing the {peer:?} adapter"));
    // The line that says why, without the run-specific waiting hint.
    let why = stext
        .lines()
        .find(|l| l.contains("the DEM adapter was refused at the handshake"))
        .unwrap_or_else(|| panic!("no refusal in: {stext}"))
        .to_string();
    // Said once, on either side.
    assert_eq!(why.matches("refused").count(), 1, "{why}");
    let told = dtext
        .lines()
        .find(|l| l.contains("refused this adapter"))
        .unwrap_or_default();
    assert_eq!(
        told.matches("handshake").count(),
        1,
        "{peer:?} adapter: {dtext}"
    );
    (why, dtext)
}

/// A wrong particle count and a wrong scene are refused at the handshake, the service
/// saying exactly what it says to `dem-adapter`, the Python adapter reporting the reason.
#[test]
fn python_adapter_with_wrong_count_or_scene_is_refused_as_dem_adapter() {
    let _ = python();
    let dir = Scratch::new("interop-refuse");
    let one = channel(&dir, "one", 100, &[DISK]);
    let two = channel(&dir, "two", 100, &[DISK, [0.015, 0.0205, 0.006]]);
    let other = channel(&dir, "other", 200, &[DISK]);
    for (adapter_scene, expected) in [
        (&two, "particle count mismatch"),
        (&other, "scene mismatch"),
    ] {
        let (rust, _) = refusal(Peer::Rust, &one, adapter_scene, &dir);
        let (py, py_text) = refusal(Peer::Python, &one, adapter_scene, &dir);
        assert!(rust.contains(expected), "{rust}");
        assert_eq!(py, rust, "the service reports the Python adapter otherwise");
        assert!(py_text.contains(expected), "Python adapter: {py_text}");
    }
}

/// Kills the adapter mid-run: the service stops within 2 s, non-zero, naming the adapter
/// by its backend, and nothing of the run is left. Returns the service's message.
fn kill_adapter(peer: Peer, backend: &str) -> String {
    let dir = Scratch::new("interop-kill");
    let scene = channel(&dir, "long", 10_000_000, &[DISK]);
    let id = unique("interop-kill");
    let out = dir.join("out");
    let mut svc = Proc::spawn(&mut service(&scene, &out, &id));
    let mut dem = Proc::spawn(&mut adapter(peer, &scene, &id));
    let t = Instant::now();
    while !out.join("series.csv.partial").exists() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        svc.wait_for(Duration::ZERO).is_none(),
        "service ended early"
    );
    dem.kill();
    let killed = Instant::now();
    let (st, text) = svc.wait_for(Duration::from_secs(10)).unwrap_or_else(|| {
        panic!("service still running 10 s after the {peer:?} adapter was killed")
    });
    let took = killed.elapsed();
    println!("{peer:?} adapter killed, service stopped after {took:?}: {text}");
    assert!(took < Duration::from_secs(2), "took {took:?}");
    assert!(!st.success());
    let named = format!("the DEM adapter (backend \"{backend}\") died");
    assert!(text.contains(&named), "no {named:?} in: {text}");
    let _ = dem.wait_for(Duration::from_secs(5));
    assert_nothing_left(&id, &format!("after the {peer:?} adapter was killed"));
    text.lines()
        .find(|l| l.contains("died"))
        .unwrap_or_default()
        .replace(backend, "BACKEND")
}

#[test]
fn killed_python_adapter_is_reported_as_dem_adapter() {
    let _ = python();
    let py = kill_adapter(Peer::Python, "fixed_dem.py");
    let rust = kill_adapter(Peer::Rust, "cell_list");
    assert_eq!(
        py, rust,
        "the service reports the killed Python adapter otherwise"
    );
}

/// SIGINT to the adapter alone mid-run (protocol version 4): both exit 0, the service's
/// summary says `interrupted`, its final fields are written, and nothing of the run is
/// left. Returns how the adapter reported its end.
fn interrupt_adapter(peer: Peer) -> String {
    let dir = Scratch::new("interop-int");
    let scene = channel(&dir, "long", 10_000_000, &[DISK]);
    let id = unique("interop-int");
    let out = dir.join("out");
    let mut svc = Proc::spawn(&mut service(&scene, &out, &id));
    let mut dem = Proc::spawn(&mut adapter(peer, &scene, &id));
    let t = Instant::now();
    while !out.join("series.csv.partial").exists() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        svc.wait_for(Duration::ZERO).is_none(),
        "service ended early"
    );
    dem.interrupt();
    let (st, text) = svc.wait_for(Duration::from_secs(10)).unwrap_or_else(|| {
        panic!("service still running 10 s after SIGINT to the {peer:?} adapter")
    });
    assert!(
        st.success(),
        "service, its {peer:?} adapter interrupted: {text}"
    );
    let (st, said) = dem
        .wait_for(Duration::from_secs(5))
        .unwrap_or_else(|| panic!("{peer:?} adapter did not exit"));
    assert!(st.success(), "{peer:?} adapter, interrupted: {said}");
    let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    assert!(summary.contains("\"status\": \"interrupted\""), "{summary}");
    assert!(out.join("fluid_final.vti").is_file(), "{text}");
    assert_nothing_left(&id, &format!("after SIGINT to the {peer:?} adapter"));
    said
}

/// SIGINT to `fixed_dem.py` alone ends the run as an interrupt, as it does with
/// `dem-adapter`: its states flagged INTERRUPT, the service stops the run.
#[test]
fn interrupted_python_adapter_ends_the_run_as_dem_adapter() {
    let _ = python();
    let py = interrupt_adapter(Peer::Python);
    assert!(py.contains("interrupted (SIGINT/SIGTERM)"), "{py}");
    let rust = interrupt_adapter(Peer::Rust);
    assert!(rust.contains("interrupted (SIGINT/SIGTERM)"), "{rust}");
}

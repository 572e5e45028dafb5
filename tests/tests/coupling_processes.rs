//! Two real processes, `lbm-service` and `dem-adapter`, coupled over iceoryx2: momentum
//! balance, backend swap, faults (a kill mid-exchange or while a side opens its end),
//! handshake refusal, Ctrl-C; none may leave a service or node of its run behind. Every
//! test uses its own run id and scratch directory and ends every process it starts
//! (`Proc` kills on drop).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{
    binary, column, max_or_nan, read_csv, run_within, unique, workspace, write_packing, Proc,
    Scratch,
};
use protocol::transport::ipc::{
    leftover_nodes, leftover_services, node_entry_exists, node_name, NodeEntryState,
};
use protocol::transport::{RunId, Side};

#[allow(clippy::too_many_arguments)]
/// A coupled scene: `nodes`² periodic (or walled) box of h = 1 mm, c = 1 m/s, ν = 1e-4
/// (τ = 0.8), the given disks.
fn scene(
    dir: &Scratch,
    name: &str,
    steps: u64,
    fluid_extra: &str,
    periodic: bool,
    gravity: f64,
    disks: &[[f64; 3]],
    series_every: u64,
) -> std::path::PathBuf {
    let n = 64;
    write_packing(&dir.join(&format!("{name}.txt")), disks);
    let (side, floor) = if periodic {
        ("periodic", "periodic")
    } else {
        ("wall", "wall")
    };
    let text = format!(
        r#"
title = "{name}"
[run]
steps = {steps}
[fluid]
nodes_x = {n}
nodes_y = {n}
spacing_m = 1e-3
lattice_speed_m_s = 1.0
density_kg_m3 = 1000.0
viscosity_m2_s = 1e-4
{fluid_extra}
[fluid.boundaries]
left = {{ kind = "{side}" }}
right = {{ kind = "{side}" }}
bottom = {{ kind = "{floor}" }}
top = {{ kind = "{floor}" }}
[dem]
density_kg_m3 = 2000.0
gravity_m_s2 = [0.0, {gravity}]
substeps = 4
packing_file = "{name}.txt"
[dem.contact]
normal_stiffness_n_m2 = 1.0e5
restitution = 0.5
friction = 0.3
[dem.container]
width_m = 0.064
height_m = 0.064
[coupling]
hydraulic_radius_factor = 1.0
[output]
series_every_steps = {series_every}
png = false
"#
    );
    let path = dir.join(&format!("{name}.toml"));
    std::fs::write(&path, text).expect("scene");
    path
}

fn service(scene: &Path, out: &Path) -> Command {
    let mut c = Command::new(binary("lbm-service"));
    c.arg("run").arg(scene).arg("--out").arg(out).arg("--quiet");
    c
}

/// Closed periodic box, free disks, no gravity, fluid started at a uniform velocity at an
/// angle (the packing files carry positions only, so the disks start at rest and the
/// fluid's momentum is what the coupling must hand over): total momentum of fluid plus
/// disks is conserved step by step to round-off with no drift over 10 000 steps (bounds
/// below). The fluid's share is `ρ_f h² c Σ c_i f_i`, the
/// disks' `ρ_s π R² v`, both written by the service into `series.csv` every step.
#[test]
fn periodic_box_conserves_momentum_across_processes() {
    let dir = Scratch::new("momentum");
    let disks = [
        [0.020, 0.022, 0.004],
        [0.042, 0.030, 0.005],
        [0.030, 0.045, 0.0035],
        [0.033, 0.016, 0.003],
    ];
    let s = scene(
        &dir,
        "box",
        10_000,
        "initial_velocity_m_s = [3e-4, -2e-4]",
        true,
        0.0,
        &disks,
        1,
    );
    let out = dir.join("out");
    let (status, text) = run_within(&mut service(&s, &out), Duration::from_secs(300));
    assert!(status.success(), "{text}");
    let px = column(&out.join("series.csv"), "momentum_x_kg_m_s_per_m");
    let py = column(&out.join("series.csv"), "momentum_y_kg_m_s_per_m");
    assert_eq!(px.len(), 10_000);
    let scale = px[0].hypot(py[0]);
    let worst = max_or_nan(
        px.windows(2)
            .zip(py.windows(2))
            .flat_map(|(a, b)| [(a[1] - a[0]).abs() / scale, (b[1] - b[0]).abs() / scale]),
    );
    let drift = max_or_nan([
        (px[px.len() - 1] - px[0]).abs() / scale,
        (py[py.len() - 1] - py[0]).abs() / scale,
    ]);
    // The disks must have taken up a real share of the momentum.
    let (_, rows) = read_csv(&out.join("particles_final.csv"));
    let vmax = max_or_nan(
        rows.iter()
            .map(|r| r[3].parse::<f64>().unwrap_or(f64::NAN).abs()),
    );
    println!("per-step change {worst:.2e}, drift {drift:.2e} (relative to {scale:.3e}), disk |vx| up to {vmax:.2e} m/s");
    assert!(
        vmax > 1e-5,
        "the disks did not move: the test would prove nothing"
    );
    // Measured 2026-12-17 (commit 5a71fdb): 8.2e-14 per step, drift 2.7e-14 (docs record
    // 8.1e-14 and 1.1e-13). Bounds: 4e-13 per step, five times the measured round-off of
    // the momentum sums over 4096 nodes in another order of summation or rounding; drift
    // 1e-12, nine times the larger recorded drift. A force that is not the momentum the
    // fluid lost shows at the disks' momentum change, 1e-5 of the scale or more.
    assert!(worst < 4e-13, "per-step change {worst}");
    assert!(drift < 1e-12, "drift {drift}");
}

/// The same box with the interpolated coupling (`[coupling] method = "bouzidi"`, issue 14):
/// the disks move, so their links create mass that the Galilean-invariant exchange counts
/// at the wall velocity (docs/coupling.md), and the total momentum is conserved to that
/// level rather than to round-off; the in-process test
/// (`lbm::kernel::ibb::tests::a_closed_periodic_box_with_moving_grains_balances_momentum`) closes
/// the balance to round-off with that term. Here the bounds are the measured per-step
/// change and drift, three to ten times over, and the disks must take up the fluid's
/// momentum as they do with the partially saturated cells. 2000 steps, about 4 s.
#[test]
fn periodic_box_with_interpolated_walls_conserves_momentum_to_the_wall_mass() {
    let dir = Scratch::new("momentum-bouzidi");
    let disks = [
        [0.020, 0.022, 0.004],
        [0.042, 0.030, 0.005],
        [0.030, 0.045, 0.0035],
        [0.033, 0.016, 0.003],
    ];
    let s = scene(
        &dir,
        "box",
        2_000,
        "initial_velocity_m_s = [3e-4, -2e-4]",
        true,
        0.0,
        &disks,
        1,
    );
    let text = std::fs::read_to_string(&s).unwrap().replace(
        "hydraulic_radius_factor = 1.0",
        "hydraulic_radius_factor = 1.0\nmethod = \"bouzidi\"",
    );
    std::fs::write(&s, text).unwrap();
    let out = dir.join("out");
    let (status, text) = run_within(&mut service(&s, &out), Duration::from_secs(300));
    assert!(status.success(), "{text}");
    let px = column(&out.join("series.csv"), "momentum_x_kg_m_s_per_m");
    let py = column(&out.join("series.csv"), "momentum_y_kg_m_s_per_m");
    assert_eq!(px.len(), 2_000);
    let scale = px[0].hypot(py[0]);
    let worst = max_or_nan(
        px.windows(2)
            .zip(py.windows(2))
            .flat_map(|(a, b)| [(a[1] - a[0]).abs() / scale, (b[1] - b[0]).abs() / scale]),
    );
    let drift = max_or_nan([
        (px[px.len() - 1] - px[0]).abs() / scale,
        (py[py.len() - 1] - py[0]).abs() / scale,
    ]);
    let (_, rows) = read_csv(&out.join("particles_final.csv"));
    let vmax = max_or_nan(
        rows.iter()
            .map(|r| r[3].parse::<f64>().unwrap_or(f64::NAN).abs()),
    );
    println!(
        "bouzidi: per-step change {worst:.2e}, drift {drift:.2e} (relative to {scale:.3e}), \
         disk |vx| up to {vmax:.2e} m/s"
    );
    assert!(vmax > 1e-5, "the disks did not move");
    // Measured 2026-12-18: 3.2e-8 per step, drift 3.1e-6 over the 2000 steps. A covered
    // or refilled node whose momentum went uncounted would show at about 1/4096 of the
    // scale (one node of the box's 4096) in its step.
    assert!(worst < 3e-7, "per-step change {worst}");
    assert!(drift < 1e-5, "drift {drift}");
}

/// The mini chimney scene (`scenarios/fluidization/mini_chimney.toml`: 150 grains of
/// d = 2 mm ± 20 % resting on the floor of a 250 × 160 lattice, fluid injected through an
/// 8 mm aperture, and the production contact law of the paper's scenes: k_n = 5e7 N/m²,
/// e = 0.2, μ = 0.3, K_t = 1600 N s/m², two DEM sub-steps) run for `steps` coupling steps
/// without its fluidization control, every grain tracked every step in `tracks.csv`
/// (position, velocity, spin and hydrodynamic force, each written so that it parses back
/// to the same bits).
fn mini_chimney(dir: &Scratch, steps: u64) -> std::path::PathBuf {
    let src = workspace().join("scenarios/fluidization/mini_chimney.toml");
    let text = std::fs::read_to_string(&src).expect("mini_chimney.toml");
    let packing = workspace().join("scenarios/packings/mini.txt");
    let body = &text[..text.find("[fluidization]").expect("[fluidization] table")];
    let ids: Vec<String> = (0..150).map(|k| k.to_string()).collect();
    let body = body
        .replace("duration_s = 0.05", &format!("steps = {steps}"))
        .replace(
            "\"../packings/mini.txt\"",
            &format!("{:?}", packing.display().to_string()),
        );
    let out = format!(
        "{body}[output]\nseries_every_steps = 1\npng = false\ntrack_particles = [{}]\ntrack_every_steps = 1\n",
        ids.join(", ")
    );
    assert!(out.contains(&format!("steps = {steps}")) && !out.contains("../packings"));
    let path = dir.join("mini.toml");
    std::fs::write(&path, out).expect("scene");
    path
}

/// `lbm-service run` of `scene` in spawn mode (it starts `dem-adapter serve` itself) with
/// two worker threads and the given extra arguments; returns the output directory.
fn spawned_run(dir: &Scratch, scene: &Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let out = dir.join(name);
    let mut cmd = service(scene, &out);
    cmd.args(["--threads", "2"]).args(extra);
    // Hang guard: the run takes some seconds.
    let (status, text) = run_within(&mut cmd, Duration::from_secs(600));
    assert!(status.success(), "{name}: {text}");
    out
}

/// Every row of two `tracks.csv` equal, cell by cell, hence bit for bit (`{:e}` writes the
/// shortest text that parses back to the same f64).
fn assert_same_tracks(a: &Path, b: &Path, what: &str) {
    let (ha, ra) = read_csv(&a.join("tracks.csv"));
    let (hb, rb) = read_csv(&b.join("tracks.csv"));
    assert_eq!(ha, hb);
    assert_eq!(ra.len(), rb.len(), "{what}: row counts");
    for (k, (x, y)) in ra.iter().zip(&rb).enumerate() {
        assert_eq!(
            x,
            y,
            "{what}: tracks.csv row {} (step {}, id {})",
            k + 2,
            x[0],
            x[2]
        );
    }
}

/// The bed moved: some grain's speed in `tracks.csv` exceeds `v` m/s, all cells are numbers.
fn grains_moved(out: &Path, v: f64) -> bool {
    let (h, rows) = read_csv(&out.join("tracks.csv"));
    let (kx, ky) = (
        h.iter().position(|c| c == "vx").expect("vx"),
        h.iter().position(|c| c == "vy").expect("vy"),
    );
    let speed = max_or_nan(rows.iter().map(|r| {
        let f = |k: usize| r[k].parse::<f64>().unwrap_or(f64::NAN);
        f(kx).hypot(f(ky))
    }));
    assert!(speed.is_finite(), "a non-number in {}", out.display());
    speed > v
}

/// The README's claim, in the mode it describes (`lbm-service run --backend …` spawning
/// the adapter) and with the production contact law: `--backend rapier` and `--backend
/// cell-list` give bit-identical trajectories. Compared is every coupling step's position,
/// velocity, spin and hydrodynamic force of every grain (`tracks.csv`), 300 steps of the
/// mini chimney (grains resting on each other and on the floor, lifted by the injection).
#[test]
fn backends_give_bit_identical_coupled_trajectories() {
    let dir = Scratch::new("swap");
    let s = mini_chimney(&dir, 300);
    let rapier = spawned_run(&dir, &s, "rapier", &["--backend", "rapier"]);
    let cells = spawned_run(&dir, &s, "cell-list", &["--backend", "cell-list"]);
    assert!(
        grains_moved(&cells, 1e-4),
        "the bed did not move: the comparison would prove little"
    );
    assert_same_tracks(&rapier, &cells, "rapier against cell-list");
    let a = std::fs::read_to_string(rapier.join("particles_final.csv")).expect("states");
    let b = std::fs::read_to_string(cells.join("particles_final.csv")).expect("states");
    assert_eq!(a, b, "final states differ");
}

/// "Reproducible for a fixed thread count", for a coupled run: the same scene run twice
/// in spawn mode with `--threads 2` gives the same `tracks.csv` (every grain, every step),
/// the same `series.csv` and the same final fluid field, byte for byte.
#[test]
fn coupled_run_is_reproducible() {
    let dir = Scratch::new("repro-coupled");
    let s = mini_chimney(&dir, 200);
    let a = spawned_run(&dir, &s, "first", &[]);
    let b = spawned_run(&dir, &s, "second", &[]);
    assert!(grains_moved(&a, 1e-4), "the bed did not move");
    assert_same_tracks(&a, &b, "two identical runs");
    for f in ["series.csv", "fluid_final.vti", "particles_final.csv"] {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(x == y, "{f} differs between two identical runs");
    }
}

fn connect_pair(dir: &Scratch, steps: u64) -> (Proc, Proc, RunId, std::path::PathBuf) {
    let disks = [[0.032, 0.032, 0.004]];
    let s = scene(
        dir,
        "long",
        steps,
        "body_force_n_m3 = [1.0, 0.0]",
        true,
        0.0,
        &disks,
        1000,
    );
    let id = unique("fault");
    let out = dir.join("out");
    let mut svc = service(&s, &out);
    svc.args(["--dem", "connect", "--run-id", &id]);
    let svc = Proc::spawn(&mut svc);
    let mut dem = Command::new(binary("dem-adapter"));
    dem.arg("serve").arg(&s).args(["--run-id", &id]);
    let dem = Proc::spawn(&mut dem);
    (svc, dem, RunId::new(&id).expect("run id"), out)
}

/// Asserts that no iceoryx2 service and no node (alive, dead or a bare directory) of run
/// `id` is left.
fn assert_nothing_left(id: &RunId, when: &str) {
    let left = leftover_services(id).expect("list services");
    assert!(left.is_empty(), "stale services {when}: {left:?}");
    let nodes = leftover_nodes(id).expect("list nodes");
    assert!(nodes.is_empty(), "stale nodes {when}: {nodes:?}");
}

/// Kills one side with SIGKILL while the exchange runs and checks that the other stops,
/// non-zero, naming the dead side, and that no shared-memory service and no node of the
/// run is left (a fresh run with the same run id then works, and leaves nothing either).
/// How long the survivor took is printed (docs/validation.md records it); the 10 s limit
/// is a hang guard, well above the 1.5 s `peer_timeout_s` after which a silent peer would
/// be reported as hung instead (the message must name a death, not a hang).
fn kill_one_side(kill_service: bool) {
    let dir = Scratch::new("fault");
    let (mut svc, mut dem, id, out) = connect_pair(&dir, 10_000_000);
    // Let the handshake happen and the exchange run.
    let t = Instant::now();
    while !out.join("series.csv.partial").exists() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    let (victim, survivor, survivor_name, dead_name) = if kill_service {
        (&mut svc, &mut dem, "dem-adapter", "LBM service")
    } else {
        (&mut dem, &mut svc, "lbm-service", "DEM adapter")
    };
    victim.kill();
    let killed = Instant::now();
    let (status, text) = survivor
        .wait_for(Duration::from_secs(10))
        .unwrap_or_else(|| panic!("{survivor_name} still running 10 s after its peer was killed"));
    let took = killed.elapsed();
    println!("{survivor_name} stopped {took:?} after the kill: {text}");
    assert!(!status.success(), "{survivor_name} exited successfully");
    assert!(
        text.contains(&format!("the {dead_name}")) && text.contains("died"),
        "message does not report the {dead_name}'s death: {text}"
    );
    let _ = victim.wait_for(Duration::from_secs(5));
    assert_nothing_left(&id, "after the kill");
    // A new run straight after, same run id, works.
    let s = scene(
        &dir,
        "short",
        20,
        "",
        true,
        0.0,
        &[[0.032, 0.032, 0.004]],
        10,
    );
    let mut svc2 = service(&s, &dir.join("again"));
    svc2.args(["--dem", "connect", "--run-id", id.as_str()]);
    let mut svc2 = Proc::spawn(&mut svc2);
    let mut dem2 = Command::new(binary("dem-adapter"));
    dem2.arg("serve").arg(&s).args(["--run-id", id.as_str()]);
    let mut dem2 = Proc::spawn(&mut dem2);
    let (st, txt) = svc2
        .wait_for(Duration::from_secs(60))
        .expect("second run finishes");
    assert!(
        st.success(),
        "second run with the same run id failed: {txt}"
    );
    // Regression: the list of results named checkpoints/ that an adapter without
    // --checkpoint-dir had not let the service write.
    assert!(!dir.join("again/checkpoints").exists(), "{txt}");
    assert!(
        txt.contains("summary.json") && !txt.contains("checkpoints/"),
        "the results list names what was not written: {txt}"
    );
    let (st, txt) = dem2
        .wait_for(Duration::from_secs(10))
        .expect("second adapter finishes");
    assert!(st.success(), "{txt}");
    assert_nothing_left(&id, "after a normal run");
}

#[test]
fn killed_dem_adapter_is_reported_by_the_service() {
    kill_one_side(false);
}

#[test]
fn killed_service_is_reported_by_the_dem_adapter() {
    kill_one_side(true);
}

/// When [`kill_while_opening`] kills its victim.
#[derive(Clone, Copy, Debug)]
enum OpenStage {
    /// As soon as its node directory shows up: while iceoryx2 writes its details file.
    NodeDetails,
    /// As soon as iceoryx2 lists its node as alive: while it opens the run's services
    /// (writing a tag per service in the node's directory).
    Services,
}

/// Kills one side with SIGKILL while it opens its end, then stops the other side (which
/// had opened its end first) with SIGINT: no node and no service of the run is left, and
/// nothing of the victim's node.
///
/// Most of an open (about 0.1 s) goes into iceoryx2 writing the node's files (details,
/// monitor token, a tag per service and port, each synced to disk), and a process killed
/// while writing one leaves a file iceoryx2's own cleanup skips.
fn kill_while_opening(victim_side: Side, stage: OpenStage) {
    let dir = Scratch::new("opening");
    let s = scene(
        &dir,
        "short",
        20,
        "",
        true,
        0.0,
        &[[0.032, 0.032, 0.004]],
        10,
    );
    let id = unique("opening");
    let run = RunId::new(&id).expect("run id");
    let mut svc = service(&s, &dir.join("out"));
    svc.args(["--dem", "connect", "--run-id", &id]);
    let mut dem = Command::new(binary("dem-adapter"));
    dem.arg("serve").arg(&s).args(["--run-id", &id]);
    let (survivor_cmd, victim_cmd) = match victim_side {
        Side::Adapter => (&mut svc, &mut dem),
        Side::Service => (&mut dem, &mut svc),
    };
    let mut survivor = Proc::spawn(survivor_cmd);
    // The survivor's end (node and services) exists before the victim starts.
    let survivor_name = node_name(&run, victim_side.peer());
    let t = Instant::now();
    while !(leftover_services(&run).expect("list services").len() == 8
        && leftover_nodes(&run)
            .expect("list nodes")
            .iter()
            .any(|n| n.name == survivor_name && n.state == NodeEntryState::Alive))
    {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "{survivor_name} did not open its end"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let victim_name = node_name(&run, victim_side);
    let mut victim = Proc::spawn(victim_cmd);
    let t = Instant::now();
    // No sleep: the kill has to land while the node is being created.
    let victim_node = loop {
        let seen = leftover_nodes(&run)
            .expect("list nodes")
            .into_iter()
            .find(|n| {
                n.name == victim_name
                    && match stage {
                        OpenStage::NodeDetails => true,
                        OpenStage::Services => n.state == NodeEntryState::Alive,
                    }
            });
        if let Some(n) = seen {
            break n;
        }
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "{victim_name} did not create its node"
        );
    };
    victim.kill();
    let _ = victim.wait_for(Duration::from_secs(5));
    // The survivor either reported a dead peer already or still waits for one.
    let _ = Command::new("kill")
        .args(["-INT", &survivor.pid().to_string()])
        .status();
    let (status, text) = survivor
        .wait_for(Duration::from_secs(10))
        .unwrap_or_else(|| panic!("{survivor_name} still running 10 s after SIGINT"));
    println!("{survivor_name} after {victim_name} was killed ({stage:?}): {text}");
    // It stopped without a run, saying why: the dead peer (a failure, exit 1), or the
    // SIGINT that ended its wait for one (an interrupt before the run started, exit 0;
    // until issue 11 an error exit too, "termination requested").
    if text.contains("died") {
        assert!(!status.success(), "{survivor_name} exited 0: {text}");
    } else {
        assert!(
            status.success() && text.contains("interrupted (SIGINT/SIGTERM) before"),
            "{survivor_name} does not say why it stopped ({status}): {text}"
        );
    }
    assert_nothing_left(&run, &format!("after a kill while opening ({stage:?})"));
    assert!(
        !node_entry_exists(victim_node.id),
        "the killed {victim_name}'s node {} is still there ({stage:?})",
        victim_node.id
    );
}

#[test]
fn dem_adapter_killed_while_creating_its_node_leaves_nothing() {
    kill_while_opening(Side::Adapter, OpenStage::NodeDetails);
}

#[test]
fn dem_adapter_killed_while_opening_services_leaves_nothing() {
    kill_while_opening(Side::Adapter, OpenStage::Services);
}

#[test]
fn service_killed_while_creating_its_node_leaves_nothing() {
    kill_while_opening(Side::Service, OpenStage::NodeDetails);
}

#[test]
fn service_killed_while_opening_services_leaves_nothing() {
    kill_while_opening(Side::Service, OpenStage::Services);
}

/// An adapter that loads another scene is refused at the handshake, with the reason, and
/// both sides exit non-zero. Regression: each side said it twice ("handshake with the DEM
/// adapter failed: refused the DEM adapter: …", "handshake with the LBM service failed:
/// the LBM service refused the handshake: …").
#[test]
fn mismatched_scene_is_refused_at_the_handshake() {
    let dir = Scratch::new("refuse");
    let a = scene(&dir, "a", 100, "", true, 0.0, &[[0.032, 0.032, 0.004]], 10);
    let b = scene(&dir, "b", 200, "", true, 0.0, &[[0.032, 0.032, 0.004]], 10);
    let id = unique("refuse");
    let mut svc = service(&a, &dir.join("out"));
    svc.args(["--dem", "connect", "--run-id", &id]);
    let mut svc = Proc::spawn(&mut svc);
    let mut dem = Command::new(binary("dem-adapter"));
    dem.arg("serve").arg(&b).args(["--run-id", &id]);
    let mut dem = Proc::spawn(&mut dem);
    let (st, txt) = svc.wait_for(Duration::from_secs(30)).expect("service ends");
    assert!(!st.success());
    let error = txt.lines().find(|l| l.starts_with("error:")).unwrap_or("");
    assert!(
        error.starts_with("error: the DEM adapter was refused at the handshake: scene mismatch")
            && error.contains("both sides must load the same scene file")
            && error.matches("the DEM adapter").count() == 1,
        "{txt}"
    );
    let (st, txt) = dem.wait_for(Duration::from_secs(10)).expect("adapter ends");
    assert!(!st.success());
    let error = txt.lines().find(|l| l.contains("error:")).unwrap_or("");
    assert!(
        error.contains("the LBM service refused this adapter at the handshake: scene mismatch")
            && error.matches("handshake").count() == 1,
        "{txt}"
    );
}

/// SIGINT to the service stops both sides cleanly: the service exits, the adapter exits
/// with success, the outputs so far are complete files (`summary.json` says
/// `interrupted`), and no service or node of the run is left.
#[test]
fn ctrl_c_stops_both_and_keeps_outputs() {
    let dir = Scratch::new("sigint");
    let (mut svc, mut dem, id, out) = connect_pair(&dir, 10_000_000);
    let t = Instant::now();
    while !out.join("series.csv.partial").exists() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    svc.interrupt();
    let (st, text) = svc
        .wait_for(Duration::from_secs(5))
        .expect("service stops on SIGINT");
    assert!(st.success(), "an interrupted run exits 0: {text}");
    assert!(
        text.contains("summary.json"),
        "the results are listed: {text}"
    );
    let (dst, dtext) = dem
        .wait_for(Duration::from_secs(5))
        .expect("adapter stops after the service");
    assert!(dst.success(), "adapter: {dtext}");
    let summary =
        std::fs::read_to_string(out.join("summary.json")).unwrap_or_else(|e| panic!("{e}: {text}"));
    assert!(summary.contains("\"status\": \"interrupted\""), "{summary}");
    assert!(out.join("series.csv").is_file() && out.join("fluid_final.vti").is_file());
    assert_nothing_left(&id, "after Ctrl-C");
}

/// "The forces the DEM receives are bit-identical to the forces the fluid computed", over
/// iceoryx2 and in a real coupled run: `lbm-service run --dem connect` as a process, this
/// test as its DEM adapter (three disks held fixed in a force-driven channel, 300 steps),
/// receiving the hydrodynamic forces through `protocol::transport::ipc`. Each force must
/// equal, bit for bit, the one the service computed and sent, which it writes to
/// `tracks.csv` (row of step n + 1: the particles moved by the forces of step n).
#[test]
fn coupled_forces_arrive_bit_identical_over_iceoryx2() {
    use protocol::coupling::{AdapterSide, Incoming, Timeouts};
    use protocol::messages::{particles_hash, scene_hash, Hello, HydroForce, ParticleState};
    use protocol::transport::ipc::{IpcAdapter, IpcConfig};

    const STEPS: u64 = 300;
    let dir = Scratch::new("forces");
    let disks = [
        [0.020, 0.020, 0.005],
        [0.040, 0.012, 0.004],
        [0.058, 0.026, 0.006],
    ];
    write_packing(&dir.join("three.txt"), &disks);
    let text = format!(
        r#"
[run]
steps = {STEPS}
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
packing_file = "three.txt"
[dem.contact]
normal_stiffness_n_m2 = 5.0e7
restitution = 0.2
friction = 0.3
[dem.container]
width_m = 0.08
height_m = 0.041
[coupling]
fixed_particles = [0, 1, 2]
[output]
series_every_steps = 100
png = false
track_particles = [0, 1, 2]
track_every_steps = 1
"#
    );
    let scene = dir.join("three.toml");
    std::fs::write(&scene, &text).expect("scene");
    let id = unique("forces");
    let out = dir.join("out");
    let mut svc = service(&scene, &out);
    svc.args(["--dem", "connect", "--run-id", &id]);
    let mut svc = Proc::spawn(&mut svc);

    let run = RunId::new(&id).expect("run id");
    let end = IpcAdapter::open(&run, &IpcConfig::default()).expect("open the adapter end");
    let mut ad = AdapterSide::new(end, Timeouts::default());
    ad.announce(&Hello::new(
        "stub",
        disks.len(),
        scene_hash(text.as_bytes()),
        particles_hash(disks),
    ))
    .expect("accepted");
    let states: Vec<ParticleState> = disks
        .iter()
        .map(|d| ParticleState {
            x: d[0],
            y: d[1],
            vx: 0.0,
            vy: 0.0,
            omega: 0.0,
            radius: d[2],
            flags: ParticleState::FIXED,
        })
        .collect();
    let mut forces = vec![HydroForce::default(); disks.len()];
    let mut received: Vec<Vec<HydroForce>> = Vec::new();
    for step in 0.. {
        ad.send_states(step, step as f64 * 1e-3, &states)
            .expect("send states");
        match ad.recv_forces(&mut forces).expect("receive forces") {
            Incoming::Step(_) => received.push(forces.clone()),
            Incoming::Stopped(_) => break,
        }
    }
    drop(ad);
    let (status, log) = svc
        .wait_for(Duration::from_secs(60))
        .expect("service ends after the run");
    assert!(status.success(), "{log}");
    assert_eq!(received.len() as u64, STEPS, "{log}");

    let (h, rows) = read_csv(&out.join("tracks.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).expect(name);
    let (ks, ki, kf) = (
        col("step"),
        col("id"),
        [col("fx"), col("fy"), col("torque")],
    );
    let mut compared = 0;
    for r in &rows {
        let step: usize = r[ks].parse().expect("step");
        let i: usize = r[ki].parse().expect("id");
        if step == 0 || step > received.len() {
            continue;
        }
        let got = received[step - 1][i];
        for (k, v) in [got.fx, got.fy, got.torque].into_iter().enumerate() {
            let computed: f64 = r[kf[k]].parse().expect("force");
            assert_eq!(
                v.to_bits(),
                computed.to_bits(),
                "step {} particle {i} component {k}: received {v:e}, computed {computed:e}",
                step - 1
            );
        }
        compared += 1;
    }
    // Rows of steps 1 … STEPS: every force the adapter received.
    assert_eq!(compared, 3 * STEPS as usize, "forces compared");
    assert!(
        received[STEPS as usize - 1].iter().all(|f| f.fx > 0.0),
        "the flow drags every disk downstream"
    );
}

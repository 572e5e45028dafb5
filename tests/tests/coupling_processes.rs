//! Two real processes, `lbm-service` and `dem-adapter`, coupled over iceoryx2: momentum
//! balance, backend swap, faults (a kill mid-exchange or while a side opens its end),
//! handshake refusal, Ctrl-C; none may leave a service or node of its run behind. Every
//! test uses its own run id and scratch directory and ends every process it starts
//! (`Proc` kills on drop).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use chimney_tests::{binary, column, read_csv, run_within, unique, write_packing, Proc, Scratch};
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
/// disks is conserved step by step to round-off (relative 1e-12 per step) with no drift
/// over 10 000 steps (relative 1e-11). The fluid's share is `ρ_f h² c Σ c_i f_i`, the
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
    let worst = px
        .windows(2)
        .zip(py.windows(2))
        .map(|(a, b)| (a[1] - a[0]).abs().max((b[1] - b[0]).abs()) / scale)
        .fold(0.0, f64::max);
    let drift = (px[px.len() - 1] - px[0])
        .abs()
        .max((py[py.len() - 1] - py[0]).abs())
        / scale;
    // The disks must have taken up a real share of the momentum.
    let (_, rows) = read_csv(&out.join("particles_final.csv"));
    let vmax = rows
        .iter()
        .map(|r| r[3].parse::<f64>().unwrap_or(0.0).abs())
        .fold(0.0, f64::max);
    println!("per-step change {worst:.2e}, drift {drift:.2e} (relative to {scale:.3e}), disk |vx| up to {vmax:.2e} m/s");
    assert!(
        vmax > 1e-5,
        "the disks did not move: the test would prove nothing"
    );
    assert!(worst < 1e-12, "per-step change {worst}");
    assert!(drift < 1e-11, "drift {drift}");
}

/// A small bed settling under gravity in the fluid (contacts between disks and with the
/// floor): `--backend rapier` and `--backend cell-list` give bit-identical particle states
/// and forces after 1000 coupling steps.
#[test]
fn backends_give_bit_identical_coupled_trajectories() {
    let dir = Scratch::new("swap");
    let mut disks = Vec::new();
    for j in 0..3 {
        for i in 0..6 {
            let r = 0.0026 + 0.0003 * ((i * 7 + j * 3) % 5) as f64;
            disks.push([
                0.007 + 0.0095 * i as f64 + 0.001 * j as f64,
                0.004 + 0.0065 * j as f64,
                r,
            ]);
        }
    }
    let s = scene(&dir, "bed", 1000, "", false, -9.81, &disks, 100);
    let mut finals = Vec::new();
    for backend in ["rapier", "cell-list"] {
        let out = dir.join(backend);
        let mut cmd = service(&s, &out);
        cmd.args(["--backend", backend]);
        let (status, text) = run_within(&mut cmd, Duration::from_secs(300));
        assert!(status.success(), "{backend}: {text}");
        finals.push(std::fs::read_to_string(out.join("particles_final.csv")).expect("states"));
    }
    let (_, rows) = read_csv(&dir.join("cell-list").join("particles_final.csv"));
    let moved = rows
        .iter()
        .any(|r| r[2].parse::<f64>().unwrap_or(0.0) < 0.0035);
    assert!(
        moved,
        "the bed did not settle onto the floor: no contacts were exercised"
    );
    assert_eq!(
        finals[0], finals[1],
        "rapier and cell-list trajectories differ"
    );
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

/// Kills one side with SIGKILL while the exchange runs and checks that the other stops
/// within 2 s, non-zero, naming the dead side, and that no shared-memory service and no
/// node of the run is left (a fresh run with the same run id then works, and leaves
/// nothing either).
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
    assert!(
        took < Duration::from_secs(2),
        "{survivor_name} took {took:?}"
    );
    assert!(!status.success(), "{survivor_name} exited successfully");
    assert!(
        text.contains(dead_name),
        "message does not name the {dead_name}: {text}"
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
    let (_, text) = survivor
        .wait_for(Duration::from_secs(10))
        .unwrap_or_else(|| panic!("{survivor_name} still running 10 s after SIGINT"));
    println!("{survivor_name} after {victim_name} was killed ({stage:?}): {text}");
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
/// both sides exit non-zero.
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
    assert!(txt.contains("scene mismatch"), "{txt}");
    let (st, txt) = dem.wait_for(Duration::from_secs(10)).expect("adapter ends");
    assert!(!st.success());
    assert!(txt.contains("refused"), "{txt}");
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
    let (_, text) = svc
        .wait_for(Duration::from_secs(5))
        .expect("service stops on SIGINT");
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

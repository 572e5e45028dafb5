//! The coupled run loop over the in-process transport, against a stub DEM adapter that
//! holds one disk fixed in a force-driven channel: the handshake, the exchange, the
//! outputs, and the forces the adapter receives bit-identical to the ones the fluid
//! computes (the same run done directly on the library).

mod common;

use std::thread;

use common::{scene_from, scratch};
use lbm::coupled::{disks_of, run_coupled};
use lbm::kernel::fluid::Fluid;
use lbm::kernel::psm::ParticleMap;
use lbm::run::{RunOptions, Status};
use protocol::coupling::{AdapterSide, Incoming, ServiceSide, Timeouts};
use protocol::messages::{particles_hash, scene_hash, Hello, HydroForce, ParticleState};
use protocol::transport::in_process;

const STEPS: u64 = 600;

fn scene_text(packing: &str) -> String {
    format!(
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
packing_file = "{packing}"
[dem.contact]
normal_stiffness_n_m2 = 1.0e5
restitution = 0.5
friction = 0.3
[dem.container]
width_m = 0.08
height_m = 0.041
[coupling]
hydraulic_radius_factor = 1.0
fixed_particles = [0]
[output]
series_every_steps = 100
"#
    )
}

#[test]
fn stub_adapter_receives_the_forces_the_fluid_computed() {
    let dir = scratch("coupled");
    let packing = dir.join("one.txt");
    std::fs::write(
        &packing,
        "# chimney packing v1 (id x_m y_m radius_m, SI)\n# count: 1\n0 0.04 0.0205 0.006\n",
    )
    .expect("packing");
    let text = scene_text(&packing.display().to_string());
    let scene = scene_from(&text);
    let hash = scene_hash(text.as_bytes());
    let particles = particles_hash([[0.04, 0.0205, 0.006]]);
    let state = ParticleState {
        x: 0.04,
        y: 0.0205,
        vx: 0.0,
        vy: 0.0,
        omega: 0.0,
        radius: 0.006,
        flags: ParticleState::FIXED,
    };

    let (svc_end, dem_end) = in_process::pair();
    let adapter = thread::spawn(move || {
        let mut a = AdapterSide::new(dem_end, Timeouts::default());
        a.announce(&Hello::new("stub", 1, hash, particles))
            .expect("accepted");
        let mut received = Vec::new();
        let mut forces = [HydroForce::default()];
        for step in 0.. {
            a.send_states(step, step as f64 * 1e-3, &[state])
                .expect("send");
            match a.recv_forces(&mut forces).expect("receive") {
                Incoming::Step(_) => received.push(forces[0]),
                Incoming::Stopped(_) => break,
            }
        }
        received
    });
    let mut svc = ServiceSide::new(svc_end, Timeouts::default());
    let out = dir.join("run");
    let summary = run_coupled(
        &scene,
        hash,
        (1, particles),
        &mut svc,
        &RunOptions {
            out: out.clone(),
            progress: false,
        },
    )
    .expect("run");
    let received = adapter.join().expect("adapter thread");
    assert_eq!(summary.fluid.status, Status::Completed);
    assert_eq!(summary.fluid.steps, STEPS);
    assert_eq!(received.len() as u64, STEPS);
    for f in [
        "series.csv",
        "fluid_final.vti",
        "particles_final.vtp",
        "velocity.png",
        "summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }

    // The same run done directly on the library.
    let fl = scene.fluid.as_ref().expect("fluid");
    let units = fl.units();
    let mut fluid = Fluid::from_scene(fl);
    let mut disks = Vec::new();
    disks_of(&[state], &units, &scene.coupling_or_default(), &mut disks);
    let map = ParticleMap::new(
        &fluid.geo,
        &disks,
        lbm::kernel::coverage::SolidFraction::Exact,
    );
    let mut out_l = [[0.0; 3]];
    for (n, got) in received.iter().enumerate() {
        fluid.step_with_particles(&map, &disks, &mut out_l);
        let expect = HydroForce {
            fx: units.force_to_si(out_l[0][0]),
            fy: units.force_to_si(out_l[0][1]),
            torque: units.torque_to_si(out_l[0][2]),
        };
        assert_eq!(got.fx.to_bits(), expect.fx.to_bits(), "step {n}");
        assert_eq!(got.fy.to_bits(), expect.fy.to_bits(), "step {n}");
        assert_eq!(got.torque.to_bits(), expect.torque.to_bits(), "step {n}");
    }
    assert!(
        received[STEPS as usize - 1].fx > 0.0,
        "the flow drags the disk downstream"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The scene of the fixed disk, its hashes, and the disk's state, in `dir`.
fn fixed_disk(dir: &std::path::Path) -> (scene::Scene, u64, u64, ParticleState) {
    let packing = dir.join("one.txt");
    std::fs::write(
        &packing,
        "# chimney packing v1 (id x_m y_m radius_m, SI)\n# count: 1\n0 0.04 0.0205 0.006\n",
    )
    .expect("packing");
    let text = scene_text(&packing.display().to_string());
    let state = ParticleState {
        x: 0.04,
        y: 0.0205,
        vx: 0.0,
        vy: 0.0,
        omega: 0.0,
        radius: 0.006,
        flags: ParticleState::FIXED,
    };
    (
        scene_from(&text),
        scene_hash(text.as_bytes()),
        particles_hash([[0.04, 0.0205, 0.006]]),
        state,
    )
}

/// The service's side of a run of `scene` over `svc_end`, into `dir/run`: that directory
/// and what the run returned.
fn service_run(
    dir: &std::path::Path,
    svc_end: in_process::InProcess<protocol::transport::ServiceRole>,
    scene: &scene::Scene,
    hash: u64,
    particles: u64,
) -> (
    std::path::PathBuf,
    Result<lbm::coupled::CoupledSummary, lbm::coupled::CoupledError>,
) {
    let mut svc = ServiceSide::new(svc_end, Timeouts::default());
    let out = dir.join("run");
    let opts = RunOptions {
        out: out.clone(),
        progress: false,
    };
    let run = run_coupled(scene, hash, (1, particles), &mut svc, &opts);
    (out, run)
}

fn summary_json(out: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json parses")
}

/// Regression (issue 11): summary.json said which side failed only in its `error` text;
/// an adapter that stops the run with an error (a DEM blow-up) now gives status `failed`,
/// `failed_side` "dem_adapter" and `reason` "stopped", its reason in `error`.
#[test]
fn an_adapter_that_stops_the_run_gives_failed_on_its_side() {
    let dir = scratch("coupled-adapter-stops");
    let (scene, hash, particles, state) = fixed_disk(&dir);
    let (svc_end, dem_end) = in_process::pair();
    let adapter = thread::spawn(move || {
        let mut a = AdapterSide::new(dem_end, Timeouts::default());
        a.announce(&Hello::new("stub", 1, hash, particles))
            .expect("accepted");
        let mut forces = [HydroForce::default()];
        for step in 0..50 {
            a.send_states(step, step as f64 * 1e-3, &[state])
                .expect("send");
            a.recv_forces(&mut forces).expect("forces");
        }
        a.stop(50, 0.05, true, "the DEM blew up (test)")
            .expect("stop");
    });
    let (out, run) = service_run(&dir, svc_end, &scene, hash, particles);
    let e = run.expect_err("failed");
    adapter.join().expect("adapter thread");
    assert!(e.to_string().contains("the DEM blew up (test)"), "{e}");
    let s = summary_json(&out);
    assert_eq!(s["status"], "failed", "{s}");
    assert_eq!(s["failed_side"], "dem_adapter", "{s}");
    assert_eq!(s["reason"], "stopped", "{s}");
    assert_eq!(s["steps"], 50, "{s}");
    assert!(out.join("series.csv").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Regression (issue 11): SIGINT/SIGTERM while the service waited for the adapter's hello
/// ended the run as a failure ("handshake with the DEM adapter failed: termination
/// requested", status `failed`, exit 1); it is an interrupt before the run started.
#[test]
fn termination_before_the_hello_is_an_interrupt() {
    let dir = scratch("coupled-interrupted-at-start");
    let (scene, hash, particles, _) = fixed_disk(&dir);
    let (svc_end, dem_end) = in_process::pair();
    svc_end.termination_handle().request();
    let (out, run) = service_run(&dir, svc_end, &scene, hash, particles);
    let e = run.expect_err("not run");
    drop(dem_end);
    assert!(
        matches!(e, lbm::coupled::CoupledError::Interrupted),
        "{e:?}"
    );
    let s = summary_json(&out);
    assert_eq!(s["status"], "interrupted", "{s}");
    assert_eq!(s["steps"], 0, "{s}");
    for key in ["error", "failed_side", "reason"] {
        assert!(s[key].is_null(), "{key}: {s}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Regression (issue 11): an adapter interrupted during its start-up failed its handshake
/// ("termination requested"), the service then reporting it as a failure. Once its hello is
/// sent it waits for the answer, and its first states carry INTERRUPT: the service ends
/// the run as its own interrupt.
#[test]
fn an_adapter_interrupted_before_its_hello_still_starts_and_interrupts_the_run() {
    let dir = scratch("coupled-adapter-interrupted-at-start");
    let (scene, hash, particles, state) = fixed_disk(&dir);
    let (svc_end, dem_end) = in_process::pair();
    let adapter = thread::spawn(move || {
        dem_end.termination_handle().request();
        let mut a = AdapterSide::new(dem_end, Timeouts::default());
        a.announce(&Hello::new("stub", 1, hash, particles))
            .expect("accepted despite the interrupt");
        let mut forces = [HydroForce::default()];
        let mut step = 0;
        loop {
            a.send_states(step, step as f64 * 1e-3, &[state])
                .expect("send");
            let got = protocol::coupling::despite_termination(Timeouts::default().step, || {
                a.recv_forces(&mut forces)
            });
            match got.expect("forces or stop") {
                Incoming::Step(_) => step += 1,
                Incoming::Stopped(stop) => return stop,
            }
        }
    });
    let (out, run) = service_run(&dir, svc_end, &scene, hash, particles);
    let summary = run.expect("run");
    let stop = adapter.join().expect("adapter thread");
    assert!(
        !stop.error && stop.reason.contains("interrupted"),
        "{stop:?}"
    );
    assert_eq!(summary.fluid.status, Status::Interrupted);
    assert_eq!(summary.fluid.steps, 0, "stopped at the first states");
    assert!(out.join("fluid_final.vti").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

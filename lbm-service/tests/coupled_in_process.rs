//! The coupled run loop over the in-process transport, against a stub DEM adapter that
//! holds one disk fixed in a force-driven channel: the handshake, the exchange, the
//! outputs, and the forces the adapter receives bit-identical to the ones the fluid
//! computes (the same run done directly on the library).

mod common;

use std::thread;

use common::{scene_from, scratch};
use lbm::coupled::{disks_of, run_coupled};
use lbm::fluid::Fluid;
use lbm::psm::ParticleMap;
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
    let map = ParticleMap::new(&fluid.geo, &disks, lbm::coverage::SolidFraction::Exact);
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

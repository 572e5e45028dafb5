//! The fluid state of one lattice and its construction from a scene.

use protocol::scene::fluid::{Collision, Condition, FluidSection, Profile, Side};
use protocol::units::LatticeUnits;

use crate::boundary::inlet::InletNodes;
use crate::boundary::Edge;
use crate::collision::Collide;
use crate::collision::{Bgk, Mrt};
use crate::lattice::{equilibrium, CX, CY, Q};
use crate::populations::Populations;
use crate::psm::{self, Disk, ParticleMap};
use crate::stream_collide::{self, Geometry, Particles};
use std::time::{Duration, Instant};

/// The collision operator chosen by a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operator {
    /// Single relaxation time.
    Bgk(Bgk),
    /// Multiple relaxation times.
    Mrt(Mrt),
}

impl Operator {
    /// The operator of a scene's `[fluid]` table for relaxation time `tau`.
    pub fn from_scene(fluid: &FluidSection, tau: f64) -> Self {
        match fluid.collision {
            Collision::Bgk => Operator::Bgk(Bgk::new(tau)),
            Collision::Mrt => {
                let s_nu = 1.0 / tau;
                let (s_e, s_eps, s_q) = fluid.mrt.resolve(s_nu);
                Operator::Mrt(Mrt::new(s_e, s_eps, s_q, s_nu))
            }
        }
    }
}

/// Populations of one lattice (two copies), its geometry, operator and body force.
#[derive(Debug, Clone)]
pub struct Fluid {
    /// Size, solids and side conditions.
    pub geo: Geometry,
    /// Collision operator.
    pub op: Operator,
    /// Uniform body force density, lattice units.
    pub force: [f64; 2],
    /// Nodes held at a velocity after every step (`[[fluid.inlet]]`).
    pub inlets: Vec<InletNodes>,
    /// Post-collision populations of the current step, layout `[y][i][x]`.
    pub f: Populations,
    scratch: Populations,
    /// Per-span and per-cover force buffers of the coupled step, reused between steps.
    span_forces: Vec<[f64; 3]>,
    cover_forces: Vec<[f64; 3]>,
}

/// Density and velocity of one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeState {
    /// Lattice density.
    pub rho: f64,
    /// Lattice velocity, x.
    pub ux: f64,
    /// Lattice velocity, y.
    pub uy: f64,
}

impl Fluid {
    /// A fluid at rest (or at the given uniform lattice velocity) on `geo`.
    pub fn new(geo: Geometry, op: Operator, force: [f64; 2], u0: [f64; 2]) -> Self {
        let (nx, ny) = (geo.nx, geo.ny);
        let mut f = Populations::filled(0.0, nx * ny * Q);
        let feq = equilibrium(1.0, u0[0], u0[1]);
        let zero = equilibrium(1.0, 0.0, 0.0);
        for y in 0..ny {
            for x in 0..nx {
                let e = if geo.solid[y * nx + x] { &zero } else { &feq };
                for i in 0..Q {
                    f[geo.idx(x, y, i)] = e[i];
                }
            }
        }
        let scratch = f.clone();
        Fluid {
            geo,
            op,
            force,
            inlets: Vec::new(),
            f,
            scratch,
            span_forces: Vec::new(),
            cover_forces: Vec::new(),
        }
    }

    /// The fluid of a scene's `[fluid]` table.
    pub fn from_scene(fluid: &FluidSection) -> Self {
        let units = fluid.units();
        let geo = geometry_from_scene(fluid, &units);
        let op = Operator::from_scene(fluid, units.tau);
        let force = fluid
            .body_force_n_m3
            .map(|g| units.force_density_to_lattice(g));
        let u0 = fluid
            .initial_velocity_m_s
            .map(|u| units.velocity_to_lattice(u));
        let inlets = inlets_from_scene(fluid, &units, &geo);
        Fluid {
            inlets,
            ..Fluid::new(geo, op, force, u0)
        }
    }

    /// Advances one time step.
    pub fn step(&mut self) {
        let [fx, fy] = self.force;
        match self.op {
            Operator::Bgk(op) => {
                stream_collide::step(&self.geo, op, fx, fy, &self.f, &mut self.scratch)
            }
            Operator::Mrt(op) => {
                stream_collide::step(&self.geo, op, fx, fy, &self.f, &mut self.scratch)
            }
        }
        std::mem::swap(&mut self.f, &mut self.scratch);
        self.impose_inlets();
    }

    /// Holds the inlets' nodes at their velocity (after the step, so that the stored
    /// post-collision populations stream the inlet's momentum out).
    fn impose_inlets(&mut self) {
        for inlet in &self.inlets {
            inlet.impose(&self.geo, &mut self.f);
        }
    }

    /// Sets the Zou–He velocity of the bottom side's velocity nodes in `columns` (an
    /// injection aperture) to `(ux, uy)`, lattice units; other conditions are left alone.
    pub fn set_bottom_velocity(&mut self, columns: std::ops::Range<usize>, ux: f64, uy: f64) {
        for e in &mut self.geo.bottom[columns] {
            if let Edge::Velocity { .. } = e {
                *e = Edge::Velocity { ux, uy };
            }
        }
    }

    /// Relaxation time τ of the operator (`1/s_ν` for MRT).
    pub fn tau(&self) -> f64 {
        match self.op {
            Operator::Bgk(b) => 1.0 / b.omega,
            Operator::Mrt(m) => 1.0 / m.s_nu,
        }
    }

    /// Advances one step with particles: the covered cells collide by the partially
    /// saturated method and `out` (one `[fx, fy, torque]` per disk) receives the
    /// hydrodynamic force and torque on each disk in lattice units. Returns the time spent
    /// in the fused kernel (covered cells included) and in summing the forces.
    pub fn step_with_particles(
        &mut self,
        map: &ParticleMap,
        disks: &[Disk],
        out: &mut [[f64; 3]],
    ) -> (Duration, Duration) {
        let t0 = Instant::now();
        self.collide_with_particles(map, disks);
        let t1 = Instant::now();
        self.particle_forces(map, out);
        (t1 - t0, t1.elapsed())
    }

    /// The first part of [`Self::step_with_particles`]: the fused kernel, which leaves the
    /// momentum exchanged in each covered run for [`Self::particle_forces`] to sum.
    pub fn collide_with_particles(&mut self, map: &ParticleMap, disks: &[Disk]) {
        match self.op {
            Operator::Bgk(op) => self.coupled_step(op, map, disks),
            Operator::Mrt(op) => self.coupled_step(op, map, disks),
        }
    }

    /// The second part of [`Self::step_with_particles`]: `out` (one `[fx, fy, torque]`
    /// per disk) receives the force and torque of the last
    /// [`Self::collide_with_particles`] on `map`'s disks, lattice units.
    pub fn particle_forces(&self, map: &ParticleMap, out: &mut [[f64; 3]]) {
        psm::sum_forces(map, &self.span_forces, &self.cover_forces, out);
    }

    fn coupled_step<C: Collide>(&mut self, op: C, map: &ParticleMap, disks: &[Disk]) {
        let [fx, fy] = self.force;
        let tau = self.tau();
        let (spans, covers) = (map.span_start(), map.cover_start());
        self.span_forces
            .resize(spans.last().copied().unwrap_or(0), [0.0; 3]);
        self.cover_forces
            .resize(covers.last().copied().unwrap_or(0), [0.0; 3]);
        let particles = Particles {
            map,
            disks,
            tau,
            span_forces: &mut self.span_forces,
            cover_forces: &mut self.cover_forces,
        };
        stream_collide::step_with(
            &self.geo,
            op,
            fx,
            fy,
            &self.f,
            &mut self.scratch,
            Some(particles),
        );
        std::mem::swap(&mut self.f, &mut self.scratch);
        self.impose_inlets();
    }

    /// Total fluid momentum `Σ_nodes Σ_i c_i f_i` of the stored populations, lattice units.
    pub fn momentum(&self) -> [f64; 2] {
        let (nx, ny) = (self.geo.nx, self.geo.ny);
        let mut m = [0.0; 2];
        for y in 0..ny {
            for x in 0..nx {
                for i in 1..Q {
                    let v = self.f[self.geo.idx(x, y, i)];
                    m[0] += CX[i] as f64 * v;
                    m[1] += CY[i] as f64 * v;
                }
            }
        }
        m
    }

    /// Density and velocity at node `(x, y)`; `u = (Σ c f* − F/2)/ρ` from the stored
    /// post-collision populations (the collision added the full force `F`). Solid nodes
    /// report ρ = 1, u = 0.
    pub fn node(&self, x: usize, y: usize) -> NodeState {
        if self.geo.solid[y * self.geo.nx + x] {
            return NodeState {
                rho: 1.0,
                ux: 0.0,
                uy: 0.0,
            };
        }
        let mut p = [0.0; Q];
        for (i, v) in p.iter_mut().enumerate() {
            *v = self.f[self.geo.idx(x, y, i)];
        }
        let (rho, jx, jy) = crate::lattice::moments(&p);
        NodeState {
            rho,
            ux: (jx - 0.5 * self.force[0]) / rho,
            uy: (jy - 0.5 * self.force[1]) / rho,
        }
    }

    /// Fills `rho`, `ux`, `uy` (row-major `y * nx + x`) with the macroscopic fields.
    pub fn fields(&self, rho: &mut [f64], ux: &mut [f64], uy: &mut [f64]) {
        use rayon::prelude::*;
        let nx = self.geo.nx;
        rho.par_chunks_mut(nx)
            .zip(ux.par_chunks_mut(nx))
            .zip(uy.par_chunks_mut(nx))
            .enumerate()
            .for_each(|(y, ((r, u), v))| {
                for x in 0..nx {
                    let s = self.node(x, y);
                    r[x] = s.rho;
                    u[x] = s.ux;
                    v[x] = s.uy;
                }
            });
    }
}

/// Lattice condition of a scene condition at a boundary node whose centre lies at
/// `s` along a segment `[a, b]` (parabolic profiles need the position).
fn edge_of(c: &Condition, units: &LatticeUnits, s: f64, a: f64, b: f64) -> Edge {
    let lat = |v: [f64; 2]| v.map(|u| units.velocity_to_lattice(u));
    match *c {
        Condition::Periodic => Edge::Periodic,
        Condition::Wall => Edge::Wall,
        Condition::MovingWall { velocity_m_s } => {
            let [ux, uy] = lat(velocity_m_s);
            Edge::Moving { ux, uy }
        }
        Condition::Velocity {
            velocity_m_s,
            profile,
        } => {
            let k = match profile {
                Profile::Uniform => 1.0,
                Profile::Parabolic => {
                    let xi = ((s - a) / (b - a)).clamp(0.0, 1.0);
                    6.0 * xi * (1.0 - xi)
                }
            };
            let [ux, uy] = lat(velocity_m_s);
            Edge::Velocity {
                ux: k * ux,
                uy: k * uy,
            }
        }
        Condition::Pressure { pressure_pa } => Edge::Pressure {
            rho: units.pressure_to_density(pressure_pa),
        },
    }
}

/// The velocity nodes of a scene's `[[fluid.inlet]]` rectangles: the fluid nodes whose
/// centre lies inside.
fn inlets_from_scene(
    fluid: &FluidSection,
    units: &LatticeUnits,
    geo: &Geometry,
) -> Vec<InletNodes> {
    let h = fluid.spacing_m;
    fluid
        .inlet
        .iter()
        .map(|inlet| {
            let nodes = (0..geo.ny)
                .flat_map(|y| (0..geo.nx).map(move |x| (x, y)))
                .filter(|&(x, y)| {
                    !geo.solid[y * geo.nx + x]
                        && inlet.contains([(x as f64 + 0.5) * h, (y as f64 + 0.5) * h])
                })
                .collect();
            InletNodes {
                nodes,
                u: units.velocity_to_lattice(inlet.velocity_m_s[1]),
            }
        })
        .collect()
}

/// Builds the solid mask and the per-node side conditions of a scene.
pub fn geometry_from_scene(fluid: &FluidSection, units: &LatticeUnits) -> Geometry {
    let (nx, ny, h) = (fluid.nodes_x, fluid.nodes_y, fluid.spacing_m);
    let centre = |k: usize| (k as f64 + 0.5) * h;
    let size = fluid.size_m();
    let b = &fluid.boundaries;
    let side_edges = |side: Side, n: usize, len: f64| -> Vec<Edge> {
        (0..n)
            .map(|k| {
                let s = centre(k);
                let patch = b
                    .patch
                    .iter()
                    .rev()
                    .find(|p| p.side == side && s >= p.from_m && s <= p.to_m);
                match patch {
                    Some(p) => edge_of(&p.condition, units, s, p.from_m, p.to_m),
                    None => edge_of(b.side(side), units, s, 0.0, len),
                }
            })
            .collect()
    };
    let mut solid = vec![false; nx * ny];
    for y in 0..ny {
        for x in 0..nx {
            let (px, py) = (centre(x), centre(y));
            solid[y * nx + x] = fluid.obstacle.iter().any(|o| o.contains([px, py]));
        }
    }
    Geometry::new(
        nx,
        ny,
        solid,
        side_edges(Side::Left, ny, size[1]),
        side_edges(Side::Right, ny, size[1]),
        side_edges(Side::Bottom, nx, size[0]),
        side_edges(Side::Top, nx, size[0]),
    )
}

//! The fluid state of one lattice and its construction from a scene.

use scene::fluid::{
    Collision, Condition, FluidSection, InitialFlow, ObstacleBoundary, Precision as ScenePrecision,
    Profile, Side,
};
use scene::units::LatticeUnits;

use crate::boundary::inlet::InletNodes;
use crate::boundary::Edge;
use crate::collision::Collide;
use crate::collision::{Bgk, Mrt};
use crate::geometry::Geometry;
use crate::initial_field::NodeStates;
use crate::lattice::{equilibrium, CX, CY, Q};
use crate::momentum_balance;
use crate::psm::{self, Disk, ParticleMap, Weight, Weighting};
use crate::storage::{Precision, Stored};
use crate::stream_collide::{self, InPlace, Particles};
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

/// Populations of one lattice, its geometry, operator and body force.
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
    /// How the covered cells' solid fraction weights their solid collision (coupled
    /// steps only).
    pub weighting: Weighting,
    /// The static obstacles' solid nodes (each node's obstacle, `u32::MAX` for none) and the
    /// points their torques are taken about (lattice coordinates, node `x` at `x + ½`).
    obstacles: Obstacles,
    /// Post-collision populations of the current step, in the in-place kernel's array.
    lattice: Lattice,
    /// Per-span and per-cover force buffers of the coupled step, reused between steps.
    span_forces: Vec<[f64; 3]>,
    cover_forces: Vec<[f64; 3]>,
}

/// Which obstacle each solid node belongs to, and each obstacle's torque centre.
#[derive(Debug, Clone, Default)]
struct Obstacles {
    owner: Vec<u32>,
    centres: Vec<[f64; 2]>,
}

/// The stored populations in their precision.
#[derive(Debug, Clone)]
enum Lattice {
    F64(InPlace<f64>),
    F32(InPlace<f32>),
}

/// Runs `$body` with `$f` bound to the populations of either precision.
macro_rules! on_lattice {
    ($lattice:expr, $f:pat => $body:expr) => {
        match $lattice {
            Lattice::F64($f) => $body,
            Lattice::F32($f) => $body,
        }
    };
}

/// The populations of `geo` at equilibrium `feq` (static solid nodes at rest), stored as `S`.
fn at_equilibrium<S: Stored>(geo: &Geometry, feq: &[f64; Q]) -> InPlace<S> {
    let zero = equilibrium(1.0, 0.0, 0.0);
    InPlace::new(geo, |x, y, i| {
        let e = if geo.solid[y * geo.nx + x] {
            &zero
        } else {
            feq
        };
        S::store(e[i], i)
    })
}

/// Total momentum `Σ_nodes Σ_i c_i f_i` of populations `f` on `geo`.
fn momentum_of<S: Stored>(geo: &Geometry, f: &InPlace<S>) -> [f64; 2] {
    let mut m = [0.0; 2];
    for y in 0..geo.ny {
        for x in 0..geo.nx {
            for i in 1..Q {
                let v = f.post(geo, x, y, i);
                m[0] += CX[i] as f64 * v;
                m[1] += CY[i] as f64 * v;
            }
        }
    }
    m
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
    /// A fluid at rest (or at the given uniform lattice velocity) on `geo`, stored in f64.
    pub fn new(geo: Geometry, op: Operator, force: [f64; 2], u0: [f64; 2]) -> Self {
        Fluid::with_precision(geo, op, force, u0, Precision::F64)
    }

    /// [`Fluid::new`] with the populations stored in `precision`.
    pub fn with_precision(
        geo: Geometry,
        op: Operator,
        force: [f64; 2],
        u0: [f64; 2],
        precision: Precision,
    ) -> Self {
        let feq = equilibrium(1.0, u0[0], u0[1]);
        let lattice = match precision {
            Precision::F64 => Lattice::F64(at_equilibrium(&geo, &feq)),
            Precision::F32 => Lattice::F32(at_equilibrium(&geo, &feq)),
        };
        Fluid {
            geo,
            op,
            force,
            inlets: Vec::new(),
            weighting: Weighting::default(),
            obstacles: Obstacles::default(),
            lattice,
            span_forces: Vec::new(),
            cover_forces: Vec::new(),
        }
    }

    /// The precision the populations are stored in.
    pub fn precision(&self) -> Precision {
        match self.lattice {
            Lattice::F64(..) => Precision::F64,
            Lattice::F32(..) => Precision::F32,
        }
    }

    /// Post-collision population `f*_i` of node `(x, y)`.
    #[inline]
    pub fn population(&self, x: usize, y: usize, i: usize) -> f64 {
        on_lattice!(&self.lattice, f => f.post(&self.geo, x, y, i))
    }

    /// The stored values of the populations, exactly, as f64 (the populations themselves
    /// in f64 storage, their deviations `f_i − w_i` in f32), layout `[y][i][x]`: what a
    /// checkpoint saves.
    pub fn stored_values(&self) -> Vec<f64> {
        on_lattice!(&self.lattice, f => f.canonical_with(&self.geo, Stored::raw))
    }

    /// Sets the populations from [`Fluid::stored_values`] of a fluid of the same lattice
    /// and precision; `false` (and nothing changed) if the length does not match.
    pub fn restore_stored_values(&mut self, values: &[f64]) -> bool {
        let geo = &self.geo;
        on_lattice!(&mut self.lattice, f => {
            if f.len() != values.len() {
                return false;
            }
            for y in 0..geo.ny {
                for x in 0..geo.nx {
                    for i in 0..Q {
                        f.set(geo, x, y, i, Stored::from_raw(values[geo.idx(x, y, i)]));
                    }
                }
            }
        });
        true
    }

    /// Makes node `n` (row-major) a moving grain's solid node or a fluid node again for
    /// each `(n, grain)` of `changes`, keeping every node's populations
    /// (`stream_collide::InPlace::move_solids`); the interpolated coupling (`ibb`) sets the
    /// changed nodes' populations after.
    pub fn move_solids(&mut self, changes: &[(usize, bool)]) {
        let geo = &mut self.geo;
        on_lattice!(&mut self.lattice, f => f.move_solids(geo, changes));
    }

    /// Sets the post-collision populations of node `(x, y)` to `post` (stored in the
    /// lattice's precision).
    pub fn set_node(&mut self, x: usize, y: usize, post: &[f64; Q]) {
        let geo = &self.geo;
        on_lattice!(&mut self.lattice, f => {
            for (i, &v) in post.iter().enumerate() {
                f.set(geo, x, y, i, Stored::store(v, i));
            }
        });
    }

    /// Momentum the fluid gave the bounce-back walls in the last streaming step
    /// ([`momentum_balance::wall_force`]).
    pub fn wall_force(&self) -> [f64; 2] {
        on_lattice!(&self.lattice, f => momentum_balance::wall_force(&self.geo, f))
    }

    /// [`momentum_balance::obstacle_forces`] of the solid nodes `owner` gives to `n`
    /// obstacles (moments about the lattice origin).
    pub fn solid_loads(&self, owner: &[u32], n: usize) -> Vec<[f64; 3]> {
        on_lattice!(&self.lattice, f => momentum_balance::obstacle_forces(&self.geo, f, owner, n))
    }

    /// The force `(F_x, F_y)` and the torque about its centre that the fluid exerted on
    /// each `[[fluid.obstacle]]` of the scene in the last streaming step, lattice units, by
    /// momentum exchange ([`momentum_balance::obstacle_forces`]).
    pub fn obstacle_loads(&self) -> Vec<[f64; 3]> {
        let Obstacles { owner, centres } = &self.obstacles;
        if centres.is_empty() {
            return Vec::new();
        }
        let loads = on_lattice!(&self.lattice, f => {
            momentum_balance::obstacle_forces(&self.geo, f, owner, centres.len())
        });
        loads
            .iter()
            .zip(centres)
            .map(|(&[fx, fy, m], &[cx, cy])| [fx, fy, m - (cx * fy - cy * fx)])
            .collect()
    }

    /// The fluid of a scene's `[fluid]` table.
    pub fn from_scene(section: &FluidSection) -> Self {
        let fluid = section;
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
        let precision = match fluid.precision {
            ScenePrecision::F64 => Precision::F64,
            ScenePrecision::F32 => Precision::F32,
        };
        let h = fluid.spacing_m;
        let owner = (0..geo.ny)
            .flat_map(|y| (0..geo.nx).map(move |x| (x, y)))
            .map(|(x, y)| fluid.obstacle_at(x, y).map_or(u32::MAX, |k| k as u32))
            .collect();
        let centres = fluid
            .obstacle
            .iter()
            .map(|o| o.centre().map(|c| c / h))
            .collect();
        let mut fluid = Fluid {
            inlets,
            obstacles: Obstacles { owner, centres },
            ..Fluid::with_precision(geo, op, force, u0, precision)
        };
        if let Some(flow) = &section.initial {
            fluid.set_initial_flow(flow, section, &units);
        }
        fluid
    }

    /// Sets every node to the equilibrium of `flow`'s density and velocity (the pressure
    /// deviation `p` as the density `1 + 3 p / (ρ_f c²)`, paper Eq. 9 with `c_s² = c²/3`).
    fn set_initial_flow(
        &mut self,
        flow: &InitialFlow,
        section: &FluidSection,
        units: &LatticeUnits,
    ) {
        let (h, size, rho_f) = (section.spacing_m, section.size_m(), section.density_kg_m3);
        self.set_equilibrium(|x, y| {
            let (u, p) = flow.at((x as f64 + 0.5) * h, (y as f64 + 0.5) * h, size, rho_f);
            let rho = 1.0 + 3.0 * p / (rho_f * units.c * units.c);
            (rho, u.map(|c| units.velocity_to_lattice(c)))
        });
    }

    /// Sets every node to the equilibrium of its density and velocity in `states`
    /// (lattice units; `[fluid.initial_field]`, `crate::initial_field`).
    pub fn set_initial_states(&mut self, states: &NodeStates) {
        let nx = self.geo.nx;
        self.set_equilibrium(|x, y| (states.rho[y * nx + x], states.u[y * nx + x]));
    }

    /// Sets node `(x, y)` to the equilibrium of `state(x, y) = (ρ, u)`, lattice units.
    fn set_equilibrium(&mut self, state: impl Fn(usize, usize) -> (f64, [f64; 2])) {
        let f = |x: usize, y: usize| {
            let (rho, [ux, uy]) = state(x, y);
            equilibrium(rho, ux, uy)
        };
        let geo = &self.geo;
        self.lattice = match self.lattice {
            Lattice::F64(_) => Lattice::F64(InPlace::new(geo, |x, y, i| f(x, y)[i])),
            Lattice::F32(_) => {
                Lattice::F32(InPlace::new(geo, |x, y, i| Stored::store(f(x, y)[i], i)))
            }
        };
    }

    /// Advances one time step.
    pub fn step(&mut self) {
        let [fx, fy] = self.force;
        let geo = &self.geo;
        on_lattice!(&mut self.lattice, f => match self.op {
            Operator::Bgk(op) => stream_collide::step(geo, op, fx, fy, f),
            Operator::Mrt(op) => stream_collide::step(geo, op, fx, fy, f),
        });
        self.impose_inlets();
    }

    /// Holds the inlets' nodes at their velocity (after the step, so that the stored
    /// post-collision populations stream the inlet's momentum out).
    fn impose_inlets(&mut self) {
        for inlet in &self.inlets {
            on_lattice!(&mut self.lattice, f => inlet.impose(&self.geo, f));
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

    /// The solid weight `B(ε)` of the coupled step: [`Self::weighting`] at [`Self::tau`].
    pub fn solid_weight(&self) -> Weight {
        Weight::new(self.weighting, self.tau())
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
        let weight = self.solid_weight();
        let (spans, covers) = (map.span_start(), map.cover_start());
        self.span_forces
            .resize(spans.last().copied().unwrap_or(0), [0.0; 3]);
        self.cover_forces
            .resize(covers.last().copied().unwrap_or(0), [0.0; 3]);
        let particles = Particles {
            map,
            disks,
            weight,
            span_forces: &mut self.span_forces,
            cover_forces: &mut self.cover_forces,
        };
        let geo = &self.geo;
        on_lattice!(&mut self.lattice, f => {
            stream_collide::step_with(geo, op, fx, fy, f, Some(particles))
        });
        self.impose_inlets();
    }

    /// Total fluid momentum `Σ_nodes Σ_i c_i f_i` of the stored populations, lattice units.
    pub fn momentum(&self) -> [f64; 2] {
        on_lattice!(&self.lattice, f => momentum_of(&self.geo, f))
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
            *v = self.population(x, y, i);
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

/// Builds the solid mask, the per-node side conditions and, with `obstacle_boundary =
/// "bouzidi"`, the obstacles' exact wall distances of a scene.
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
    let solid = (0..ny)
        .flat_map(|y| (0..nx).map(move |x| fluid.obstacle_at(x, y).is_some()))
        .collect();
    let geo = Geometry::new(
        nx,
        ny,
        solid,
        side_edges(Side::Left, ny, size[1]),
        side_edges(Side::Right, ny, size[1]),
        side_edges(Side::Bottom, nx, size[0]),
        side_edges(Side::Top, nx, size[0]),
    );
    match fluid.obstacle_boundary {
        ObstacleBoundary::Staircase => geo,
        // The first wall the link meets, of whichever obstacle (they may overlap).
        ObstacleBoundary::Bouzidi => geo.with_walls(|a, b| {
            let (a, b) = (a.map(|v| v * h), b.map(|v| v * h));
            fluid
                .obstacle
                .iter()
                .filter_map(|o| o.entry(a, b))
                .min_by(f64::total_cmp)
        }),
    }
}

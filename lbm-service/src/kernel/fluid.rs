//! The fluid state of one lattice: its populations, geometry, operator, body force,
//! inlets and obstacles, and the steps that advance it (fluid-only, or with the partially
//! saturated cells of disks). A scene maps into it in `crate::fluid_setup`.

use crate::kernel::boundary::inlet::InletNodes;
use crate::kernel::boundary::Edge;
use crate::kernel::collision::Collide;
use crate::kernel::collision::{Bgk, Mrt};
use crate::kernel::geometry::Geometry;
use crate::kernel::lattice::{equilibrium, CX, CY, Q};
use crate::kernel::momentum_balance;
use crate::kernel::psm::{self, Disk, ParticleMap, Weight, Weighting};
use crate::kernel::storage::{Precision, Stored};
use crate::kernel::stream_collide::{self, InPlace, Particles};
use std::time::{Duration, Instant};

/// The collision operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operator {
    /// Single relaxation time.
    Bgk(Bgk),
    /// Multiple relaxation times.
    Mrt(Mrt),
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

    /// The nine post-collision populations `f*_i` of node `(x, y)`.
    #[inline]
    pub fn populations(&self, x: usize, y: usize) -> [f64; Q] {
        on_lattice!(&self.lattice, f => std::array::from_fn(|i| f.post(&self.geo, x, y, i)))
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

    /// This fluid with static obstacles: `owner[node]` is the obstacle a solid node belongs
    /// to (`u32::MAX` for none), `centres[k]` the point obstacle `k`'s torque is taken
    /// about (lattice coordinates, node `x` at `x + ½`), for [`Self::obstacle_loads`].
    pub fn with_obstacles(self, owner: Vec<u32>, centres: Vec<[f64; 2]>) -> Self {
        Fluid {
            obstacles: Obstacles { owner, centres },
            ..self
        }
    }

    /// Sets node `(x, y)` to the equilibrium of `state(x, y) = (ρ, u)`, lattice units.
    pub fn set_equilibrium(&mut self, state: impl Fn(usize, usize) -> (f64, [f64; 2])) {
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
        let (rho, jx, jy) = crate::kernel::lattice::moments(&p);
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

//! The application's side of the fluid: a scene's `[fluid]` table mapped into the kernel's
//! parameters (SI to lattice units, the operator, the side conditions node by node, the
//! obstacles' nodes and exact walls, the inlets, the initial flow), so that the kernel
//! itself ([`crate::kernel`]) knows no scene type.

use scene::fluid::{
    Collision, Condition, FluidSection, ObstacleBoundary, Precision as ScenePrecision, Profile,
    Side,
};
use scene::initial::InitialFlow;
use scene::units::LatticeUnits;

use crate::initial_field::NodeStates;
use crate::kernel::boundary::inlet::InletNodes;
use crate::kernel::boundary::Edge;
use crate::kernel::collision::{Bgk, Mrt};
use crate::kernel::fluid::{Fluid, Operator};
use crate::kernel::geometry::Geometry;
use crate::kernel::storage::Precision;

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

impl Fluid {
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
        let mut fluid =
            Fluid::with_precision(geo, op, force, u0, precision).with_obstacles(owner, centres);
        fluid.inlets = inlets;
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

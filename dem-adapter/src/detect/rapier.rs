//! Contact detection by rapier2d-f64: disks are ball colliders, walls segment colliders,
//! all without rigid bodies (rapier's `CollisionPipeline`, broad phase BVH and narrow
//! phase; `ActiveCollisionTypes::all()` so that body-less colliders pair up).
//!
//! Amortized as the integration notes advise: a pass runs the pipeline with the
//! prediction distance set to the candidate range (the Verlet skin), and every pair with a
//! manifold point closer than that becomes a candidate. The model calls a pass only when a
//! disk has moved more than half the skin, and computes the exact overlaps itself at every
//! step from the candidates. [`RapierDetector::contacts`] reports rapier's own overlaps
//! and normals (used by the backend-swap tests).

use rapier2d_f64::prelude::*;

use super::{Candidates, ContactDetector};
use crate::walls::Wall;

const WALL_TAG: u128 = 1 << 64;

/// A contact as rapier's narrow phase reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NativeContact {
    /// The disk.
    pub i: u32,
    /// The other disk (`j > i`) or the wall (`j` = wall index when `wall` is true).
    pub j: u32,
    /// Whether `j` is a wall.
    pub wall: bool,
    /// Overlap `δ > 0`.
    pub overlap: f64,
    /// Unit normal pointing towards `i` (from `j` or from the wall).
    pub normal: [f64; 2],
}

/// The rapier-backed detector.
pub struct RapierDetector {
    colliders: ColliderSet,
    bodies: RigidBodySet,
    islands: IslandManager,
    broad: BroadPhaseBvh,
    narrow: NarrowPhase,
    pipeline: CollisionPipeline,
    disks: Vec<ColliderHandle>,
    walls: Vec<ColliderHandle>,
}

impl Default for RapierDetector {
    fn default() -> Self {
        RapierDetector {
            colliders: ColliderSet::new(),
            bodies: RigidBodySet::new(),
            islands: IslandManager::new(),
            broad: BroadPhaseBvh::new(),
            narrow: NarrowPhase::new(),
            pipeline: CollisionPipeline::new(),
            disks: Vec::new(),
            walls: Vec::new(),
        }
    }
}

impl std::fmt::Debug for RapierDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierDetector")
            .field("disks", &self.disks.len())
            .field("walls", &self.walls.len())
            .finish()
    }
}

impl RapierDetector {
    /// Builds the collider set of the disks and walls, then runs one pass of the pipeline
    /// with the given prediction distance.
    fn sync_and_step(
        &mut self,
        positions: &[[f64; 2]],
        radii: &[f64],
        walls: &[Wall],
        prediction: f64,
    ) {
        // A fresh collider set and pipeline every pass: moving the body-less colliders of
        // an existing set (`set_translation`) makes the next pass pathologically slow in
        // rapier2d-f64 0.36.1 (measured: 15–22 s for 2 000 disks after a 1e-7 m move,
        // against 11–28 ms for a fresh set; 81 % of it in `NarrowPhase::add_pair`).
        // Passes are rare (only when a disk has moved half the skin), so this is cheap.
        *self = RapierDetector::default();
        for (k, (p, &r)) in positions.iter().zip(radii).enumerate() {
            let c = ColliderBuilder::ball(r)
                .translation(Vector::new(p[0], p[1]))
                .active_collision_types(ActiveCollisionTypes::all())
                .user_data(k as u128)
                .build();
            self.disks.push(self.colliders.insert(c));
        }
        for (w, wall) in walls.iter().enumerate() {
            let c = ColliderBuilder::segment(
                Vector::new(wall.a[0], wall.a[1]),
                Vector::new(wall.b[0], wall.b[1]),
            )
            .active_collision_types(ActiveCollisionTypes::all())
            .user_data(WALL_TAG | w as u128)
            .build();
            self.walls.push(self.colliders.insert(c));
        }
        self.pipeline.step(
            prediction,
            &mut self.islands,
            &mut self.broad,
            &mut self.narrow,
            &mut self.bodies,
            &mut self.colliders,
            &(),
            &(),
        );
    }

    /// Decodes a pair of colliders into `(disk, other, other_is_wall, flipped)`, with
    /// `flipped` true when collider 1 is not the returned disk. `None` for wall–wall.
    fn decode(&self, h1: ColliderHandle, h2: ColliderHandle) -> Option<(u32, u32, bool, bool)> {
        let u1 = self.colliders.get(h1)?.user_data;
        let u2 = self.colliders.get(h2)?.user_data;
        match (u1 & WALL_TAG != 0, u2 & WALL_TAG != 0) {
            (false, false) => {
                let (a, b) = (u1 as u32, u2 as u32);
                Some(if a < b {
                    (a, b, false, false)
                } else {
                    (b, a, false, true)
                })
            }
            (false, true) => Some((u1 as u32, (u2 & 0xffff_ffff) as u32, true, false)),
            (true, false) => Some((u2 as u32, (u1 & 0xffff_ffff) as u32, true, true)),
            (true, true) => None,
        }
    }

    /// Every touching pair as rapier's narrow phase reports it (overlap and normal from its
    /// contact manifolds), sorted canonically. Runs a full pass with a prediction distance
    /// of `1e-9` times the smallest radius, keeping only points with `dist < 0`.
    pub fn contacts(
        &mut self,
        positions: &[[f64; 2]],
        radii: &[f64],
        walls: &[Wall],
    ) -> Vec<NativeContact> {
        let r_min = radii.iter().fold(f64::MAX, |a, &b| a.min(b));
        self.sync_and_step(positions, radii, walls, 1e-9 * r_min);
        let mut out = Vec::new();
        for pair in self.narrow.contact_pairs() {
            let Some((i, j, wall, flipped)) = self.decode(pair.collider1, pair.collider2) else {
                continue;
            };
            for m in pair.manifolds() {
                // The manifold normal points from collider 1 to collider 2.
                let nm = m.data.normal;
                let sign = if flipped { 1.0 } else { -1.0 };
                for p in &m.points {
                    if p.dist < 0.0 {
                        out.push(NativeContact {
                            i,
                            j,
                            wall,
                            overlap: -p.dist,
                            normal: [sign * nm.x, sign * nm.y],
                        });
                    }
                }
            }
        }
        out.sort_by_key(|c| (c.wall, c.i, c.j));
        out
    }
}

impl ContactDetector for RapierDetector {
    fn name(&self) -> &'static str {
        "rapier"
    }

    fn candidates(
        &mut self,
        positions: &[[f64; 2]],
        radii: &[f64],
        walls: &[Wall],
        range: f64,
        out: &mut Candidates,
    ) {
        out.clear();
        self.sync_and_step(positions, radii, walls, range);
        for pair in self.narrow.contact_pairs() {
            let near = pair
                .manifolds()
                .iter()
                .any(|m| m.points.iter().any(|p| p.dist < range));
            if !near {
                continue;
            }
            match self.decode(pair.collider1, pair.collider2) {
                Some((i, j, false, _)) => out.pairs.push([i, j]),
                Some((i, w, true, _)) => out.walls.push([i, w]),
                None => {}
            }
        }
    }
}

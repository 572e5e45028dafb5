//! Contact detection by rapier2d-f64 / parry2d-f64 (the same version rapier uses).
//!
//! Candidate pairs (the model's hot path, [`ContactDetector::candidates`]) come from
//! parry2d-f64's BVH (`parry2d_f64::partitioning::Bvh`, the tree under rapier's
//! `BroadPhaseBvh`), kept between passes: one leaf per disk, its AABB the disk's grown by
//! half the candidate range on every side, so two disks whose gap is below the range have
//! intersecting leaves. A pass updates the leaves in place
//! (`insert_or_update_partially`), refits the tree, and traverses it against itself
//! (`traverse_bvtt_single_tree`); each reported pair is kept if its gap is below the range.
//! Disk–wall candidates query the tree with each wall's AABB grown by the range. The tree
//! is built from scratch (binned) when the number of disks changes and, to keep its quality,
//! every [`REBUILD_EVERY`] passes.
//!
//! [`RapierDetector::contacts`] runs rapier's full `CollisionPipeline` (broad phase BVH +
//! narrow phase on ball and segment colliders without rigid bodies,
//! `ActiveCollisionTypes::all()`) on a fresh collider set and reports rapier's own overlaps
//! and normals; the backend-swap tests compare them with the native geometry.
//!
//! Why not the pipeline for the candidates: a pass of `CollisionPipeline` costs mostly its
//! narrow phase (contact manifolds we do not use, since the model computes the exact
//! overlaps itself), and in rapier2d-f64 0.36.1 moving the body-less colliders of an
//! existing set (`set_translation`) made the next pass take 15–22 s for 2 000 disks (81 %
//! in `NarrowPhase::add_pair`), so it needed a fresh collider set per pass (docs/dem.md).

use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::math::Vector as PVector;
use parry2d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};
use rapier2d_f64::prelude::*;

use super::{Candidates, ContactDetector};
use crate::walls::Wall;

const WALL_TAG: u128 = 1 << 64;

/// The candidate tree is rebuilt from scratch every this many passes (refits in between).
pub const REBUILD_EVERY: u64 = 32;

/// parry's BVH over the disks, kept between candidate passes.
#[derive(Default)]
struct CandidateTree {
    bvh: Bvh,
    workspace: BvhWorkspace,
    leaves: usize,
    passes: u64,
    aabbs: Vec<Aabb>,
    found: Vec<[u32; 2]>,
}

impl CandidateTree {
    /// Every disk pair and disk–wall pair whose gap is below `range`.
    fn candidates(
        &mut self,
        positions: &[[f64; 2]],
        radii: &[f64],
        walls: &[Wall],
        range: f64,
        out: &mut Candidates,
    ) {
        let h = 0.5 * range;
        self.aabbs.clear();
        self.aabbs
            .extend(positions.iter().zip(radii).map(|(p, &r)| {
                let e = r + h;
                Aabb::new(
                    PVector::new(p[0] - e, p[1] - e),
                    PVector::new(p[0] + e, p[1] + e),
                )
            }));
        if self.leaves != positions.len() || self.passes.is_multiple_of(REBUILD_EVERY) {
            self.bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &self.aabbs);
            self.leaves = positions.len();
        } else {
            for (k, a) in self.aabbs.iter().enumerate() {
                self.bvh.insert_or_update_partially(*a, k as u32, 0.0);
            }
            self.bvh.refit(&mut self.workspace);
        }
        self.passes += 1;
        let found = &mut self.found;
        found.clear();
        self.bvh
            .traverse_bvtt_single_tree::<false>(&mut self.workspace, &mut |a, b| {
                found.push([a.min(b), a.max(b)]);
            });
        for &[i, j] in found.iter() {
            let (pi, pj) = (positions[i as usize], positions[j as usize]);
            let reach = radii[i as usize] + radii[j as usize] + range;
            let (dx, dy) = (pi[0] - pj[0], pi[1] - pj[1]);
            if i != j && dx * dx + dy * dy < reach * reach {
                out.pairs.push([i, j]);
            }
        }
        for (w, wall) in walls.iter().enumerate() {
            let q = Aabb::new(
                PVector::new(wall.a[0].min(wall.b[0]) - h, wall.a[1].min(wall.b[1]) - h),
                PVector::new(wall.a[0].max(wall.b[0]) + h, wall.a[1].max(wall.b[1]) + h),
            );
            for i in self.bvh.intersect_aabb(&q) {
                let k = i as usize;
                if wall.distance(positions[k]) < radii[k] + range {
                    out.walls.push([i, w as u32]);
                }
            }
        }
    }
}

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
    tree: CandidateTree,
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
            tree: CandidateTree::default(),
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
        // Only [`Self::contacts`] (tests, diagnostics) runs the pipeline.
        let tree = std::mem::take(&mut self.tree);
        *self = RapierDetector::default();
        self.tree = tree;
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
        self.tree.candidates(positions, radii, walls, range, out);
    }
}

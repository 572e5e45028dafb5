//! Where the populations lie in the single array of the AA pattern (Bailey, Myre, Walsh,
//! Lilja & Saar 2009, "Accelerating lattice Boltzmann fluid flow simulations using
//! graphics processors", Proc. ICPP, doi:10.1109/ICPP.2009.38).
//!
//! The steps alternate between two layouts of the post-collision populations `f*_i(x)`:
//!
//! - **streamed** (at the start, and after every second step): `f*_i(x)` lies in slot `i`
//!   of the node it streams to, `x + c_i`, so that each node finds its arriving
//!   populations in its own slots. Where `x + c_i` is no fluid node (a side or a static
//!   solid node), it lies in slot `−i` of `x` itself, which is where `x` reads the
//!   population that bounces back to it.
//! - **swapped** (after the other steps): `f*_i(x)` lies in slot `−i` of `x`.
//!
//! A step from the streamed layout reads the nine slots of `x` and writes its nine
//! post-collision populations back into the same slots, each into the slot of the opposite
//! direction; a step from the swapped layout reads the arriving `f*_i(x − c_i)` from slot
//! `−i` of `x − c_i` (its own slot `i` where the link ends in no node) and writes `f*_i(x)`
//! into slot `i` of `x + c_i` (into its own slot `−i` where there is no node). Either way
//! a node writes exactly the slots it has read, and no other node reads or writes them in
//! the same step: that is what lets one array hold the lattice, every row be updated in
//! any order or concurrently, and the stores hit lines the loads of the same node brought
//! into the cache. Static solid nodes keep their slots untouched.
//!
//! Interpolated bounce-back (`boundary::bouzidi`) at a node `x` next to a curved wall reads,
//! besides its nine arriving populations, its own `f*_i(x)` of the previous step along the
//! links `i` whose wall lies at `q ≥ ½`. That population streamed towards `x + c_i`, so in
//! either layout it lies in a slot of `x + c_i`, which that node reads and overwrites in
//! the same step, in any order with `x`: it cannot be read from the array. Before each
//! step the nine `f*(x)` of every node with interpolated links are therefore copied into a
//! side buffer (a few values per wall node, [`InPlace::shared`]), and
//! [`Source::wall_node_post`] reads them there. The other populations of the rule, `f*_o(x)`
//! and `f*_o(x + c_i)` (`o = −i`), are the ones `x` pulls along `i` and `o`.

use std::marker::PhantomData;

use rayon::prelude::*;

use crate::kernel::geometry::{Geometry, Link};
use crate::kernel::lattice::{CX, CY, OPP, Q};
use crate::kernel::populations::Populations;
use crate::kernel::storage::Stored;

/// Tables of interpolated links shorter than this are copied aside by the calling thread.
const PARALLEL_MIN_WALL_NODES: usize = 4096;

/// The layout the post-collision populations are in (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// `f*_i(x)` in slot `i` of `x + c_i` (slot `−i` of `x` where that is no fluid node).
    #[default]
    Streamed,
    /// `f*_i(x)` in slot `−i` of `x`.
    Swapped,
}

impl Layout {
    /// The layout a step from this one leaves.
    pub fn next(self) -> Layout {
        match self {
            Layout::Streamed => Layout::Swapped,
            Layout::Swapped => Layout::Streamed,
        }
    }

    /// Index in the array (layout of [`Geometry::idx`]) of `f*_i` of node `(x, y)`; the
    /// node's own slot `i` for a static solid node.
    #[inline]
    pub fn index(self, geo: &Geometry, x: usize, y: usize, i: usize) -> usize {
        if geo.solid[y * geo.nx + x] {
            return geo.idx(x, y, i);
        }
        self.fluid_index(geo, x, y, i)
    }

    /// [`Layout::index`] of a fluid node `(x, y)`.
    #[inline]
    fn fluid_index(self, geo: &Geometry, x: usize, y: usize, i: usize) -> usize {
        match self {
            Layout::Swapped => geo.idx(x, y, OPP[i]),
            Layout::Streamed => {
                let (tx, ty) = (x as isize + CX[i] as isize, y as isize + CY[i] as isize);
                let inside =
                    (0..geo.nx as isize).contains(&tx) && (0..geo.ny as isize).contains(&ty);
                if inside && !geo.solid[ty as usize * geo.nx + tx as usize] {
                    return geo.idx(tx as usize, ty as usize, i);
                }
                // Across a side: the node that `−i` arrives from, wrapped where periodic.
                match geo.link(x, y, OPP[i]) {
                    Link::Node(tx, ty) => geo.idx(tx, ty, i),
                    _ => geo.idx(x, y, OPP[i]),
                }
            }
        }
    }
}

/// What a node's update reads: the population arriving along each link before the
/// boundary rules apply.
pub trait Source {
    /// For a link that ends in a fluid node (`Link::Node`), that node's `f*_i`; for any
    /// other link, the node's own `f*_{−i}`, which the boundary rule turns back.
    fn arriving(&self, x: usize, y: usize, i: usize, link: Link) -> f64;

    /// `f*_i` of the previous step at node `k` of `geo.walls` (module doc).
    fn wall_node_post(&self, k: usize, i: usize) -> f64;
}

/// The populations of a lattice in the single array of the AA pattern, with their layout.
#[derive(Debug)]
pub struct InPlace<S = f64> {
    f: Populations<S>,
    layout: Layout,
    /// The post-collision populations of `geo.walls`' nodes before the step, refilled by
    /// [`InPlace::shared`] (module doc).
    walls: Vec<[f64; Q]>,
}

impl<S: Copy> Clone for InPlace<S> {
    fn clone(&self) -> Self {
        InPlace {
            f: self.f.clone(),
            layout: self.layout,
            walls: self.walls.clone(),
        }
    }
}

impl<S: Stored> InPlace<S> {
    /// The lattice of `geo` whose node `(x, y)` holds `f*_i = value(x, y, i)` (stored).
    pub fn new(geo: &Geometry, value: impl Fn(usize, usize, usize) -> S) -> Self {
        let mut lattice = InPlace {
            f: Populations::filled(S::default(), geo.nx * geo.ny * Q),
            layout: Layout::Streamed,
            walls: Vec::new(),
        };
        for y in 0..geo.ny {
            for x in 0..geo.nx {
                for i in 0..Q {
                    lattice.set(geo, x, y, i, value(x, y, i));
                }
            }
        }
        lattice
    }

    /// The stored `f*_i` of node `(x, y)`.
    #[inline]
    pub fn stored(&self, geo: &Geometry, x: usize, y: usize, i: usize) -> S {
        self.f[self.layout.index(geo, x, y, i)]
    }

    /// `f*_i` of node `(x, y)`.
    #[inline]
    pub fn post(&self, geo: &Geometry, x: usize, y: usize, i: usize) -> f64 {
        self.stored(geo, x, y, i).load(i)
    }

    /// Sets the stored `f*_i` of node `(x, y)`.
    #[inline]
    pub fn set(&mut self, geo: &Geometry, x: usize, y: usize, i: usize, value: S) {
        let k = self.layout.index(geo, x, y, i);
        self.f[k] = value;
    }

    /// Every stored `f*_i`, in the layout of [`Geometry::idx`] (`[y][i][x]`).
    pub fn canonical(&self, geo: &Geometry) -> Vec<S> {
        self.canonical_with(geo, |s| s)
    }

    /// `convert` of every stored `f*_i`, in the layout of [`Geometry::idx`].
    pub fn canonical_with<T>(&self, geo: &Geometry, convert: impl Fn(S) -> T) -> Vec<T> {
        let mut out = Vec::with_capacity(self.f.len());
        for y in 0..geo.ny {
            for i in 0..Q {
                out.extend((0..geo.nx).map(|x| convert(self.stored(geo, x, y, i))));
            }
        }
        out
    }

    /// Number of stored values, `Q · nx · ny`.
    pub fn len(&self) -> usize {
        self.f.len()
    }

    /// Whether the lattice has no node.
    pub fn is_empty(&self) -> bool {
        self.f.is_empty()
    }

    /// Applies `changes` to `geo`'s grain nodes (`Geometry::set_grain_nodes`) keeping every
    /// node's post-collision populations `f*_i(x)`: where a population lies depends on
    /// whether its node and the node it streams to are solid (module doc), so the slots of
    /// the changed nodes and of their eight neighbours are read in the old layout and
    /// written back in the new. No other node's populations change place (theirs depend on
    /// nodes whose flag stays), so these slots are the same set before and after.
    pub fn move_solids(&mut self, geo: &mut Geometry, changes: &[(usize, bool)]) {
        if changes.is_empty() {
            return;
        }
        let mut near: Vec<usize> = Vec::with_capacity(9 * changes.len());
        for &(n, _) in changes {
            let (x, y) = (n % geo.nx, n / geo.nx);
            for i in 0..Q {
                if let Some((a, b)) = geo.neighbour(x, y, CX[i], CY[i]) {
                    near.push(b * geo.nx + a);
                }
            }
        }
        near.sort_unstable();
        near.dedup();
        let kept: Vec<[S; Q]> = near
            .iter()
            .map(|&n| std::array::from_fn(|i| self.stored(geo, n % geo.nx, n / geo.nx, i)))
            .collect();
        geo.set_grain_nodes(changes);
        for (&n, values) in near.iter().zip(&kept) {
            for (i, &v) in values.iter().enumerate() {
                self.set(geo, n % geo.nx, n / geo.nx, i, v);
            }
        }
    }

    /// The array for one step, shared by the threads that update its rows, with the
    /// populations of `geo.walls`' nodes copied aside (module doc); the layout moves on to
    /// the next once the step is done ([`InPlace::advance`]).
    pub(super) fn shared<'a>(&'a mut self, geo: &'a Geometry) -> Shared<'a, S> {
        assert_eq!(
            self.f.len(),
            geo.nx * geo.ny * Q,
            "the populations do not fit the geometry"
        );
        let mut walls = std::mem::take(&mut self.walls);
        walls.clear();
        let copy = |k: usize| {
            let (x, y) = geo.walls.node(k);
            std::array::from_fn(|i| self.post(geo, x, y, i))
        };
        // The bed of a coupled scene has some 10⁵ such nodes: copied by all threads.
        if geo.walls.len() >= PARALLEL_MIN_WALL_NODES {
            walls.par_extend((0..geo.walls.len()).into_par_iter().map(copy));
        } else {
            walls.extend((0..geo.walls.len()).map(copy));
        }
        self.walls = walls;
        Shared {
            ptr: self.f.as_mut_ptr(),
            geo,
            layout: self.layout,
            walls: &self.walls,
            _array: PhantomData,
        }
    }

    /// Records that a step has been done.
    pub(super) fn advance(&mut self) {
        self.layout = self.layout.next();
    }
}

/// The population array during one step: node updates on any thread read and write the
/// slots of their own node (module doc) through it.
pub struct Shared<'a, S> {
    ptr: *mut S,
    geo: &'a Geometry,
    layout: Layout,
    walls: &'a [[f64; Q]],
    _array: PhantomData<&'a mut [S]>,
}

// SAFETY: during a step each slot of the array is read and written by the update of one
// node only (module doc), and every node is updated once, so threads that update
// different nodes never touch the same value; the array outlives the step (`'a`).
unsafe impl<S: Send> Send for Shared<'_, S> {}
unsafe impl<S: Send> Sync for Shared<'_, S> {}

impl<S: Stored> Shared<'_, S> {
    /// Index of the slot that holds, before the step, the population arriving at `(x, y)`
    /// along `i` through `link`.
    #[inline(always)]
    fn arriving_index(&self, x: usize, y: usize, i: usize, link: Link) -> usize {
        match (self.layout, link) {
            (Layout::Streamed, _) => self.geo.idx(x, y, i),
            (Layout::Swapped, Link::Node(sx, sy)) => self.geo.idx(sx, sy, OPP[i]),
            (Layout::Swapped, _) => self.geo.idx(x, y, i),
        }
    }

    /// Stores the post-collision populations `f` of fluid node `(x, y)` where the next
    /// layout keeps them: the slots its arriving populations were read from.
    #[inline]
    pub fn put(&self, x: usize, y: usize, f: &[f64; Q]) {
        let next = self.layout.next();
        debug_assert!(
            !self.geo.solid[y * self.geo.nx + x],
            "a solid node is not updated"
        );
        for (i, v) in f.iter().enumerate() {
            let k = next.fluid_index(self.geo, x, y, i);
            // SAFETY: `k` is one of node (x, y)'s own slots this step (module doc), inside
            // the array (`Layout::index`).
            unsafe { self.ptr.add(k).write(S::store(*v, i)) };
        }
    }

    /// The nine slot arrays of columns `a..a + n` of plain row `y`, element `k` of array
    /// `i` holding the population arriving at column `a + k` along `i`; the step stores
    /// `f*_{−i}` of the same node there. Requires `1 ≤ a`, `a + n < nx` and
    /// `0 < y < ny − 1` (no link of these nodes leaves the lattice or ends in a solid node).
    ///
    /// # Safety
    /// No other reference to the slots of these nodes may live while the arrays do, and
    /// each node may be updated only once per step (module doc).
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn lanes(&self, y: usize, a: usize, n: usize) -> [&mut [S]; Q] {
        debug_assert!(a >= 1 && a + n < self.geo.nx && y >= 1 && y + 1 < self.geo.ny);
        std::array::from_fn(|i| {
            let start = match self.layout {
                Layout::Streamed => self.geo.idx(a, y, i),
                Layout::Swapped => {
                    let sx = (a as isize - CX[i] as isize) as usize;
                    let sy = (y as isize - CY[i] as isize) as usize;
                    self.geo.idx(sx, sy, OPP[i])
                }
            };
            // SAFETY: the slots of direction `i` of a row's columns are contiguous; those
            // of different directions lie in different slot arrays; the caller guarantees
            // that nothing else refers to them.
            unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), n) }
        })
    }
}

impl<S: Stored> Source for Shared<'_, S> {
    #[inline(always)]
    fn arriving(&self, x: usize, y: usize, i: usize, link: Link) -> f64 {
        let k = self.arriving_index(x, y, i, link);
        // SAFETY: `k` is one of node (x, y)'s own slots this step (module doc).
        unsafe { self.ptr.add(k).read() }.load(i)
    }

    #[inline]
    fn wall_node_post(&self, k: usize, i: usize) -> f64 {
        self.walls[k][i]
    }
}

/// Post-collision populations in the layout of [`Geometry::idx`], as a two-lattice scheme
/// keeps them: the reference the in-place kernel is tested against.
pub struct Pull<'a, S> {
    /// The populations.
    pub f: &'a [S],
    /// Their lattice.
    pub geo: &'a Geometry,
}

impl<S: Stored> Source for Pull<'_, S> {
    #[inline]
    fn arriving(&self, x: usize, y: usize, i: usize, link: Link) -> f64 {
        match link {
            Link::Node(sx, sy) => self.f[self.geo.idx(sx, sy, i)].load(i),
            _ => self.f[self.geo.idx(x, y, OPP[i])].load(OPP[i]),
        }
    }

    #[inline]
    fn wall_node_post(&self, k: usize, i: usize) -> f64 {
        let (x, y) = self.geo.walls.node(k);
        self.f[self.geo.idx(x, y, i)].load(i)
    }
}

/// The two-lattice scheme in its plainest form, the reference the in-place kernel is
/// tested against in steps without particles: every node of `src` pulled through
/// [`super::gather`]'s boundary rules, collided, and stored in a second array (solid nodes keep
/// their values). The nodes the kernel's fast path updates in such a step, those off the
/// lattice's first and last rows and columns whose nine links all end in fluid nodes, are
/// collided by [`Stored::collide`] from their stored values, as the kernel does (in f32
/// arithmetic for f32 storage with MRT); the others in f64 from the gathered populations.
/// So the f32 arithmetic itself is checked by the collision's own tests, not here.
#[cfg(test)]
pub fn reference_step<S: Stored, C: crate::kernel::collision::Collide>(
    geo: &Geometry,
    op: C,
    fx: f64,
    fy: f64,
    src: &[S],
) -> Vec<S> {
    let mut dst = src.to_vec();
    let pull = Pull { f: src, geo };
    for y in 0..geo.ny {
        for x in 0..geo.nx {
            let links: [Link; Q] = std::array::from_fn(|i| geo.link(x, y, i));
            let edge = x == 0 || y == 0 || x + 1 == geo.nx || y + 1 == geo.ny;
            let fast = !edge && links.iter().all(|l| matches!(l, Link::Node(..)));
            if fast && !geo.solid[y * geo.nx + x] {
                let mut s: [S; Q] = std::array::from_fn(|i| match links[i] {
                    Link::Node(sx, sy) => src[geo.idx(sx, sy, i)],
                    _ => unreachable!("every link of a fast-path node ends in a node"),
                });
                S::collide(&op, &mut s, fx, fy);
                for (i, v) in s.into_iter().enumerate() {
                    dst[geo.idx(x, y, i)] = v;
                }
            } else if let Some(mut p) = super::gather(geo, &pull, x, y) {
                op.collide(&mut p, fx, fy);
                for (i, v) in p.iter().enumerate() {
                    dst[geo.idx(x, y, i)] = S::store(*v, i);
                }
            }
        }
    }
    dst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::boundary::Edge;

    /// In both layouts the populations of all nodes occupy distinct slots (the layout is a
    /// permutation of the array), and a value set is the value read.
    #[test]
    fn each_layout_is_a_permutation_of_the_array() {
        let (nx, ny) = (9, 7);
        let mut solid = vec![false; nx * ny];
        solid[3 * nx + 4] = true;
        for (sides, ends) in [
            (Edge::Periodic, Edge::Periodic),
            (Edge::Wall, Edge::Periodic),
            (Edge::Wall, Edge::Wall),
        ] {
            let mut geo = Geometry::open(nx, ny, sides, ends);
            geo = Geometry::new(
                nx,
                ny,
                solid.clone(),
                geo.left,
                geo.right,
                geo.bottom,
                geo.top,
            );
            for layout in [Layout::Streamed, Layout::Swapped] {
                let mut seen = vec![false; nx * ny * Q];
                for y in 0..ny {
                    for x in 0..nx {
                        for i in 0..Q {
                            let k = layout.index(&geo, x, y, i);
                            assert!(!seen[k], "{layout:?}: slot {k} taken twice");
                            seen[k] = true;
                        }
                    }
                }
            }
            // Solid nodes that come and go keep every node's populations in place.
            let value = |x: usize, y: usize, i: usize| (x * 1000 + y * 10 + i) as f64;
            let mut moved = geo.clone();
            let mut lattice = InPlace::new(&moved, value);
            let changes = [
                (2 * nx + 4, true),
                (0, true),
                (nx - 1, true),
                (nx + 5, true),
            ];
            for layout in [Layout::Streamed, Layout::Swapped] {
                lattice.layout = layout;
                let before = lattice.canonical(&moved);
                lattice.move_solids(&mut moved, &changes);
                assert!(moved.solid[0] && moved.is_grain(nx + 5));
                assert_eq!(lattice.canonical(&moved), before, "{layout:?}");
                let back: Vec<_> = changes.iter().map(|&(n, _)| (n, false)).collect();
                lattice.move_solids(&mut moved, &back);
                assert_eq!(lattice.canonical(&moved), before, "{layout:?}");
                assert_eq!(moved.solid, geo.solid);
                assert_eq!(moved.plain_row, geo.plain_row);
            }
            let value = |x: usize, y: usize, i: usize| (x * 100 + y * 10 + i) as f64;
            let lattice = InPlace::new(&geo, value);
            assert_eq!(lattice.canonical(&geo), {
                let mut v = vec![0.0; nx * ny * Q];
                for y in 0..ny {
                    for x in 0..nx {
                        for i in 0..Q {
                            v[geo.idx(x, y, i)] = value(x, y, i);
                        }
                    }
                }
                v
            });
        }
    }
}

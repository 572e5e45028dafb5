//! The lattice's static description: its size, solid nodes and side conditions, and where
//! the population arriving at a node along each direction comes from.

use crate::kernel::boundary::bounce_back;
use crate::kernel::boundary::bouzidi::WallLinks;
use crate::kernel::boundary::Edge;
use crate::kernel::lattice::{CX, CY, Q};

/// Static description of the lattice the kernel needs: size, solid nodes, side conditions.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// `true` for solid (obstacle) nodes, row-major `y * nx + x`.
    pub solid: Vec<bool>,
    /// Rows whose interior columns can take the fast path.
    pub plain_row: Vec<bool>,
    /// Condition across the left side, per row.
    pub left: Vec<Edge>,
    /// Condition across the right side, per row.
    pub right: Vec<Edge>,
    /// Condition across the bottom side, per column.
    pub bottom: Vec<Edge>,
    /// Condition across the top side, per column.
    pub top: Vec<Edge>,
    /// The links into solid nodes that take the interpolated bounce-back
    /// (`boundary::bouzidi`), with their wall distances; empty for half-way bounce-back on
    /// every solid node.
    pub walls: WallLinks,
    /// `true` for the solid nodes that lie inside a moving grain of the interpolated
    /// coupling (`ibb`) rather than a static obstacle, row-major; empty when there is none.
    pub grain: Vec<bool>,
}

impl Geometry {
    /// Geometry with the given side conditions and solid mask; derives the fast rows.
    pub fn new(
        nx: usize,
        ny: usize,
        solid: Vec<bool>,
        left: Vec<Edge>,
        right: Vec<Edge>,
        bottom: Vec<Edge>,
        top: Vec<Edge>,
    ) -> Self {
        let row_has_solid: Vec<bool> = (0..ny)
            .map(|y| solid[y * nx..(y + 1) * nx].iter().any(|&s| s))
            .collect();
        let plain_row = (0..ny)
            .map(|y| {
                y > 0
                    && y + 1 < ny
                    && !(row_has_solid[y - 1] || row_has_solid[y] || row_has_solid[y + 1])
            })
            .collect();
        Geometry {
            nx,
            ny,
            solid,
            plain_row,
            left,
            right,
            bottom,
            top,
            walls: WallLinks::default(),
            grain: Vec::new(),
        }
    }

    /// Whether a row's interior columns can take the fast path: no solid node in it or
    /// next to it, and not an edge row.
    fn is_plain(&self, y: usize) -> bool {
        let row_has_solid = |r: usize| self.solid[r * self.nx..(r + 1) * self.nx].contains(&true);
        y > 0
            && y + 1 < self.ny
            && !(row_has_solid(y - 1) || row_has_solid(y) || row_has_solid(y + 1))
    }

    /// Makes node `n` (row-major) solid as a grain's node (`true`) or fluid (`false`) for
    /// each `(n, grain)` of `changes`, and updates the fast rows. Static solid nodes must
    /// not be among them. Only the mask changes: the populations of an in-place array
    /// must be moved with it (`stream_collide::InPlace::move_solids`).
    pub fn set_grain_nodes(&mut self, changes: &[(usize, bool)]) {
        if changes.is_empty() {
            return;
        }
        if self.grain.is_empty() {
            self.grain = vec![false; self.nx * self.ny];
        }
        let mut rows = vec![false; self.ny];
        for &(n, grain) in changes {
            debug_assert!(grain || self.grain[n], "node {n} is a static solid node");
            self.solid[n] = grain;
            self.grain[n] = grain;
            let y = n / self.nx;
            rows[y.saturating_sub(1)..(y + 2).min(self.ny)].fill(true);
        }
        for (y, _) in rows.iter().enumerate().filter(|(_, &r)| r) {
            self.plain_row[y] = self.is_plain(y);
        }
    }

    /// Whether node `n` (row-major) is a moving grain's solid node.
    #[inline]
    pub fn is_grain(&self, n: usize) -> bool {
        self.grain.get(n).copied().unwrap_or(false)
    }

    /// The node `(x + dx, y + dy)`, wrapped across periodic sides; `None` outside the
    /// lattice.
    #[inline]
    pub fn neighbour(&self, x: usize, y: usize, dx: i32, dy: i32) -> Option<(usize, usize)> {
        let (mut sx, mut sy) = (x as isize + dx as isize, y as isize + dy as isize);
        if self.periodic_x() {
            sx = wrap(sx, self.nx);
        }
        if self.periodic_y() {
            sy = wrap(sy, self.ny);
        }
        ((0..self.nx as isize).contains(&sx) && (0..self.ny as isize).contains(&sy))
            .then_some((sx as usize, sy as usize))
    }

    /// This geometry with interpolated bounce-back on the links into solid nodes where
    /// `entry(a, b)` gives the wall's fraction `q ∈ (0, 1]` of the segment from the fluid
    /// node's centre `a` to the solid node's `b` (lattice coordinates, node `(x, y)` at
    /// `(x + ½, y + ½)`; across a periodic side `a` is the fluid node's image next to the
    /// solid node). Links where it gives `None` keep half-way bounce-back.
    pub fn with_walls(mut self, entry: impl Fn([f64; 2], [f64; 2]) -> Option<f64>) -> Self {
        let mut nodes = Vec::new();
        for y in 0..self.ny {
            for x in 0..self.nx {
                if self.solid[y * self.nx + x] {
                    continue;
                }
                let q: [Option<f64>; Q] = std::array::from_fn(|i| {
                    if self.link(x, y, i) != Link::Solid {
                        return None;
                    }
                    let (sx, sy) = self.source(x, y, i);
                    let b = [sx as f64 + 0.5, sy as f64 + 0.5];
                    let a = [b[0] + CX[i] as f64, b[1] + CY[i] as f64];
                    entry(a, b).map(|q| q.clamp(f64::MIN_POSITIVE, 1.0))
                });
                nodes.push(((x, y), q));
            }
        }
        self.walls = WallLinks::new(self.ny, nodes);
        self
    }

    /// A lattice of `nx × ny` nodes without solid nodes, whose left and right sides take
    /// `sides` and bottom and top sides `ends`.
    pub fn open(nx: usize, ny: usize, sides: Edge, ends: Edge) -> Self {
        let solid = vec![false; nx * ny];
        let (left, right) = (vec![sides; ny], vec![sides; ny]);
        Geometry::new(nx, ny, solid, left, right, vec![ends; nx], vec![ends; nx])
    }

    /// Where the population arriving at fluid node `(x, y)` along `c_i` comes from: the
    /// node `x − c_i` (wrapped across periodic sides), a static solid node there, or the
    /// side the link crosses. A diagonal link of a corner node crosses two sides at the
    /// corner point and takes [`bounce_back::corner`]'s rule: the top or bottom side's,
    /// except that a wall at rest wins over a moving wall.
    #[inline]
    pub fn link(&self, x: usize, y: usize, i: usize) -> Link {
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let (sx, sy) = self.source(x, y, i);
        if sy < 0 || sy >= ny {
            let end = if sy < 0 { self.bottom[x] } else { self.top[x] };
            Link::Side(if sx < 0 {
                bounce_back::corner(end, self.left[y])
            } else if sx >= nx {
                bounce_back::corner(end, self.right[y])
            } else {
                end
            })
        } else if sx < 0 {
            Link::Side(self.left[y])
        } else if sx >= nx {
            Link::Side(self.right[y])
        } else if self.solid[sy as usize * self.nx + sx as usize] {
            Link::Solid
        } else {
            Link::Node(sx as usize, sy as usize)
        }
    }

    /// The lattice coordinates of `x − c_i`, wrapped across periodic sides (outside the
    /// lattice across the others).
    #[inline]
    fn source(&self, x: usize, y: usize, i: usize) -> (isize, isize) {
        let mut sx = x as isize - CX[i] as isize;
        let mut sy = y as isize - CY[i] as isize;
        if self.periodic_x() {
            sx = wrap(sx, self.nx);
        }
        if self.periodic_y() {
            sy = wrap(sy, self.ny);
        }
        (sx, sy)
    }

    /// Whether x wraps around.
    pub fn periodic_x(&self) -> bool {
        self.left[0] == Edge::Periodic
    }

    /// Whether y wraps around.
    pub fn periodic_y(&self) -> bool {
        self.bottom[0] == Edge::Periodic
    }

    /// Index of population `i` of node `(x, y)`.
    #[inline(always)]
    pub fn idx(&self, x: usize, y: usize, i: usize) -> usize {
        (y * Q + i) * self.nx + x
    }
}

/// Origin of a population arriving at a node; see [`Geometry::link`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Link {
    /// Streamed from this fluid node.
    Node(usize, usize),
    /// Bounced back from a static solid node.
    Solid,
    /// The link crosses a side with this condition.
    Side(Edge),
}

/// `v` wrapped into `0..n`, `v.rem_euclid(n)`: an addition where `v` lies within one
/// period of the lattice (a link's end, a grain's bounding box), the division otherwise.
#[inline]
pub fn wrap(v: isize, n: usize) -> isize {
    let n = n as isize;
    if v < 0 && v >= -n {
        v + n
    } else if v >= n && v < 2 * n {
        v - n
    } else if v < 0 || v >= n {
        v.rem_euclid(n)
    } else {
        v
    }
}

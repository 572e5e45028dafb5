//! Linear interpolated bounce-back on curved walls, static or moving (Bouzidi, Firdaouss &
//! Lallemand 2001, "Momentum transfer of a Boltzmann-lattice fluid with boundaries", Phys.
//! Fluids 13, 3452, doi:10.1063/1.1399290, their Eqs. (5) with the moving-wall term; the
//! paper's Eqs. 22–24).
//!
//! Fluid node `x` pulls population `i` from `x − c_i`; where that is a solid node, the
//! population `f*_o` (`o = −i`) that left `x` towards it meets the wall at `x + q c_o`,
//! `0 < q ≤ 1` the fraction of the link from the node to the exact wall (set up from the
//! wall's shape, [`WallLinks`]). The population that comes back is interpolated so that
//! the reflection happens at the wall rather than half-way:
//!
//! ```text
//! q < ½:  f_i(x, t+1) = 2q f*_o(x) + (1 − 2q) f*_o(x + c_i) + m_i                (paper Eq. 22)
//! q ≥ ½:  f_i(x, t+1) = [f*_o(x) + (2q − 1) f*_i(x) + m_i] / (2q)                (paper Eq. 23)
//! m_i = 2 w_i ρ (c_i·u_w) / c_s² = 6 w_i ρ (c_i·u_w)
//! ```
//!
//! all post-collision values of step `t`; `u_w` is the wall's velocity where the link meets
//! it (paper Eq. 24; zero for a static wall, which makes `m_i = 0`), `ρ` the density of the
//! fluid node `x` at step `t`, `Σ_j f*_j(x)`. For `q < ½` the interpolation point lies
//! between `x` and the node behind it, `x + c_i`, whose population `f*_o` is the one `x`
//! pulls along `o`; for `q ≥ ½` it lies between `x` and the wall, and the rule mixes the
//! node's own two populations of the link. The paper prints the second term of Eq. 23 as
//! `(1 − 2Δ)/(2Δ) f_i(x_f − c_i, t⁺)`, whose weights do not sum to one (a fluid at rest
//! would not stay at rest); Bouzidi et al.'s Eq. (5) is the form above, and its
//! moving-wall term is the paper's `(3/Δ) ω_i ρ c_i·u_w / c²`. At `q = ½` both branches
//! are half-way bounce-back (`bounce_back`, with `ρ` in place of its `ρ_w = 1`). Where
//! the node behind, `x + c_i`, is no fluid node (a solid node of a thin gap, or outside
//! the lattice) the `q < ½` branch has nothing to interpolate from and the link falls back
//! to half-way bounce-back, `f_i = f*_o(x) + m_i`.
//!
//! The rule conserves mass only at `q = ½`: a link returns `f_i − f*_o` more than it took,
//! which vanishes in a steady flow at rest but not in general (docs/validation.md gives
//! the measured drift). The wall receives `c_o (f*_o + f_i)` per link and step (plain
//! momentum exchange, `momentum_balance`); a static wall is at rest, so this is Galilean
//! invariant as it stands; a moving wall takes the corrected exchange of Wen et al. 2014
//! (`ibb`).

use crate::kernel::lattice::{CX, CY, Q, W};

/// The population `f_i(x, t+1)` that a wall at fraction `q` of link `i` returns to `x`,
/// from `toward = f*_o(x)`, `behind = f*_o(x + c_i)` where `x + c_i` is a fluid node,
/// `away = f*_i(x)`, and the moving-wall term `wall = m_i` ([`wall_term`]; `0` for a
/// static wall, which leaves the static rule's value unchanged to the bit).
#[inline]
pub fn returning(q: f64, toward: f64, behind: Option<f64>, away: f64, wall: f64) -> f64 {
    if q < 0.5 {
        match behind {
            Some(b) => 2.0 * q * toward + (1.0 - 2.0 * q) * b + wall,
            None => toward + wall,
        }
    } else {
        (toward + (2.0 * q - 1.0) * away + wall) / (2.0 * q)
    }
}

/// The moving-wall term `m_i = 6 w_i ρ (c_i·u_w)` of link `i` (module doc).
#[inline]
pub fn wall_term(i: usize, rho: f64, uw: [f64; 2]) -> f64 {
    6.0 * W[i] * rho * (CX[i] as f64 * uw[0] + CY[i] as f64 * uw[1])
}

/// The density `Σ_j f*_j` of a node from its nine post-collision populations, summed in
/// the order the kernel and the force sums both use.
#[inline]
pub fn density(post: impl Fn(usize) -> f64) -> f64 {
    let mut rho = 0.0;
    for j in 0..Q {
        rho += post(j);
    }
    rho
}

/// The links that take the interpolated rule, with their wall distances: for each fluid
/// node with such a link, `q` of each of its nine links (`None` for a link that takes
/// another rule), rows in order, columns in order within a row.
#[derive(Debug, Clone, Default)]
pub struct WallLinks {
    /// The nodes `(x, y)`.
    nodes: Vec<[u32; 2]>,
    /// `q[k][i]`: the wall distance along link `i` of node `k`, as a fraction of the link
    /// from the node towards `x − c_i`.
    q: Vec<[Option<f64>; Q]>,
    /// `uw[k][i]`: the wall's velocity where link `i` of node `k` meets it; empty when
    /// every wall is at rest.
    uw: Vec<[[f64; 2]; Q]>,
    /// The nodes of row `y` are `row_start[y]..row_start[y + 1]` (empty for no node).
    row_start: Vec<u32>,
}

impl WallLinks {
    /// The table of `ny` rows holding, for each node `(x, y)` in row-major order that `q`
    /// gives some link distance, its nine `q(x, y)`; every wall at rest.
    pub fn new(
        ny: usize,
        nodes: impl IntoIterator<Item = ((usize, usize), [Option<f64>; Q])>,
    ) -> Self {
        let mut table = WallLinks::default();
        let mut counts = vec![0u32; ny];
        for ((x, y), q) in nodes {
            if q.iter().all(Option::is_none) {
                continue;
            }
            table.push_node(x, y);
            table.q.push(q);
            counts[y] += 1;
        }
        table.set_row_starts(&counts);
        table
    }

    /// Makes the table one of moving walls with the nodes `nodes` (row-major order), in the
    /// storage it has, so that a coupling that rebuilds its walls every step allocates
    /// nothing once the table has reached its size; the links' walls are left as they were:
    /// clear and fill them by [`WallLinks::bands_mut`] ([`BandLinks::clear`]).
    pub fn reset_moving(&mut self, ny: usize, nodes: impl IntoIterator<Item = (usize, usize)>) {
        self.nodes.clear();
        self.row_start.clear();
        let mut counts = vec![0u32; ny];
        for (x, y) in nodes {
            self.push_node(x, y);
            counts[y] += 1;
        }
        self.set_row_starts(&counts);
        self.q.resize(self.nodes.len(), [None; Q]);
        self.uw.resize(self.nodes.len(), [[0.0; 2]; Q]);
    }

    /// The table indices of the nodes of rows `rows`.
    pub fn row_range(&self, rows: std::ops::Range<usize>) -> std::ops::Range<usize> {
        match self.row_start.is_empty() {
            true => 0..0,
            false => self.row_start[rows.start] as usize..self.row_start[rows.end] as usize,
        }
    }

    /// The links of the table's consecutive index ranges `ranges` (from
    /// [`WallLinks::row_range`]), each to be filled by one task: its wall distances and wall
    /// velocities, node `k` of range `r` at `k − r.start`.
    pub fn bands_mut(&mut self, ranges: &[std::ops::Range<usize>]) -> Vec<BandLinks<'_>> {
        split_ranges(&mut self.q, ranges)
            .into_iter()
            .zip(split_ranges(&mut self.uw, ranges))
            .map(|(q, uw)| BandLinks { q, uw })
            .collect()
    }

    fn push_node(&mut self, x: usize, y: usize) {
        debug_assert!(
            self.nodes
                .last()
                .is_none_or(|&[lx, ly]| (ly as usize, lx as usize) < (y, x)),
            "nodes out of order"
        );
        self.nodes.push([x as u32, y as u32]);
    }

    /// `row_start` from the number of nodes of each row (empty for a table of no node).
    fn set_row_starts(&mut self, counts: &[u32]) {
        if !self.nodes.is_empty() {
            self.row_start.push(0);
            self.row_start.extend(counts.iter().scan(0, |sum, c| {
                *sum += c;
                Some(*sum)
            }));
        }
    }

    /// Whether some link's wall moves (the kernel then needs the nodes' densities).
    #[inline]
    pub fn is_moving(&self) -> bool {
        !self.uw.is_empty()
    }

    /// The wall velocity where link `i` of node `k` meets the wall.
    #[inline]
    pub fn wall_velocity(&self, k: usize, i: usize) -> [f64; 2] {
        self.uw.get(k).map_or([0.0; 2], |u| u[i])
    }

    /// The moving-wall term of link `i` of node `k` whose density is `rho`; exactly `0` on
    /// a table of walls at rest.
    #[inline]
    pub fn wall_term(&self, k: usize, i: usize, rho: f64) -> f64 {
        match self.uw.get(k) {
            Some(u) => wall_term(i, rho, u[i]),
            None => 0.0,
        }
    }

    /// Whether no link takes the interpolated rule.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Number of nodes with interpolated links.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// The index of node `(x, y)` in the table, if it has interpolated links.
    #[inline]
    pub fn find(&self, x: usize, y: usize) -> Option<usize> {
        if self.is_empty() {
            return None;
        }
        let (a, b) = (self.row_start[y] as usize, self.row_start[y + 1] as usize);
        let row = &self.nodes[a..b];
        row.binary_search_by_key(&(x as u32), |n| n[0])
            .ok()
            .map(|k| a + k)
    }

    /// Node `k`, `(x, y)`.
    #[inline]
    pub fn node(&self, k: usize) -> (usize, usize) {
        let [x, y] = self.nodes[k];
        (x as usize, y as usize)
    }

    /// The wall distances of node `k`'s links.
    #[inline]
    pub fn q(&self, k: usize) -> &[Option<f64>; Q] {
        &self.q[k]
    }
}

/// The links of a band of a moving-wall table's nodes ([`WallLinks::bands_mut`]).
pub struct BandLinks<'a> {
    q: &'a mut [[Option<f64>; Q]],
    uw: &'a mut [[[f64; 2]; Q]],
}

impl BandLinks<'_> {
    /// Every link without a wall.
    pub fn clear(&mut self) {
        self.q.fill([None; Q]);
        self.uw.fill([[0.0; 2]; Q]);
    }

    /// The wall distances of the band's node `k`.
    #[inline]
    pub fn q(&self, k: usize) -> &[Option<f64>; Q] {
        &self.q[k]
    }

    /// Gives link `i` of the band's node `k` the wall distance `q` and wall velocity `uw`.
    #[inline]
    pub fn set(&mut self, k: usize, i: usize, q: Option<f64>, uw: [f64; 2]) {
        self.q[k][i] = q;
        self.uw[k][i] = uw;
    }
}

/// `values` cut into the consecutive ranges `ranges`, the first starting at 0.
pub fn split_ranges<'a, T>(
    mut values: &'a mut [T],
    ranges: &[std::ops::Range<usize>],
) -> Vec<&'a mut [T]> {
    let mut at = 0;
    ranges
        .iter()
        .map(|r| {
            debug_assert_eq!(r.start, at, "ranges not consecutive");
            let (band, rest) = std::mem::take(&mut values).split_at_mut(r.len());
            values = rest;
            at = r.end;
            band
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Half-way bounce-back at `q = ½` from either side; a uniform population stays
    /// uniform (the weights sum to one); the `q < ½` branch without a node behind is
    /// half-way bounce-back.
    #[test]
    fn branches_meet_at_half_way_and_keep_a_uniform_state() {
        let (toward, behind, away) = (0.31, 0.17, 0.05);
        assert_eq!(returning(0.5, toward, Some(behind), away, 0.0), toward);
        let below = returning(0.5 - 1e-12, toward, Some(behind), away, 0.0);
        assert!((below - toward).abs() < 1e-12);
        for q in [1e-9, 0.1, 0.3, 0.49, 0.5, 0.7, 1.0] {
            let v = returning(q, 0.25, Some(0.25), 0.25, 0.0);
            assert!((v - 0.25).abs() < 1e-16, "q = {q}: {v}");
        }
        assert_eq!(returning(0.2, toward, None, away, 0.0), toward);
        // q = 1: the wall sits on the solid node, the rule averages the link's two.
        assert_eq!(
            returning(1.0, toward, None, away, 0.0),
            0.5 * (toward + away)
        );
    }

    /// With a moving wall both branches still meet at half-way, where the rule is the
    /// moving-wall bounce-back of `bounce_back` at the node's density; a fluid moving with
    /// the wall (its equilibrium at `u_w`) is returned unchanged at every `q`, to first
    /// order in `u_w` on both branches and exactly where the wall term alone is compared.
    #[test]
    fn a_moving_wall_returns_the_fluid_moving_with_it() {
        use crate::kernel::boundary::bounce_back::moving_wall;
        use crate::kernel::lattice::{equilibrium, OPP};
        let (rho, uw) = (1.03, [0.02, -0.013]);
        for i in 1..Q {
            let m = wall_term(i, rho, uw);
            let half = returning(0.5, 0.2, Some(0.1), 0.05, m);
            let lid = moving_wall(i, 0.2, rho * uw[0], rho * uw[1]);
            assert!((half - lid).abs() < 1e-16, "{i}: {half} {lid}");
            let below = returning(0.5 - 1e-12, 0.2, Some(0.1), 0.05, m);
            assert!((below - half).abs() < 1e-12);
            // Equilibrium at the wall velocity: f_i − f_o = m_i exactly (the odd part).
            let e = equilibrium(rho, uw[0], uw[1]);
            let o = OPP[i];
            for q in [0.05, 0.3, 0.5, 0.8, 1.0] {
                let back = returning(q, e[o], Some(e[o]), e[i], m);
                assert!((back - e[i]).abs() < 1e-15, "{i} q = {q}: {back} {}", e[i]);
            }
        }
        assert_eq!(
            WallLinks::new(1, [((0, 0), [Some(0.3); Q])]).wall_term(0, 1, 1.0),
            0.0
        );
    }

    #[test]
    fn the_table_finds_its_nodes() {
        let mut q = [None; Q];
        q[3] = Some(0.3);
        let links = WallLinks::new(
            4,
            [((2, 1), q), ((5, 1), q), ((0, 3), q), ((1, 3), [None; Q])],
        );
        assert_eq!(links.len(), 3);
        assert_eq!(links.find(5, 1), Some(1));
        assert_eq!(links.node(2), (0, 3));
        assert_eq!(links.find(1, 3), None);
        assert_eq!(links.find(2, 2), None);
        assert_eq!(links.q(0)[3], Some(0.3));
        assert_eq!(WallLinks::default().find(0, 0), None);
    }
}

//! Linear interpolated bounce-back on static curved walls (Bouzidi, Firdaouss & Lallemand
//! 2001, "Momentum transfer of a Boltzmann-lattice fluid with boundaries", Phys. Fluids 13,
//! 3452, doi:10.1063/1.1399290, their Eqs. (5); the paper's Eqs. 22–23 with `u_w = 0`).
//!
//! Fluid node `x` pulls population `i` from `x − c_i`; where that is a solid node, the
//! population `f*_o` (`o = −i`) that left `x` towards it meets the wall at `x + q c_o`,
//! `0 < q ≤ 1` the fraction of the link from the node to the exact wall (set up once from
//! the obstacle's shape, [`WallLinks`]). The population that comes back is interpolated
//! so that the reflection happens at the wall rather than half-way:
//!
//! ```text
//! q < ½:  f_i(x, t+1) = 2q f*_o(x) + (1 − 2q) f*_o(x + c_i)           (paper Eq. 22)
//! q ≥ ½:  f_i(x, t+1) = f*_o(x) / (2q) + (2q − 1)/(2q) f*_i(x)         (paper Eq. 23)
//! ```
//!
//! all post-collision values of step `t`. For `q < ½` the interpolation point lies between
//! `x` and the node behind it, `x + c_i`, whose population `f*_o` is the one `x` pulls
//! along `o`; for `q ≥ ½` it lies between `x` and the wall, and the rule mixes the node's
//! own two populations of the link. The paper prints the second term of Eq. 23 as
//! `(1 − 2Δ)/(2Δ) f_i(x_f − c_i, t⁺)`, whose weights do not sum to one (a fluid at rest
//! would not stay at rest); Bouzidi et al.'s Eq. (5) is the form above. At `q = ½` both
//! branches are half-way bounce-back. Where the node behind, `x + c_i`, is no fluid node
//! (a solid node of a thin gap, or outside the lattice) the `q < ½` branch has nothing to
//! interpolate from and the link falls back to half-way bounce-back, `f_i = f*_o(x)`.
//!
//! The rule conserves mass only at `q = ½`: a link returns `f_i − f*_o` more than it took,
//! which vanishes in a steady flow at rest but not in general (docs/validation.md gives
//! the measured drift). The wall receives `c_o (f*_o + f_i)` per link and step (plain
//! momentum exchange, `momentum_balance`); the wall is at rest, so this is Galilean
//! invariant as it stands (the corrections of Wen et al. 2014 concern moving walls).

use crate::lattice::Q;

/// The population `f_i(x, t+1)` that a static wall at fraction `q` of link `i` returns to
/// `x`, from `toward = f*_o(x)`, `behind = f*_o(x + c_i)` where `x + c_i` is a fluid node,
/// and `away = f*_i(x)` (module doc).
#[inline]
pub fn returning(q: f64, toward: f64, behind: Option<f64>, away: f64) -> f64 {
    if q < 0.5 {
        match behind {
            Some(b) => 2.0 * q * toward + (1.0 - 2.0 * q) * b,
            None => toward,
        }
    } else {
        (toward + (2.0 * q - 1.0) * away) / (2.0 * q)
    }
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
    /// The nodes of row `y` are `row_start[y]..row_start[y + 1]` (empty for no node).
    row_start: Vec<u32>,
}

impl WallLinks {
    /// The table of `ny` rows holding, for each node `(x, y)` in row-major order that `q`
    /// gives some link distance, its nine `q(x, y)`.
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
            debug_assert!(
                table
                    .nodes
                    .last()
                    .is_none_or(|&[lx, ly]| (ly as usize, lx as usize) < (y, x)),
                "nodes out of order"
            );
            table.nodes.push([x as u32, y as u32]);
            table.q.push(q);
            counts[y] += 1;
        }
        if !table.nodes.is_empty() {
            table.row_start = std::iter::once(0)
                .chain(counts.iter().scan(0, |sum, c| {
                    *sum += c;
                    Some(*sum)
                }))
                .collect();
        }
        table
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Half-way bounce-back at `q = ½` from either side; a uniform population stays
    /// uniform (the weights sum to one); the `q < ½` branch without a node behind is
    /// half-way bounce-back.
    #[test]
    fn branches_meet_at_half_way_and_keep_a_uniform_state() {
        let (toward, behind, away) = (0.31, 0.17, 0.05);
        assert_eq!(returning(0.5, toward, Some(behind), away), toward);
        let below = returning(0.5 - 1e-12, toward, Some(behind), away);
        assert!((below - toward).abs() < 1e-12);
        for q in [1e-9, 0.1, 0.3, 0.49, 0.5, 0.7, 1.0] {
            let v = returning(q, 0.25, Some(0.25), 0.25);
            assert!((v - 0.25).abs() < 1e-16, "q = {q}: {v}");
        }
        assert_eq!(returning(0.2, toward, None, away), toward);
        // q = 1: the wall sits on the solid node, the rule averages the link's two.
        assert_eq!(returning(1.0, toward, None, away), 0.5 * (toward + away));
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

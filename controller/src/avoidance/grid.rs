//! A uniform grid over the fleet's positions, built once per tick (a counting sort of the
//! robots by cell), for the neighbours of every robot within a range no larger than a cell.

use super::lp::V2;

/// The grid never has more cells than this many per robot (cells grow instead).
const MAX_CELLS_PER_ROBOT: usize = 4;

#[derive(Debug, Clone, Default)]
pub struct NeighbourGrid {
    cell: f64,
    origin: V2,
    columns: usize,
    rows: usize,
    /// Robots of cell c: `members[starts[c]..starts[c + 1]]`, in id order.
    starts: Vec<u32>,
    members: Vec<u32>,
}

impl NeighbourGrid {
    /// Sorts `positions` (robot ids are their indices; a non-finite position is left out) into
    /// cells of at least `cell` metres.
    pub fn build(&mut self, positions: &[V2], cell: f64) {
        let finite = |p: &V2| p.x.is_finite() && p.y.is_finite();
        let (mut lo, mut hi) = (V2::repeat(f64::INFINITY), V2::repeat(f64::NEG_INFINITY));
        for p in positions.iter().filter(|p| finite(p)) {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if lo.x > hi.x {
            lo = V2::zeros();
            hi = V2::zeros();
        }
        let mut cell = cell.max(1e-3);
        let limit = (MAX_CELLS_PER_ROBOT * positions.len()).max(1);
        let count = |c: f64, extent: f64| ((extent / c) as usize).saturating_add(1);
        while count(cell, hi.x - lo.x).saturating_mul(count(cell, hi.y - lo.y)) > limit {
            cell *= 2.0;
        }
        self.cell = cell;
        self.origin = lo;
        self.columns = count(cell, hi.x - lo.x);
        self.rows = count(cell, hi.y - lo.y);
        let cells = self.columns * self.rows;
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        for p in positions.iter().filter(|p| finite(p)) {
            let c = self.cell_of(*p);
            self.starts[c + 1] += 1;
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.members.clear();
        self.members.resize(self.starts[cells] as usize, 0);
        let mut fill: Vec<u32> = self.starts[..cells].to_vec();
        for (i, p) in positions.iter().enumerate().filter(|(_, p)| finite(p)) {
            let c = self.cell_of(*p);
            self.members[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
    }

    fn coordinates(&self, p: V2) -> (usize, usize) {
        let ix = ((p.x - self.origin.x) / self.cell).max(0.0) as usize;
        let iy = ((p.y - self.origin.y) / self.cell).max(0.0) as usize;
        (ix.min(self.columns - 1), iy.min(self.rows - 1))
    }

    fn cell_of(&self, p: V2) -> usize {
        let (ix, iy) = self.coordinates(p);
        iy * self.columns + ix
    }

    /// Calls `f` with every robot in the cells around `p` (its own and the eight beside it):
    /// every robot within one cell of `p`, and some farther.
    pub fn for_each_around(&self, p: V2, mut f: impl FnMut(usize)) {
        if self.columns == 0 || !(p.x.is_finite() && p.y.is_finite()) {
            return;
        }
        let (ix, iy) = self.coordinates(p);
        for y in iy.saturating_sub(1)..(iy + 2).min(self.rows) {
            let row = y * self.columns;
            let (from, to) = (row + ix.saturating_sub(1), row + (ix + 2).min(self.columns));
            for &m in &self.members[self.starts[from] as usize..self.starts[to] as usize] {
                f(m as usize);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_robot_within_a_cell_is_found() {
        // A pseudo-random cloud, 300 robots in 30 m × 20 m.
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let positions: Vec<V2> = (0..300)
            .map(|_| V2::new(30.0 * next() - 15.0, 20.0 * next()))
            .collect();
        let mut grid = NeighbourGrid::default();
        grid.build(&positions, 2.0);
        for p in &positions {
            let mut found = Vec::new();
            grid.for_each_around(*p, |j| found.push(j));
            for (j, q) in positions.iter().enumerate() {
                if (q - p).norm() <= 2.0 {
                    assert!(found.contains(&j));
                }
            }
        }
    }

    #[test]
    fn non_finite_positions_are_left_out_and_a_huge_range_is_one_cell() {
        let positions = [
            V2::new(0.0, 0.0),
            V2::new(f64::NAN, 1.0),
            V2::new(1e6, -1e6),
        ];
        let mut grid = NeighbourGrid::default();
        grid.build(&positions, 1.0);
        let mut found = Vec::new();
        grid.for_each_around(V2::zeros(), |j| found.push(j));
        assert!(!found.contains(&1));
        grid.build(&positions, 1e9);
        found.clear();
        grid.for_each_around(V2::zeros(), |j| found.push(j));
        assert_eq!(found, vec![0, 2]);
    }
}

//! Global nearest neighbour association: the optimal assignment of gated
//! (track, measurement) pairs.
//!
//! Each track takes at most one measurement and each measurement goes to
//! at most one track. The cost of a pair is its squared Mahalanobis
//! distance `d²`; a pair outside the gate is forbidden; a track may stay
//! unassigned at the cost of the gate threshold `γ` (the largest of the
//! scan's gates). Because every gated pair costs at most `γ`, leaving a
//! track unassigned never beats giving it a free gated measurement, and the
//! solution minimises the total `d²` of the pairs plus `γ` per unassigned
//! track (Blackman & Popoli, *Design and Analysis of Modern Tracking
//! Systems*, §6.3). One scan comes from one sensor, so the `d²` compared
//! have the same number of degrees of freedom.
//!
//! The assignment is solved exactly by the Hungarian algorithm with
//! potentials and shortest augmenting paths (Kuhn–Munkres in the
//! `O(n² m)` form of Jonker & Volgenant), on the rows and columns that
//! have at least one gated pair. The buffers are kept between scans, so a
//! steady state allocates nothing.

/// A gated pair: track index, measurement index, squared distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Candidate {
    pub track: usize,
    pub measurement: usize,
    pub distance_squared: f64,
}

/// The solver and its reusable buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct Assigner {
    rows: Vec<usize>,
    columns: Vec<usize>,
    cost: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    row_of_column: Vec<usize>,
    way: Vec<usize>,
    min_reduced: Vec<f64>,
    used: Vec<bool>,
    /// The result: (track, measurement) pairs, in track order.
    pub pairs: Vec<(usize, usize)>,
}

impl Assigner {
    /// Solves the assignment of `candidates` (any order, each pair at most
    /// once) with non-assignment cost `unassigned_cost`; the pairs are left
    /// in [`Self::pairs`], sorted by track.
    pub fn solve(&mut self, candidates: &[Candidate], unassigned_cost: f64) {
        self.pairs.clear();
        if candidates.is_empty() {
            return;
        }
        self.rows.clear();
        self.columns.clear();
        self.rows.extend(candidates.iter().map(|c| c.track));
        self.columns
            .extend(candidates.iter().map(|c| c.measurement));
        self.rows.sort_unstable();
        self.rows.dedup();
        self.columns.sort_unstable();
        self.columns.dedup();
        let (n, m) = (self.rows.len(), self.columns.len());
        if n == candidates.len() && m == candidates.len() {
            // No track or measurement in two pairs (the usual scan: each
            // intruder alone in its gate): every pair is in the optimum,
            // since a gated pair costs at most the unassigned cost.
            self.pairs
                .extend(candidates.iter().map(|c| (c.track, c.measurement)));
            self.pairs.sort_unstable();
            return;
        }
        // One dummy column per row: the row's "unassigned".
        let width = m + n;
        // Any solution with a forbidden pair costs more than leaving every
        // row unassigned, so the optimum never uses one.
        let forbidden = (n as f64 + 1.0) * (unassigned_cost.abs() + 1.0);
        self.cost.clear();
        self.cost.resize(n * width, forbidden);
        for row in 0..n {
            self.cost[row * width + m..(row + 1) * width].fill(unassigned_cost);
        }
        for c in candidates {
            // Both searches succeed: rows and columns were built from the
            // candidates.
            if let (Ok(row), Ok(column)) = (
                self.rows.binary_search(&c.track),
                self.columns.binary_search(&c.measurement),
            ) {
                self.cost[row * width + column] = c.distance_squared;
            }
        }
        if !self.hungarian(n, width) {
            return;
        }
        for column in 0..m {
            let row = self.row_of_column[column + 1];
            if row != 0 && self.cost[(row - 1) * width + column] < forbidden {
                self.pairs.push((self.rows[row - 1], self.columns[column]));
            }
        }
        self.pairs.sort_unstable();
    }

    /// Minimum-cost assignment of `n` rows to distinct columns of the
    /// `n × width` matrix `self.cost` (`n ≤ width`), 1-based internally
    /// (column 0 and row 0 are sentinels). Leaves `row_of_column[j]` = the
    /// 1-based row of column `j` (0: none). Returns `false` if the costs
    /// were not finite (the search cannot progress; never with the costs
    /// built above).
    fn hungarian(&mut self, n: usize, width: usize) -> bool {
        let reset = |buffer: &mut Vec<f64>, len: usize, value: f64| {
            buffer.clear();
            buffer.resize(len, value);
        };
        reset(&mut self.u, n + 1, 0.0);
        reset(&mut self.v, width + 1, 0.0);
        self.row_of_column.clear();
        self.row_of_column.resize(width + 1, 0);
        self.way.clear();
        self.way.resize(width + 1, 0);
        for row in 1..=n {
            self.row_of_column[0] = row;
            let mut column0 = 0;
            reset(&mut self.min_reduced, width + 1, f64::INFINITY);
            self.used.clear();
            self.used.resize(width + 1, false);
            loop {
                self.used[column0] = true;
                let row0 = self.row_of_column[column0];
                let (mut delta, mut column1) = (f64::INFINITY, 0);
                for j in 1..=width {
                    if self.used[j] {
                        continue;
                    }
                    let reduced = self.cost[(row0 - 1) * width + j - 1] - self.u[row0] - self.v[j];
                    if reduced < self.min_reduced[j] {
                        self.min_reduced[j] = reduced;
                        self.way[j] = column0;
                    }
                    if self.min_reduced[j] < delta {
                        delta = self.min_reduced[j];
                        column1 = j;
                    }
                }
                if column1 == 0 {
                    return false;
                }
                for j in 0..=width {
                    if self.used[j] {
                        self.u[self.row_of_column[j]] += delta;
                        self.v[j] -= delta;
                    } else {
                        self.min_reduced[j] -= delta;
                    }
                }
                column0 = column1;
                if self.row_of_column[column0] == 0 {
                    break;
                }
            }
            // Augment along the alternating path back to the sentinel.
            while column0 != 0 {
                let previous = self.way[column0];
                self.row_of_column[column0] = self.row_of_column[previous];
                column0 = previous;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn candidate(track: usize, measurement: usize, distance_squared: f64) -> Candidate {
        Candidate {
            track,
            measurement,
            distance_squared,
        }
    }

    #[test]
    fn global_beats_greedy() {
        // Greedy would give measurement 0 to track 0 (d² = 1) and leave
        // track 1 with nothing (cost γ = 10): total 11. The optimum is
        // 2 + 3 = 5.
        let mut assigner = Assigner::default();
        assigner.solve(
            &[
                candidate(0, 0, 1.0),
                candidate(0, 1, 2.0),
                candidate(1, 0, 3.0),
            ],
            10.0,
        );
        assert_eq!(assigner.pairs, vec![(0, 1), (1, 0)]);
    }

    #[test]
    fn sparse_indices_and_empty_problems() {
        let mut assigner = Assigner::default();
        assigner.solve(&[], 10.0);
        assert!(assigner.pairs.is_empty());
        assigner.solve(&[candidate(7, 42, 0.5), candidate(3, 42, 0.2)], 10.0);
        assert_eq!(assigner.pairs, vec![(3, 42)]);
    }

    /// Brute force over all partial injections of rows into columns.
    fn brute_force(n: usize, m: usize, cost: &[Option<f64>], unassigned: f64) -> f64 {
        fn go(
            row: usize,
            n: usize,
            m: usize,
            cost: &[Option<f64>],
            unassigned: f64,
            used: &mut Vec<bool>,
        ) -> f64 {
            if row == n {
                return 0.0;
            }
            let mut best = unassigned + go(row + 1, n, m, cost, unassigned, used);
            for column in 0..m {
                if let (false, Some(c)) = (used[column], cost[row * m + column]) {
                    used[column] = true;
                    best = best.min(c + go(row + 1, n, m, cost, unassigned, used));
                    used[column] = false;
                }
            }
            best
        }
        go(0, n, m, cost, unassigned, &mut vec![false; m])
    }

    proptest! {
        #[test]
        fn optimal_against_brute_force(
            n in 1usize..6,
            m in 1usize..6,
            entries in proptest::collection::vec(proptest::option::weighted(0.6, 0.0f64..16.0), 36),
        ) {
            let unassigned = 16.0;
            let cost: Vec<Option<f64>> = entries[..n * m].to_vec();
            let candidates: Vec<Candidate> = (0..n)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .filter_map(|(i, j)| cost[i * m + j].map(|d| candidate(i, j, d)))
                .collect();
            let mut assigner = Assigner::default();
            assigner.solve(&candidates, unassigned);
            let mut total = 0.0;
            let mut columns = std::collections::BTreeSet::new();
            let mut rows = std::collections::BTreeSet::new();
            for &(i, j) in &assigner.pairs {
                prop_assert!(cost[i * m + j].is_some());
                prop_assert!(rows.insert(i) && columns.insert(j));
                total += cost[i * m + j].unwrap_or(f64::INFINITY);
            }
            total += unassigned * (n - assigner.pairs.len()) as f64;
            prop_assert!((total - brute_force(n, m, &cost, unassigned)).abs() < 1e-9);
        }
    }
}

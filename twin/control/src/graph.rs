//! Communication graphs: Laplacians and neighbour sets.
//!
//! An undirected graph on `n` robots (indices `0..n`) is stored as its graph
//! Laplacian `L = D - A`: `L[i][i]` is the degree of `i`, `L[i][j] = -1` when
//! `i` and `j` are neighbours and 0 otherwise. The constructors are those of
//! the Robotarium simulator (`rps.utilities.graph`): [`Laplacian::complete`]
//! (`completeGL`), [`Laplacian::cycle`] (`cycleGL`), [`Laplacian::line`]
//! (`lineGL`), [`Laplacian::random_connected`] (`random_connectedGL`) and
//! [`Laplacian::random`] (`randomGL`); [`Laplacian::neighbours`] is
//! `topological_neighbors` and [`delta_disk_neighbours`] is
//! `delta_disk_neighbors`. Random graphs take the random number generator
//! as an argument, so a seeded generator gives the same graph every time.

use rand::{Rng, RngExt};

/// Why a graph cannot be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GraphError {
    /// The graph kind needs more nodes.
    #[error("a {kind} graph needs at least {min} nodes, got {n}")]
    TooFewNodes {
        /// The graph kind (`cycle`, `line`).
        kind: &'static str,
        /// The least number of nodes it needs.
        min: usize,
        /// The number asked for.
        n: usize,
    },
    /// An edge names a node that does not exist, or a node and itself.
    #[error("edge ({0}, {1}) is not between two distinct nodes of 0..{2}")]
    BadEdge(usize, usize, usize),
}

/// The graph Laplacian `L = D - A` of an undirected graph, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Laplacian {
    n: usize,
    entries: Vec<f64>,
}

impl Laplacian {
    /// The graph on `n` nodes with no edges (`L = 0`).
    #[must_use]
    pub fn empty(n: usize) -> Self {
        Self {
            n,
            entries: vec![0.0; n * n],
        }
    }

    /// The graph on `n` nodes with the given undirected edges (duplicates
    /// are counted once).
    ///
    /// # Errors
    /// [`GraphError::BadEdge`] for an edge outside `0..n` or a self-loop.
    pub fn from_edges(n: usize, edges: &[[usize; 2]]) -> Result<Self, GraphError> {
        let mut l = Self::empty(n);
        for &[i, j] in edges {
            if i >= n || j >= n || i == j {
                return Err(GraphError::BadEdge(i, j, n));
            }
            l.add_edge(i, j);
        }
        Ok(l)
    }

    /// The complete graph `K_n`: `L = n I - 1 1^T`, every node of degree
    /// `n - 1` (rps `completeGL`).
    #[must_use]
    pub fn complete(n: usize) -> Self {
        let mut l = Self::empty(n);
        for i in 0..n {
            for j in i + 1..n {
                l.add_edge(i, j);
            }
        }
        l
    }

    /// The cycle `C_n`: node `i` next to `i - 1` and `i + 1` (mod `n`),
    /// every degree 2 (rps `cycleGL`).
    ///
    /// # Errors
    /// [`GraphError::TooFewNodes`] for `n < 3`.
    pub fn cycle(n: usize) -> Result<Self, GraphError> {
        if n < 3 {
            return Err(GraphError::TooFewNodes {
                kind: "cycle",
                min: 3,
                n,
            });
        }
        let mut l = Self::empty(n);
        for i in 0..n {
            l.add_edge(i, (i + 1) % n);
        }
        Ok(l)
    }

    /// The path `P_n`: node `i` next to `i + 1`; the two ends have degree 1
    /// (rps `lineGL`).
    ///
    /// # Errors
    /// [`GraphError::TooFewNodes`] for `n < 2`.
    pub fn line(n: usize) -> Result<Self, GraphError> {
        if n < 2 {
            return Err(GraphError::TooFewNodes {
                kind: "line",
                min: 2,
                n,
            });
        }
        let mut l = Self::empty(n);
        for i in 0..n - 1 {
            l.add_edge(i, i + 1);
        }
        Ok(l)
    }

    /// A random connected graph (rps `random_connectedGL(v, e)`): a random
    /// spanning tree (node `i >= 1` joined to a uniformly drawn `j < i`),
    /// then `extra_edges` more edges drawn uniformly from the missing pairs
    /// (fewer if the graph becomes complete first).
    pub fn random_connected<R: Rng + ?Sized>(n: usize, extra_edges: usize, rng: &mut R) -> Self {
        let mut l = Self::empty(n);
        for i in 1..n {
            let j = rng.random_range(0..i);
            l.add_edge(i, j);
        }
        l.add_random_edges(extra_edges, rng);
        l
    }

    /// A random graph with `edges` edges drawn uniformly from all pairs
    /// (rps `randomGL(v, e)`); it may be disconnected.
    pub fn random<R: Rng + ?Sized>(n: usize, edges: usize, rng: &mut R) -> Self {
        let mut l = Self::empty(n);
        l.add_random_edges(edges, rng);
        l
    }

    fn add_random_edges<R: Rng + ?Sized>(&mut self, count: usize, rng: &mut R) {
        let mut missing: Vec<[usize; 2]> = (0..self.n)
            .flat_map(|i| (i + 1..self.n).map(move |j| [i, j]))
            .filter(|&[i, j]| !self.are_neighbours(i, j))
            .collect();
        for _ in 0..count.min(missing.len()) {
            let k = rng.random_range(0..missing.len());
            let [i, j] = missing.swap_remove(k);
            self.add_edge(i, j);
        }
    }

    fn add_edge(&mut self, i: usize, j: usize) {
        if self.are_neighbours(i, j) {
            return;
        }
        let n = self.n;
        self.entries[i * n + j] = -1.0;
        self.entries[j * n + i] = -1.0;
        self.entries[i * n + i] += 1.0;
        self.entries[j * n + j] += 1.0;
    }

    /// Number of nodes.
    #[must_use]
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the graph has no nodes.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The entry `L[i][j]`.
    #[must_use]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.entries[i * self.n + j]
    }

    /// Row `i` of `L`.
    #[must_use]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.entries[i * self.n..(i + 1) * self.n]
    }

    /// Degree of node `i` (`L[i][i]`).
    #[must_use]
    pub fn degree(&self, i: usize) -> usize {
        self.get(i, i) as usize
    }

    /// Whether `i` and `j` are joined by an edge.
    #[must_use]
    pub fn are_neighbours(&self, i: usize, j: usize) -> bool {
        i != j && self.get(i, j) != 0.0
    }

    /// The neighbours of node `i`, sorted (rps `topological_neighbors`):
    /// the nonzero off-diagonal entries of row `i`.
    #[must_use]
    pub fn neighbours(&self, i: usize) -> Vec<usize> {
        (0..self.n).filter(|&j| self.are_neighbours(i, j)).collect()
    }

    /// The edges `[i, j]` with `i < j`, sorted.
    #[must_use]
    pub fn edges(&self) -> Vec<[usize; 2]> {
        (0..self.n)
            .flat_map(|i| (i + 1..self.n).map(move |j| [i, j]))
            .filter(|&[i, j]| self.are_neighbours(i, j))
            .collect()
    }

    /// Whether every node can reach every other one (breadth-first search).
    #[must_use]
    pub fn is_connected(&self) -> bool {
        if self.n == 0 {
            return true;
        }
        let mut seen = vec![false; self.n];
        let mut queue = vec![0];
        seen[0] = true;
        while let Some(i) = queue.pop() {
            for j in self.neighbours(i) {
                if !seen[j] {
                    seen[j] = true;
                    queue.push(j);
                }
            }
        }
        seen.iter().all(|s| *s)
    }
}

/// The robots within `delta_m` of robot `agent` (distance `<= delta_m`,
/// itself excluded), sorted (rps `delta_disk_neighbors`).
#[must_use]
pub fn delta_disk_neighbours(positions: &[[f64; 2]], agent: usize, delta_m: f64) -> Vec<usize> {
    let p = positions[agent];
    positions
        .iter()
        .enumerate()
        .filter(|&(j, q)| j != agent && (q[0] - p[0]).hypot(q[1] - p[1]) <= delta_m)
        .map(|(j, _)| j)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn complete_cycle_line_by_hand() {
        let k3 = Laplacian::complete(3);
        assert_eq!(k3.row(0), &[2.0, -1.0, -1.0]);
        let c4 = Laplacian::cycle(4).unwrap();
        assert_eq!(c4.row(0), &[2.0, -1.0, 0.0, -1.0]);
        assert_eq!(c4.row(2), &[0.0, -1.0, 2.0, -1.0]);
        let p3 = Laplacian::line(3).unwrap();
        assert_eq!(p3.row(0), &[1.0, -1.0, 0.0]);
        assert_eq!(p3.row(1), &[-1.0, 2.0, -1.0]);
        assert_eq!(p3.row(2), &[0.0, -1.0, 1.0]);
        assert_eq!(c4.neighbours(0), vec![1, 3]);
        assert_eq!(p3.edges(), vec![[0, 1], [1, 2]]);
    }

    #[test]
    fn rows_sum_to_zero() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for l in [
            Laplacian::complete(7),
            Laplacian::cycle(9).unwrap(),
            Laplacian::random_connected(8, 4, &mut rng),
            Laplacian::random(8, 5, &mut rng),
        ] {
            for i in 0..l.len() {
                assert_eq!(l.row(i).iter().sum::<f64>(), 0.0);
                assert_eq!(l.degree(i), l.neighbours(i).len());
            }
        }
    }

    #[test]
    fn too_small_and_bad_edges_are_errors() {
        assert!(matches!(
            Laplacian::cycle(2),
            Err(GraphError::TooFewNodes { min: 3, .. })
        ));
        assert!(Laplacian::line(1).is_err());
        assert_eq!(
            Laplacian::from_edges(3, &[[0, 3]]),
            Err(GraphError::BadEdge(0, 3, 3))
        );
        assert!(Laplacian::from_edges(3, &[[1, 1]]).is_err());
    }

    #[test]
    fn random_connected_is_connected_seeded_and_sized() {
        for seed in 0..20 {
            let g = |s| Laplacian::random_connected(10, 3, &mut ChaCha8Rng::seed_from_u64(s));
            let l = g(seed);
            assert!(l.is_connected());
            assert_eq!(l.edges().len(), 9 + 3);
            assert_eq!(l, g(seed), "same seed, same graph");
        }
        // More extra edges than missing pairs: the graph becomes complete.
        let l = Laplacian::random_connected(4, 100, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(l, Laplacian::complete(4));
        let r = Laplacian::random(6, 4, &mut ChaCha8Rng::seed_from_u64(2));
        assert_eq!(r.edges().len(), 4);
    }

    #[test]
    fn delta_disk_by_hand() {
        let p = [[0.0, 0.0], [0.3, 0.0], [0.0, 0.5], [1.0, 1.0]];
        assert_eq!(delta_disk_neighbours(&p, 0, 0.5), vec![1, 2]);
        assert_eq!(delta_disk_neighbours(&p, 0, 0.3), vec![1]);
        assert_eq!(delta_disk_neighbours(&p, 3, 0.5), Vec::<usize>::new());
    }
}

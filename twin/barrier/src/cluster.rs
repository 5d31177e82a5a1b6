//! Independent clusters: union-find over the pair rows that survive pruning.
//!
//! The objective is a sum over robots and each kept row couples at most two
//! robots, so the QP splits exactly into one QP per connected component of
//! the graph whose edges are the kept pair rows.

/// Robots grouped into clusters, as compressed lists; buffers are reused.
#[derive(Clone, Debug, Default)]
pub(crate) struct Clusters {
    parent: Vec<usize>,
    size: Vec<usize>,
    /// Cluster of each robot (`usize::MAX` for robots in no cluster).
    pub of_robot: Vec<usize>,
    /// `members[start[c]..start[c + 1]]`: robots of cluster `c`, ascending.
    pub start: Vec<usize>,
    pub members: Vec<usize>,
    fill: Vec<usize>,
}

impl Clusters {
    pub(crate) fn reset(&mut self, n: usize) {
        self.parent.clear();
        self.parent.extend(0..n);
        self.size.clear();
        self.size.resize(n, 1);
    }

    fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    pub(crate) fn union(&mut self, a: usize, b: usize) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra] < self.size[rb] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb] = ra;
        self.size[ra] += self.size[rb];
    }

    /// Number the components of the robots with `include(i)` in order of
    /// their smallest robot and fill the member lists. Returns the count.
    pub(crate) fn finish(&mut self, include: impl Fn(usize) -> bool) -> usize {
        let n = self.parent.len();
        self.of_robot.clear();
        self.of_robot.resize(n, usize::MAX);
        // Reuse `size` as root -> cluster id.
        let mut count = 0;
        for i in 0..n {
            if include(i) {
                let r = self.find(i);
                self.size[r] = usize::MAX;
            }
        }
        for i in 0..n {
            if include(i) {
                let r = self.find(i);
                if self.size[r] == usize::MAX {
                    self.size[r] = count;
                    count += 1;
                }
                self.of_robot[i] = self.size[r];
            }
        }
        self.start.clear();
        self.start.resize(count + 1, 0);
        for &c in &self.of_robot {
            if c != usize::MAX {
                self.start[c + 1] += 1;
            }
        }
        for c in 0..count {
            self.start[c + 1] += self.start[c];
        }
        self.members.clear();
        self.members.resize(self.start[count], 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.start[..count]);
        for (i, &c) in self.of_robot.iter().enumerate() {
            if c != usize::MAX {
                self.members[self.fill[c]] = i;
                self.fill[c] += 1;
            }
        }
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_in_order_of_smallest_member() {
        let mut c = Clusters::default();
        c.reset(6);
        c.union(4, 1);
        c.union(5, 2);
        c.union(2, 4);
        let count = c.finish(|i| i != 3);
        assert_eq!(count, 2);
        assert_eq!(&c.members[c.start[0]..c.start[1]], &[0]);
        assert_eq!(&c.members[c.start[1]..c.start[2]], &[1, 2, 4, 5]);
        assert_eq!(c.of_robot[3], usize::MAX);
    }
}

//! The spring graph of a body: symmetric adjacency in compressed rows.
//!
//! Every spring appears in the rows of both its points with the same rest length and stiffness,
//! which is what makes the pair of spring forces equal and opposite and conserves momentum.

use glam::Vec3;

use super::RestLength;

/// One end of a spring, stored in the row of the other end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringLink {
    /// Index (within the body) of the point at the far end.
    pub other: u32,
    /// Rest length in metres.
    pub rest: f32,
    /// Stiffness in N/m (already weakened where the topology asks for it).
    pub stiffness: f32,
}

/// How a new spring gets its rest length and stiffness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringRule {
    /// The body's spring stiffness, N/m.
    pub stiffness: f32,
    /// Rest length from the distance at creation or one constant.
    pub rest_length: RestLength,
    /// Closest-points rule: scale each spring by `2 / (n_i + n_j)`, `n` being the springs a
    /// point has, so that the total spring force on a point stays about the same however many
    /// neighbours it has, and the pair stays symmetric.
    pub weaken_by_degree: bool,
}

/// A body's springs as symmetric compressed rows: the springs of point `i` are
/// `links[offsets[i]..offsets[i + 1]]`, ascending by `other`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpringGraph {
    offsets: Vec<u32>,
    links: Vec<SpringLink>,
}

/// Puts every pair in `(lower, higher)` order, drops self-pairs and duplicates, and sorts them:
/// a counting sort by the lower end (linear in the pairs: a body rebuilt every frame has hundreds
/// of thousands), then a sort of each point's few higher ends.
fn sort_pairs(pairs: &mut Vec<(u32, u32)>, point_count: usize) {
    let mut starts = vec![0u32; point_count + 1];
    for &(a, b) in pairs.iter() {
        if a != b {
            starts[a.min(b) as usize + 1] += 1;
        }
    }
    for i in 0..point_count {
        starts[i + 1] += starts[i];
    }
    let mut cursor = starts.clone();
    let mut higher = vec![0u32; starts[point_count] as usize];
    for &(a, b) in pairs.iter() {
        if a != b {
            let low = a.min(b) as usize;
            higher[cursor[low] as usize] = a.max(b);
            cursor[low] += 1;
        }
    }
    pairs.clear();
    for low in 0..point_count {
        let row = &mut higher[starts[low] as usize..starts[low + 1] as usize];
        row.sort_unstable();
        let mut last = None;
        for &b in row.iter() {
            if last != Some(b) {
                pairs.push((low as u32, b));
                last = Some(b);
            }
        }
    }
}

impl SpringGraph {
    /// A graph of `point_count` points and no springs.
    pub fn empty(point_count: usize) -> Self {
        Self {
            offsets: vec![0; point_count + 1],
            links: Vec::new(),
        }
    }

    /// Builds the graph from undirected pairs (either order, duplicates and self-pairs ignored).
    /// With [`RestLength::Initial`], a pair that also exists in `previous` keeps its rest length:
    /// a spring that survives a rebuild is the same spring, made earlier.
    pub fn from_pairs(
        positions: &[Vec3],
        pairs: &mut Vec<(u32, u32)>,
        rule: SpringRule,
        previous: Option<&SpringGraph>,
    ) -> Self {
        let n = positions.len();
        sort_pairs(pairs, n);

        let mut degree = vec![0u32; n];
        for &(a, b) in pairs.iter() {
            degree[a as usize] += 1;
            degree[b as usize] += 1;
        }
        let mut offsets = vec![0u32; n + 1];
        for i in 0..n {
            offsets[i + 1] = offsets[i] + degree[i];
        }
        let mut cursor = offsets[..n].to_vec();
        let mut links = vec![
            SpringLink {
                other: 0,
                rest: 0.0,
                stiffness: 0.0
            };
            offsets[n] as usize
        ];
        // Pairs are sorted by (a, b), so pushing both ends in this order leaves every row sorted.
        for &(a, b) in pairs.iter() {
            let rest = match rule.rest_length {
                RestLength::Constant(r) => r,
                RestLength::Initial => previous
                    .and_then(|g| g.rest_between(a, b))
                    .unwrap_or_else(|| positions[a as usize].distance(positions[b as usize])),
            };
            let stiffness = if rule.weaken_by_degree {
                rule.stiffness * 2.0 / (degree[a as usize] + degree[b as usize]) as f32
            } else {
                rule.stiffness
            };
            for (from, to) in [(a, b), (b, a)] {
                links[cursor[from as usize] as usize] = SpringLink {
                    other: to,
                    rest,
                    stiffness,
                };
                cursor[from as usize] += 1;
            }
        }
        // Rows of `b` received pairs (a, b) with a < b in ascending a, then pairs (b, c) in
        // ascending c; a < b < c, so each row is already ascending.
        Self { offsets, links }
    }

    /// Number of points.
    pub fn point_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of springs (each counted once).
    pub fn spring_count(&self) -> usize {
        self.links.len() / 2
    }

    /// Every spring once, as `[lower, higher]` point indices, in row order.
    pub fn pairs(&self) -> Vec<[u32; 2]> {
        (0..self.point_count())
            .flat_map(|i| {
                self.springs_of(i)
                    .iter()
                    .filter(move |l| l.other as usize > i)
                    .map(move |l| [i as u32, l.other])
            })
            .collect()
    }

    /// The springs of point `i`, ascending by the index of the other end.
    pub fn springs_of(&self, i: usize) -> &[SpringLink] {
        &self.links[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.offsets.capacity() * size_of::<u32>() + self.links.capacity() * size_of::<SpringLink>()
    }

    /// Rest length of the spring between `a` and `b`, if there is one.
    pub fn rest_between(&self, a: u32, b: u32) -> Option<f32> {
        if a as usize >= self.point_count() {
            return None;
        }
        let row = self.springs_of(a as usize);
        row.binary_search_by_key(&b, |l| l.other).ok().map(|k| row[k].rest)
    }

    /// Every spring once, as `(i, j, link)` with `i < j`.
    pub fn unique_springs(&self) -> impl Iterator<Item = (u32, &SpringLink)> + '_ {
        (0..self.point_count()).flat_map(move |i| {
            self.springs_of(i)
                .iter()
                .filter(move |l| l.other as usize > i)
                .map(move |l| (i as u32, l))
        })
    }

    /// Largest sum of spring stiffness at any one point divided by its mass: the quantity the
    /// explicit stability bound depends on.
    pub fn max_stiffness_per_mass(&self, masses: &[f32]) -> f32 {
        (0..self.point_count())
            .map(|i| self.springs_of(i).iter().map(|l| l.stiffness).sum::<f32>() / masses[i])
            .fold(0.0, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: SpringRule = SpringRule {
        stiffness: 10.0,
        rest_length: RestLength::Initial,
        weaken_by_degree: false,
    };

    #[test]
    fn rows_are_symmetric_sorted_and_deduplicated() {
        let pts = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let mut pairs = vec![(2, 0), (0, 1), (1, 0), (3, 3), (1, 3), (0, 2)];
        let g = SpringGraph::from_pairs(&pts, &mut pairs, RULE, None);
        assert_eq!(g.spring_count(), 3);
        let row0: Vec<u32> = g.springs_of(0).iter().map(|l| l.other).collect();
        assert_eq!(row0, vec![1, 2]);
        let row1: Vec<u32> = g.springs_of(1).iter().map(|l| l.other).collect();
        assert_eq!(row1, vec![0, 3]);
        assert_eq!(g.rest_between(1, 3), Some(2f32.sqrt()));
        assert_eq!(g.rest_between(3, 1), Some(2f32.sqrt()));
    }

    #[test]
    fn degree_weakening_is_symmetric() {
        let pts = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let mut pairs = vec![(0, 1), (0, 2), (0, 3)];
        let rule = SpringRule {
            weaken_by_degree: true,
            ..RULE
        };
        let g = SpringGraph::from_pairs(&pts, &mut pairs, rule, None);
        // n_0 = 3, n_1 = 1: 10 * 2 / 4
        assert_eq!(g.springs_of(0)[0].stiffness, 5.0);
        assert_eq!(g.springs_of(1)[0].stiffness, 5.0);
    }

    #[test]
    fn surviving_springs_keep_their_rest_length() {
        let before = vec![Vec3::ZERO, Vec3::X];
        let g0 = SpringGraph::from_pairs(&before, &mut vec![(0, 1)], RULE, None);
        let after = vec![Vec3::ZERO, Vec3::X * 3.0];
        let g1 = SpringGraph::from_pairs(&after, &mut vec![(0, 1)], RULE, Some(&g0));
        assert_eq!(g1.rest_between(0, 1), Some(1.0));
        let g2 = SpringGraph::from_pairs(&after, &mut vec![(0, 1)], RULE, None);
        assert_eq!(g2.rest_between(0, 1), Some(3.0));
    }
}

//! The spring graph of a body: symmetric adjacency in compressed rows.
//!
//! Every spring appears in the rows of both its points with the same rest length and stiffness,
//! which is what makes the pair of spring forces equal and opposite and conserves momentum.

use glam::Vec3;

use super::RestLength;
use crate::parallel::{OneThread, Workers, for_each_item};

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

/// The neighbours each point picked, in compressed rows: point `i` picked
/// `picked[starts[i]..starts[i + 1]]`, ascending, never itself. Picks are one-sided: a spring
/// joins two points when either picked the other.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Picks {
    starts: Vec<u32>,
    picked: Vec<u32>,
}

impl Picks {
    /// No points yet; [`Self::push_row`] adds them in order.
    pub fn clear(&mut self) {
        self.starts.clear();
        self.starts.push(0);
        self.picked.clear();
    }

    /// Adds the next point's picks (ascending, without itself).
    pub fn push_row(&mut self, row: &[u32]) {
        if self.starts.is_empty() {
            self.starts.push(0);
        }
        self.picked.extend_from_slice(row);
        self.starts.push(self.picked.len() as u32);
    }

    /// Undirected pairs (either order; duplicates and self-pairs ignored) as picks of
    /// `point_count` points: each pair is picked by its lower end. A counting sort by that end
    /// (linear in the pairs: a body rebuilt every frame has hundreds of thousands), then a sort of
    /// each point's few higher ends.
    pub fn from_pairs(pairs: &[(u32, u32)], point_count: usize) -> Self {
        let mut starts = vec![0u32; point_count + 1];
        for &(a, b) in pairs {
            if a != b {
                starts[a.min(b) as usize + 1] += 1;
            }
        }
        for i in 0..point_count {
            starts[i + 1] += starts[i];
        }
        let mut cursor = starts.clone();
        let mut higher = vec![0u32; starts[point_count] as usize];
        for &(a, b) in pairs {
            if a != b {
                let low = a.min(b) as usize;
                higher[cursor[low] as usize] = a.max(b);
                cursor[low] += 1;
            }
        }
        let mut picks = Self::default();
        picks.clear();
        for low in 0..point_count {
            let row = &mut higher[starts[low] as usize..starts[low + 1] as usize];
            row.sort_unstable();
            let mut last = None;
            for &b in row.iter() {
                if last != Some(b) {
                    picks.picked.push(b);
                    last = Some(b);
                }
            }
            picks.starts.push(picks.picked.len() as u32);
        }
        picks
    }

    /// Points.
    pub fn point_count(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// What point `i` picked, ascending.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.picked[self.starts[i] as usize..self.starts[i + 1] as usize]
    }

    /// For every point, the points that picked it, ascending: the same compressed rows,
    /// transposed (a counting sort that visits the pickers in order).
    fn pickers(&self) -> Self {
        let n = self.point_count();
        let mut starts = vec![0u32; n + 1];
        for &j in &self.picked {
            starts[j as usize + 1] += 1;
        }
        for j in 0..n {
            starts[j + 1] += starts[j];
        }
        let mut cursor = starts.clone();
        let mut picked = vec![0u32; self.picked.len()];
        for i in 0..n {
            for &j in self.of(i) {
                picked[cursor[j as usize] as usize] = i as u32;
                cursor[j as usize] += 1;
            }
        }
        Self { starts, picked }
    }
}

/// Calls `visit` with every element of two ascending lists once, in ascending order (an element
/// in both is visited once).
fn for_each_in_union(a: &[u32], b: &[u32], mut visit: impl FnMut(u32)) {
    let (mut x, mut y) = (0, 0);
    while x < a.len() && y < b.len() {
        let (u, v) = (a[x], b[y]);
        visit(u.min(v));
        x += (u <= v) as usize;
        y += (v <= u) as usize;
    }
    a[x..].iter().chain(&b[y..]).for_each(|&u| visit(u));
}

/// Points per parallel task when a graph is built from picks.
const POINTS_PER_TASK: usize = 512;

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
        pairs: &[(u32, u32)],
        rule: SpringRule,
        previous: Option<&SpringGraph>,
    ) -> Self {
        let picks = Picks::from_pairs(pairs, positions.len());
        Self::from_picks(positions, &picks, rule, previous, &OneThread)
    }

    /// Builds the graph from each point's picks: a spring joins `i` and `j` when either picked
    /// the other. Rest lengths as in [`Self::from_pairs`]. The rows are filled by `workers`, a
    /// few hundred points per task; the graph does not depend on how many there are.
    pub fn from_picks(
        positions: &[Vec3],
        picks: &Picks,
        rule: SpringRule,
        previous: Option<&SpringGraph>,
        workers: &dyn Workers,
    ) -> Self {
        let n = positions.len();
        assert_eq!(picks.point_count(), n, "picks for a different number of points");
        let pickers = picks.pickers();

        let mut degree = vec![0u32; n];
        let mut tasks: Vec<(usize, &mut [u32])> = degree
            .chunks_mut(POINTS_PER_TASK)
            .enumerate()
            .map(|(t, d)| (t * POINTS_PER_TASK, d))
            .collect();
        for_each_item(workers, &mut tasks, |_, (first, degrees)| {
            for (k, d) in degrees.iter_mut().enumerate() {
                let i = *first + k;
                for_each_in_union(picks.of(i), pickers.of(i), |_| *d += 1);
            }
        });
        let mut offsets = vec![0u32; n + 1];
        for i in 0..n {
            offsets[i + 1] = offsets[i] + degree[i];
        }
        let mut links = vec![
            SpringLink {
                other: 0,
                rest: 0.0,
                stiffness: 0.0
            };
            offsets[n] as usize
        ];
        let mut tasks: Vec<(usize, &mut [SpringLink])> = Vec::new();
        let mut rest_of_links = links.as_mut_slice();
        for first in (0..n).step_by(POINTS_PER_TASK) {
            let last = (first + POINTS_PER_TASK).min(n);
            let (task, rest) = rest_of_links.split_at_mut((offsets[last] - offsets[first]) as usize);
            tasks.push((first, task));
            rest_of_links = rest;
        }
        let degree = &degree;
        for_each_item(workers, &mut tasks, |_, (first, task_links)| {
            let mut slot = 0;
            for i in *first..(*first + POINTS_PER_TASK).min(n) {
                // The previous row of `i`, walked alongside the new one (both ascending).
                let mut before = match previous {
                    Some(g) if i < g.point_count() => g.springs_of(i),
                    _ => &[],
                };
                for_each_in_union(picks.of(i), pickers.of(i), |j| {
                    let (a, b) = (i.min(j as usize), i.max(j as usize));
                    let rest = match rule.rest_length {
                        RestLength::Constant(r) => r,
                        RestLength::Initial => {
                            while before.first().is_some_and(|l| l.other < j) {
                                before = &before[1..];
                            }
                            match before.first() {
                                Some(l) if l.other == j => l.rest,
                                _ => positions[a].distance(positions[b]),
                            }
                        }
                    };
                    let stiffness = if rule.weaken_by_degree {
                        rule.stiffness * 2.0 / (degree[a] + degree[b]) as f32
                    } else {
                        rule.stiffness
                    };
                    task_links[slot] = SpringLink {
                        other: j,
                        rest,
                        stiffness,
                    };
                    slot += 1;
                });
            }
        });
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
        let pairs = vec![(2, 0), (0, 1), (1, 0), (3, 3), (1, 3), (0, 2)];
        let g = SpringGraph::from_pairs(&pts, &pairs, RULE, None);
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
        let pairs = vec![(0, 1), (0, 2), (0, 3)];
        let rule = SpringRule {
            weaken_by_degree: true,
            ..RULE
        };
        let g = SpringGraph::from_pairs(&pts, &pairs, rule, None);
        // n_0 = 3, n_1 = 1: 10 * 2 / 4
        assert_eq!(g.springs_of(0)[0].stiffness, 5.0);
        assert_eq!(g.springs_of(1)[0].stiffness, 5.0);
    }

    #[test]
    fn surviving_springs_keep_their_rest_length() {
        let before = vec![Vec3::ZERO, Vec3::X];
        let g0 = SpringGraph::from_pairs(&before, &[(0, 1)], RULE, None);
        let after = vec![Vec3::ZERO, Vec3::X * 3.0];
        let g1 = SpringGraph::from_pairs(&after, &[(0, 1)], RULE, Some(&g0));
        assert_eq!(g1.rest_between(0, 1), Some(1.0));
        let g2 = SpringGraph::from_pairs(&after, &[(0, 1)], RULE, None);
        assert_eq!(g2.rest_between(0, 1), Some(3.0));
    }
}

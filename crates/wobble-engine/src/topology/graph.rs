//! The spring graph of a body: each point's spring list, the lists end to end in one array
//! (compressed sparse rows).
//!
//! Every spring appears in the lists of both its points with the same rest length and stiffness,
//! which is what makes the pair of spring forces equal and opposite and conserves momentum.

use glam::Vec3;

use super::RestLength;
use crate::parallel::{OneThread, Workers, for_each_item};

/// One end of a spring, stored in the list of the other end.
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

/// A body's springs as symmetric lists, end to end in one array: the springs of point `i` are
/// `links[offsets[i]..offsets[i + 1]]`, ascending by `other`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpringGraph {
    offsets: Vec<u32>,
    links: Vec<SpringLink>,
}

/// The neighbours each point picked, as lists end to end in one array: point `i` picked
/// `picked[starts[i]..starts[i + 1]]`, ascending, never itself. Picks are one-sided: a spring
/// joins two points when either picked the other.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Picks {
    starts: Vec<u32>,
    picked: Vec<u32>,
}

impl Picks {
    /// No points yet; [`Self::push_list`] adds them in order.
    pub fn clear(&mut self) {
        self.starts.clear();
        self.starts.push(0);
        self.picked.clear();
    }

    /// Adds the next point's picks (ascending, without itself).
    pub fn push_list(&mut self, list: &[u32]) {
        if self.starts.is_empty() {
            self.starts.push(0);
        }
        self.picked.extend_from_slice(list);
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
            let list = &mut higher[starts[low] as usize..starts[low + 1] as usize];
            list.sort_unstable();
            let mut last = None;
            for &b in list.iter() {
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

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        (self.starts.capacity() + self.picked.capacity()) * size_of::<u32>()
    }

    /// What point `i` picked, ascending.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.picked[self.starts[i] as usize..self.starts[i + 1] as usize]
    }

    /// Writes into `out`, for every point `j`, the points that picked `j` without `j` picking
    /// them, ascending: what `j`'s list holds besides its own picks. Nearest neighbours are
    /// mostly mutual, so these are few, and finding them (a look into the list of each pick) costs
    /// less than transposing every pick. The look-ups run on `workers` a few hundred points at a
    /// time; the lists are then filled by a counting sort that visits the pickers in order.
    ///
    /// With `reach`, every point's picks are known to be the first points in order of (squared
    /// distance, index) up to the squared distance `reach[j]` (what a neighbour search returns):
    /// then `i` is among `j`'s picks if nearer than that, and not if farther, and only a tie needs
    /// the look-up.
    fn one_sided_into(&self, positions: &[Vec3], reach: Option<&[f32]>, out: &mut OneSided, workers: &dyn Workers) {
        let n = self.point_count();
        let pieces = n.div_ceil(POINTS_PER_PIECE);
        out.found.resize_with(pieces, Vec::new);
        for_each_item(workers, &mut out.found[..pieces], |t, found| {
            found.clear();
            for i in t * POINTS_PER_PIECE..((t + 1) * POINTS_PER_PIECE).min(n) {
                for &j in self.of(i) {
                    let j = j as usize;
                    let mutual = match reach {
                        // The search's own arithmetic, so the same bits as it compared.
                        Some(reach) => match (positions[i] - positions[j]).length_squared().total_cmp(&reach[j]) {
                            std::cmp::Ordering::Less => true,
                            std::cmp::Ordering::Greater => false,
                            std::cmp::Ordering::Equal => self.of(j).binary_search(&(i as u32)).is_ok(),
                        },
                        None => self.of(j).binary_search(&(i as u32)).is_ok(),
                    };
                    if !mutual {
                        found.push((j as u32, i as u32));
                    }
                }
            }
        });
        let lists = &mut out.lists;
        lists.starts.clear();
        lists.starts.resize(n + 1, 0);
        for &(j, _) in out.found[..pieces].iter().flatten() {
            lists.starts[j as usize + 1] += 1;
        }
        for j in 0..n {
            lists.starts[j + 1] += lists.starts[j];
        }
        lists.picked.clear();
        lists.picked.resize(lists.starts[n] as usize, 0);
        let mut cursor = lists.starts.clone();
        for &(j, i) in out.found[..pieces].iter().flatten() {
            lists.picked[cursor[j as usize] as usize] = i;
            cursor[j as usize] += 1;
        }
    }
}

/// Scratch of [`SpringGraph::rebuild_from_picks`]: the picks that only one end of a pair made.
#[derive(Clone, Debug, Default)]
pub struct OneSided {
    /// Per piece, `(picked, picker)` for each pick its points made that was not returned.
    found: Vec<Vec<(u32, u32)>>,
    /// For every point, the points that picked it one-sidedly, ascending.
    lists: Picks,
}

impl OneSided {
    /// Finds the picks of `picks` that only one end made, and returns the lists of the graph they
    /// make: a spring wherever either end picked the other.
    ///
    /// `reach`, where the picks are those of a neighbour search, is what it returned for each
    /// point: the squared distance of its farthest pick (it makes finding the one-sided picks
    /// cheaper; the result is the same without it).
    pub fn lists<'a>(
        &'a mut self,
        positions: &'a [Vec3],
        picks: &'a Picks,
        reach: Option<&[f32]>,
        rule: SpringRule,
        workers: &dyn Workers,
    ) -> NewLists<'a> {
        assert_eq!(
            picks.point_count(),
            positions.len(),
            "picks for a different number of points"
        );
        assert!(
            reach.is_none_or(|r| r.len() == positions.len()),
            "a reach for every point"
        );
        picks.one_sided_into(positions, reach, self, workers);
        NewLists {
            positions,
            picks,
            one_sided: &self.lists,
            rule,
        }
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.found
            .iter()
            .map(|f| f.capacity() * size_of::<(u32, u32)>())
            .sum::<usize>()
            + self.lists.memory_bytes()
    }
}

/// The lists of a graph being built from picks: each point's picks and the points that picked it
/// one-sidedly, merged, with rest lengths and stiffness by the rule. Both spring layouts are
/// filled from it, so they hold the same springs.
#[derive(Clone, Copy, Debug)]
pub struct NewLists<'a> {
    positions: &'a [Vec3],
    picks: &'a Picks,
    one_sided: &'a Picks,
    rule: SpringRule,
}

impl NewLists<'_> {
    /// Points.
    pub fn point_count(&self) -> usize {
        self.positions.len()
    }

    /// Springs of point `i`.
    pub fn degree(&self, i: usize) -> u32 {
        // The two lists are disjoint: a one-sided picker is not among the point's picks.
        (self.picks.of(i).len() + self.one_sided.of(i).len()) as u32
    }

    /// Calls `visit` with each spring of point `i`, ascending by the other end. `before` is the
    /// point's list in the graph before (ascending), walked alongside for the rest lengths of the
    /// springs that survive: with [`RestLength::Initial`], a surviving spring keeps its rest
    /// length (it is the same spring, made earlier); a new one gets the points' distance.
    #[inline]
    pub fn for_each_link(&self, i: usize, mut before: &[SpringLink], mut visit: impl FnMut(SpringLink)) {
        let rule = self.rule;
        for_each_in_union(self.picks.of(i), self.one_sided.of(i), |j| {
            let (a, b) = (i.min(j as usize), i.max(j as usize));
            let rest = match rule.rest_length {
                RestLength::Constant(r) => r,
                RestLength::Initial => {
                    while before.first().is_some_and(|l| l.other < j) {
                        before = &before[1..];
                    }
                    match before.first() {
                        Some(l) if l.other == j => l.rest,
                        _ => self.positions[a].distance(self.positions[b]),
                    }
                }
            };
            let stiffness = if rule.weaken_by_degree {
                rule.stiffness * 2.0 / (self.degree(a) + self.degree(b)) as f32
            } else {
                rule.stiffness
            };
            visit(SpringLink {
                other: j,
                rest,
                stiffness,
            });
        });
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

/// Points per parallel piece when a graph is built from picks.
const POINTS_PER_PIECE: usize = 512;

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
    /// the other. Rest lengths as in [`Self::from_pairs`]. The lists are filled by `workers`, a
    /// few hundred points per piece; the graph does not depend on how many there are.
    pub fn from_picks(
        positions: &[Vec3],
        picks: &Picks,
        rule: SpringRule,
        previous: Option<&SpringGraph>,
        workers: &dyn Workers,
    ) -> Self {
        let mut graph = Self::default();
        graph.rebuild_from_picks(positions, picks, rule, previous, workers, &mut OneSided::default());
        graph
    }

    /// [`Self::from_picks`] into this graph's allocations, whatever it held (a body rebuilt every
    /// frame recycles the graph before last, so that the frame allocates nothing). `scratch` is
    /// kept between calls for the same reason.
    pub fn rebuild_from_picks(
        &mut self,
        positions: &[Vec3],
        picks: &Picks,
        rule: SpringRule,
        previous: Option<&SpringGraph>,
        workers: &dyn Workers,
        scratch: &mut OneSided,
    ) {
        let lists = scratch.lists(positions, picks, None, rule, workers);
        self.rebuild_from_lists(&lists, previous, workers);
    }

    /// Fills this graph's allocations with `lists` (on `workers`, a few hundred points per
    /// piece); `previous` is the graph before, for the rest lengths of surviving springs.
    pub fn rebuild_from_lists(&mut self, lists: &NewLists, previous: Option<&SpringGraph>, workers: &dyn Workers) {
        let n = lists.point_count();
        let offsets = &mut self.offsets;
        offsets.clear();
        offsets.resize(n + 1, 0);
        for i in 0..n {
            offsets[i + 1] = offsets[i] + lists.degree(i);
        }
        let offsets = &self.offsets;
        let unset = SpringLink {
            other: 0,
            rest: 0.0,
            stiffness: 0.0,
        };
        self.links.clear();
        self.links.resize(offsets[n] as usize, unset);
        let mut pieces: Vec<(usize, &mut [SpringLink])> = Vec::new();
        let mut rest_of_links = self.links.as_mut_slice();
        for first in (0..n).step_by(POINTS_PER_PIECE) {
            let last = (first + POINTS_PER_PIECE).min(n);
            let (piece, rest) = rest_of_links.split_at_mut((offsets[last] - offsets[first]) as usize);
            pieces.push((first, piece));
            rest_of_links = rest;
        }
        for_each_item(workers, &mut pieces, |_, (first, task_links)| {
            let mut slot = 0;
            for i in *first..(*first + POINTS_PER_PIECE).min(n) {
                let before = previous
                    .filter(|g| i < g.point_count())
                    .map_or(&[][..], |g| g.springs_of(i));
                lists.for_each_link(i, before, |link| {
                    task_links[slot] = link;
                    slot += 1;
                });
            }
        });
    }

    /// Number of points.
    pub fn point_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of springs (each counted once).
    pub fn spring_count(&self) -> usize {
        self.links.len() / 2
    }

    /// Every spring once, as `[lower, higher]` point indices, in the order of the lists.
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
        let list = self.springs_of(a as usize);
        list.binary_search_by_key(&b, |l| l.other).ok().map(|k| list[k].rest)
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

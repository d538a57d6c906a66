//! A body's springs in slices: for springs that fit no bands (a body rebuilt every frame, an
//! irregular mesh), the lists of every [`SpringSlices::SLICE`] consecutive points side by side,
//! the k-th spring of each point of a slice next to the k-th of the others (the sliced ELLPACK
//! layout of sparse matrices).
//!
//! A row of points in vector lanes then reads the k-th spring of each with one plain load per
//! field, and the other ends' positions with one gather per component, instead of walking
//! sixteen lists one spring at a time.

use super::{NewLists, SpringGraph, SpringLink};
use crate::parallel::{Workers, for_each_item};

/// Springs in slices. Slice `s` holds points `s * SLICE ..`, and its `width` (the most springs any
/// of them has) columns: the k-th spring of its point `lane` is at
/// `starts[s] + k * SLICE + lane`. A point with fewer springs has NaN rest lengths in the rest of
/// its column (as have the missing points of a last, partial slice).
#[derive(Clone, Debug, Default)]
pub struct SpringSlices {
    starts: Vec<u32>,
    other: Vec<u32>,
    rest: Vec<f32>,
    stiffness: Vec<f32>,
    points: usize,
    springs: usize,
}

/// Slices filled per parallel piece.
const SLICES_PER_PIECE: usize = 32;

impl SpringSlices {
    /// Points per slice: the widest vector's lanes (narrower vectors take a slice in parts).
    pub const SLICE: usize = 16;

    /// The graph's lists in slices, filled by `workers`.
    pub fn from_graph(graph: &SpringGraph, workers: &dyn Workers) -> Self {
        let mut slices = Self::default();
        slices.rebuild_from_graph(graph, workers);
        slices
    }

    /// [`Self::from_graph`] into these slices' allocations, whatever they held.
    pub fn rebuild_from_graph(&mut self, graph: &SpringGraph, workers: &dyn Workers) {
        self.fill(graph, workers);
    }

    /// [`Self::from_graph`] from the lists of a rebuild, into these slices' allocations;
    /// `previous` are the slices before, for the rest lengths of surviving springs.
    pub fn rebuild_from_lists(&mut self, lists: &NewLists, previous: Option<&SpringSlices>, workers: &dyn Workers) {
        self.fill(&(lists, previous), workers);
    }

    /// Lays out the lists of `source` and fills them, slice by slice on `workers`.
    fn fill(&mut self, source: &impl ListSource, workers: &dyn Workers) {
        let points = source.point_count();
        let slices = points.div_ceil(Self::SLICE);
        let Self {
            starts,
            other,
            rest,
            stiffness,
            ..
        } = self;
        starts.clear();
        starts.push(0u32);
        let mut springs = 0;
        for s in 0..slices {
            let width = Self::points_of(s, points)
                .map(|i| source.degree(i))
                .inspect(|&d| springs += d)
                .max()
                .unwrap_or(0);
            starts.push(starts[s] + (width * Self::SLICE) as u32);
        }
        let entries = starts[slices] as usize;
        other.clear();
        other.resize(entries, 0);
        rest.clear();
        rest.resize(entries, f32::NAN);
        stiffness.clear();
        stiffness.resize(entries, 0.0);
        // Split the three arrays at piece boundaries, so that each piece fills its own slices.
        let mut pieces = Vec::new();
        let (mut o, mut r, mut k) = (other.as_mut_slice(), rest.as_mut_slice(), stiffness.as_mut_slice());
        for first in (0..slices).step_by(SLICES_PER_PIECE) {
            let last = (first + SLICES_PER_PIECE).min(slices);
            let len = (starts[last] - starts[first]) as usize;
            let (o_task, o_rest) = o.split_at_mut(len);
            let (r_task, r_rest) = r.split_at_mut(len);
            let (k_task, k_rest) = k.split_at_mut(len);
            pieces.push((first..last, o_task, r_task, k_task));
            (o, r, k) = (o_rest, r_rest, k_rest);
        }
        let starts = &*starts;
        for_each_item(workers, &mut pieces, |_, (range, other, rest, stiffness)| {
            let base = starts[range.start] as usize;
            let mut scratch = Vec::new();
            for s in range.clone() {
                let start = starts[s] as usize - base;
                let width = (starts[s + 1] - starts[s]) as usize / Self::SLICE;
                // Missing springs point at the slice's first point: an index that is always
                // there, so that gathers need no mask (the NaN rest says there is no spring).
                other[start..start + width * Self::SLICE].fill((s * Self::SLICE) as u32);
                for i in Self::points_of(s, points) {
                    let mut entry = start + i % Self::SLICE;
                    source.for_each_link(i, &mut scratch, |link| {
                        assert!((link.other as usize) < points, "a spring to a point the body lacks");
                        (other[entry], rest[entry], stiffness[entry]) = (link.other, link.rest, link.stiffness);
                        entry += Self::SLICE;
                    });
                }
            }
        });
        self.points = points;
        self.springs = springs / 2;
    }

    fn points_of(slice: usize, points: usize) -> std::ops::Range<usize> {
        slice * Self::SLICE..((slice + 1) * Self::SLICE).min(points)
    }

    /// Points of the body.
    pub fn point_count(&self) -> usize {
        self.points
    }

    /// Springs (each counted once).
    pub fn spring_count(&self) -> usize {
        self.springs
    }

    /// Where slice `s`'s columns start, and how many there are.
    pub fn columns(&self, s: usize) -> (usize, usize) {
        let start = self.starts[s] as usize;
        (start, (self.starts[s + 1] as usize - start) / Self::SLICE)
    }

    /// The other end of every entry (the slice's first point where there is no spring).
    pub fn other(&self) -> &[u32] {
        &self.other
    }

    /// The rest length of every entry (NaN: no spring).
    pub fn rest(&self) -> &[f32] {
        &self.rest
    }

    /// The stiffness of every entry.
    pub fn stiffness(&self) -> &[f32] {
        &self.stiffness
    }

    /// The springs of point `i` in entry order: its list of the graph.
    pub fn links_of(&self, i: usize) -> impl Iterator<Item = SpringLink> + '_ {
        let (start, width) = self.columns(i / Self::SLICE);
        (0..width)
            .map(move |k| start + k * Self::SLICE + i % Self::SLICE)
            .filter(|&entry| !self.rest[entry].is_nan())
            .map(|entry| SpringLink {
                other: self.other[entry],
                rest: self.rest[entry],
                stiffness: self.stiffness[entry],
            })
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.starts.capacity() * size_of::<u32>()
            + self.other.capacity() * size_of::<u32>()
            + (self.rest.capacity() + self.stiffness.capacity()) * size_of::<f32>()
    }
}

/// Equal when every point has the same springs in the same order (the padding, NaN, is not
/// compared).
impl PartialEq for SpringSlices {
    fn eq(&self, other: &Self) -> bool {
        self.points == other.points
            && self.springs == other.springs
            && (0..self.points).all(|i| self.links_of(i).eq(other.links_of(i)))
    }
}

/// Rows to lay out in slices: a graph's, or those of a rebuild.
trait ListSource: Sync {
    fn point_count(&self) -> usize;
    fn degree(&self, i: usize) -> usize;
    /// Point `i`'s springs, ascending by the other end (`scratch` for the source's own use).
    fn for_each_link(&self, i: usize, scratch: &mut Vec<SpringLink>, visit: impl FnMut(SpringLink));
}

impl ListSource for SpringGraph {
    fn point_count(&self) -> usize {
        SpringGraph::point_count(self)
    }
    fn degree(&self, i: usize) -> usize {
        self.springs_of(i).len()
    }
    fn for_each_link(&self, i: usize, _: &mut Vec<SpringLink>, visit: impl FnMut(SpringLink)) {
        self.springs_of(i).iter().copied().for_each(visit)
    }
}

/// A rebuild's lists, with the slices before for the rest lengths of surviving springs.
impl ListSource for (&NewLists<'_>, Option<&SpringSlices>) {
    fn point_count(&self) -> usize {
        self.0.point_count()
    }
    fn degree(&self, i: usize) -> usize {
        self.0.degree(i) as usize
    }
    fn for_each_link(&self, i: usize, before: &mut Vec<SpringLink>, visit: impl FnMut(SpringLink)) {
        // The list before, copied out of its slice once (the walk alongside the new list reads it
        // link by link).
        before.clear();
        if let Some(previous) = self.1.filter(|p| i < p.point_count()) {
            before.extend(previous.links_of(i));
        }
        self.0.for_each_link(i, before, visit);
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::parallel::OneThread;
    use crate::topology::{RestLength, SpringRule};

    #[test]
    fn slices_give_every_point_its_row_in_order() {
        // 37 points (two full slices and a partial one), lists of uneven length.
        let positions: Vec<Vec3> = (0..37).map(|i| Vec3::new(i as f32, (i * i % 7) as f32, 0.0)).collect();
        let pairs: Vec<(u32, u32)> = (0..37u32)
            .flat_map(|i| (1..=(i % 5)).map(move |d| (i, (i + d * 3) % 37)))
            .collect();
        let rule = SpringRule {
            stiffness: 2.0,
            rest_length: RestLength::Initial,
            weaken_by_degree: true,
        };
        let graph = SpringGraph::from_pairs(&positions, &pairs, rule, None);
        let slices = SpringSlices::from_graph(&graph, &OneThread);
        assert_eq!(slices.spring_count(), graph.spring_count());
        for i in 0..37 {
            let from_slices: Vec<SpringLink> = slices.links_of(i).collect();
            assert_eq!(from_slices, graph.springs_of(i), "point {i}");
        }
        assert!(slices.other().iter().all(|&j| j < 37));
        let widest = (0..37).map(|i| graph.springs_of(i).len()).max().unwrap();
        assert_eq!(
            slices.columns(0).1.max(slices.columns(1).1).max(slices.columns(2).1),
            widest
        );
    }
}

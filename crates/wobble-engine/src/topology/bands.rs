//! A body's springs as bands: for a body whose springs join each point to the points a few fixed
//! index offsets away (a lattice numbered x fastest, a grid cloth), the springs of offset `d` are one
//! array indexed by the lower end, the way a banded (diagonal) sparse matrix is stored.
//!
//! Point `i`'s springs are then `i ± d` for every offset `d`: the neighbours of consecutive points
//! are consecutive, so a whole row of points reads its neighbours with plain vector loads instead
//! of gathers, and the topology costs one rest length per spring.

use super::{SpringGraph, SpringLink, SpringSlices};
use crate::parallel::Workers;

/// Springs in bands, with the body's per-point arrays padded by [`SpringBands::padding`] points
/// on each side, so that `i ± d` is always an index into them.
#[derive(Clone, Debug, PartialEq)]
pub struct SpringBands {
    /// Forward offsets `d > 0`, ascending.
    forward: Vec<u32>,
    /// Stiffness of each forward offset's springs (one value per offset).
    stiffness: Vec<f32>,
    /// `rest[o][padding + i]`: rest length of the spring `(i, i + forward[o])`, NaN where there
    /// is none (and in the padding).
    rest: Vec<Vec<f32>>,
    points: usize,
    padding: usize,
    springs: usize,
}

impl SpringBands {
    /// Most offsets a body may have to be stored in bands.
    pub const MAX_OFFSETS: usize = 32;
    /// Padding is a multiple of this many points, so that padded arrays keep their alignment to
    /// the widest vector.
    pub const ALIGN: usize = 16;

    /// The graph in bands, if it fits: at most [`Self::MAX_OFFSETS`] distinct offsets, one
    /// stiffness per offset, and the bands at least half filled on average (a sparser body is
    /// faster in slices).
    pub fn from_graph(graph: &SpringGraph) -> Option<Self> {
        let points = graph.point_count();
        let mut forward: Vec<(u32, f32)> = Vec::new();
        for (i, link) in graph.unique_springs() {
            let d = link.other - i;
            match forward.iter().find(|(o, _)| *o == d) {
                Some(&(_, k)) if k.to_bits() != link.stiffness.to_bits() => return None,
                Some(_) => {}
                None if forward.len() == Self::MAX_OFFSETS => return None,
                None => forward.push((d, link.stiffness)),
            }
        }
        let springs = graph.spring_count();
        if forward.is_empty() || 2 * springs < forward.len() * points {
            return None;
        }
        forward.sort_unstable_by_key(|&(d, _)| d);
        let max_offset = forward.last().map_or(0, |&(d, _)| d as usize);
        let padding = max_offset.div_ceil(Self::ALIGN) * Self::ALIGN;
        let len = Self::padded_len_for(points, padding);
        let mut rest = vec![vec![f32::NAN; len]; forward.len()];
        for (i, link) in graph.unique_springs() {
            let o = forward.partition_point(|&(d, _)| d < link.other - i);
            rest[o][padding + i as usize] = link.rest;
        }
        Some(Self {
            stiffness: forward.iter().map(|&(_, k)| k).collect(),
            forward: forward.into_iter().map(|(d, _)| d).collect(),
            rest,
            points,
            padding,
            springs,
        })
    }

    fn padded_len_for(points: usize, padding: usize) -> usize {
        padding + points.div_ceil(Self::ALIGN) * Self::ALIGN + padding
    }

    /// Points of the body.
    pub fn point_count(&self) -> usize {
        self.points
    }

    /// Springs (each counted once).
    pub fn spring_count(&self) -> usize {
        self.springs
    }

    /// Ghost points before the first point and after the last in every padded array.
    pub fn padding(&self) -> usize {
        self.padding
    }

    /// Length of a padded per-point array: padding, the points rounded up to [`Self::ALIGN`],
    /// padding.
    pub fn padded_len(&self) -> usize {
        Self::padded_len_for(self.points, self.padding)
    }

    /// Forward offsets, ascending.
    pub fn offsets(&self) -> &[u32] {
        &self.forward
    }

    /// Stiffness of offset `o`'s springs.
    pub fn stiffness(&self, o: usize) -> f32 {
        self.stiffness[o]
    }

    /// Padded rest lengths of offset `o` (NaN: no spring).
    pub fn rest(&self, o: usize) -> &[f32] {
        &self.rest[o]
    }

    /// The springs of point `i`, ascending by the other end, as its spring list gives them.
    pub fn links_of(&self, i: usize) -> impl Iterator<Item = SpringLink> + '_ {
        let at = self.padding + i;
        let backward = (0..self.forward.len()).rev().filter_map(move |o| {
            let d = self.forward[o] as usize;
            let rest = self.rest[o][at - d];
            (!rest.is_nan()).then(|| SpringLink {
                other: (i - d) as u32,
                rest,
                stiffness: self.stiffness[o],
            })
        });
        let forward = (0..self.forward.len()).filter_map(move |o| {
            let rest = self.rest[o][at];
            (!rest.is_nan()).then(|| SpringLink {
                other: (i + self.forward[o] as usize) as u32,
                rest,
                stiffness: self.stiffness[o],
            })
        });
        backward.chain(forward)
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.rest.iter().map(|r| r.capacity() * size_of::<f32>()).sum::<usize>()
            + self.forward.capacity() * size_of::<u32>()
            + self.stiffness.capacity() * size_of::<f32>()
    }
}

/// A body's springs packed for the force stage: in bands where they fit, in slices otherwise.
/// Both give every point its springs in the same order, so the forces are the same to the bit
/// whichever is used.
#[derive(Clone, Debug, PartialEq)]
pub enum PackedSprings {
    /// Slices.
    Slices(SpringSlices),
    /// Bands.
    Bands(SpringBands),
}

impl PackedSprings {
    /// Bands if the graph fits them, slices otherwise (made on `workers`).
    pub fn pack(graph: SpringGraph, workers: &dyn Workers) -> Self {
        match SpringBands::from_graph(&graph) {
            Some(bands) => PackedSprings::Bands(bands),
            None => Self::sliced(graph, workers),
        }
    }

    /// Slices, whether or not the graph would fit bands: for a graph rebuilt every frame.
    pub fn sliced(graph: SpringGraph, workers: &dyn Workers) -> Self {
        PackedSprings::Slices(SpringSlices::from_graph(&graph, workers))
    }

    /// Springs (each counted once).
    pub fn spring_count(&self) -> usize {
        match self {
            PackedSprings::Slices(slices) => slices.spring_count(),
            PackedSprings::Bands(b) => b.spring_count(),
        }
    }

    /// Padding of the body's per-point arrays (zero for rows).
    pub fn padding(&self) -> usize {
        match self {
            PackedSprings::Slices(..) => 0,
            PackedSprings::Bands(b) => b.padding(),
        }
    }

    /// The springs of point `i`, ascending by the other end.
    pub fn for_each_link(&self, i: usize, mut f: impl FnMut(SpringLink)) {
        match self {
            PackedSprings::Slices(slices) => slices.links_of(i).for_each(f),
            PackedSprings::Bands(b) => b.links_of(i).for_each(&mut f),
        }
    }

    /// Every spring once as `[lower, higher]`, in the order of the spring lists.
    pub fn pairs(&self) -> Vec<[u32; 2]> {
        let points = match self {
            PackedSprings::Slices(slices) => slices.point_count(),
            PackedSprings::Bands(b) => b.point_count(),
        };
        let mut pairs = Vec::new();
        for i in 0..points {
            self.for_each_link(i, |l| {
                if l.other as usize > i {
                    pairs.push([i as u32, l.other]);
                }
            });
        }
        pairs
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        match self {
            PackedSprings::Slices(slices) => slices.memory_bytes(),
            PackedSprings::Bands(b) => b.memory_bytes(),
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::parallel::OneThread;
    use crate::topology::{RestLength, SpringRule};

    fn lattice_graph(side: u32) -> SpringGraph {
        let idx = |x: u32, y: u32, z: u32| x + side * (y + side * z);
        let positions: Vec<Vec3> = (0..side * side * side)
            .map(|i| {
                Vec3::new(
                    (i % side) as f32,
                    ((i / side) % side) as f32,
                    (i / (side * side)) as f32,
                ) * 0.05
            })
            .collect();
        let mut pairs = Vec::new();
        for z in 0..side {
            for y in 0..side {
                for x in 0..side {
                    for (dx, dy, dz) in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 1, 1)] {
                        if x + dx < side && y + dy < side && z + dz < side {
                            pairs.push((idx(x, y, z), idx(x + dx, y + dy, z + dz)));
                        }
                    }
                }
            }
        }
        let rule = SpringRule {
            stiffness: 100.0,
            rest_length: RestLength::Initial,
            weaken_by_degree: false,
        };
        SpringGraph::from_pairs(&positions, &pairs, rule, None)
    }

    #[test]
    fn bands_give_every_point_the_rows_springs_in_row_order() {
        let graph = lattice_graph(7);
        let bands = SpringBands::from_graph(&graph).expect("a lattice fits in bands");
        assert_eq!(bands.offsets(), &[1, 7, 8, 49, 57]);
        assert!(bands.padding() >= 57 && bands.padding().is_multiple_of(SpringBands::ALIGN));
        assert_eq!(bands.spring_count(), graph.spring_count());
        for i in 0..graph.point_count() {
            let from_bands: Vec<SpringLink> = bands.links_of(i).collect();
            assert_eq!(from_bands, graph.springs_of(i), "point {i}");
        }
        assert_eq!(PackedSprings::Bands(bands).pairs(), graph.pairs());
    }

    #[test]
    fn scattered_or_mixed_springs_stay_in_rows() {
        let positions: Vec<Vec3> = (0..64).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect();
        let rule = SpringRule {
            stiffness: 1.0,
            rest_length: RestLength::Initial,
            weaken_by_degree: false,
        };
        // Every pair a different offset: more than 32 offsets.
        let scattered: Vec<(u32, u32)> = (0..40).map(|i| (0, i + 1)).collect();
        let graph = SpringGraph::from_pairs(&positions, &scattered, rule, None);
        assert!(matches!(
            PackedSprings::pack(graph, &OneThread),
            PackedSprings::Slices(..)
        ));
        // One offset, two stiffnesses.
        let weakened = SpringRule {
            weaken_by_degree: true,
            ..rule
        };
        let mut chain: Vec<(u32, u32)> = (0..63).map(|i| (i, i + 1)).collect();
        chain.push((0, 2));
        let graph = SpringGraph::from_pairs(&positions, &chain, weakened, None);
        assert!(SpringBands::from_graph(&graph).is_none());
    }
}

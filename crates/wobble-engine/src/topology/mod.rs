//! Stage 1 of the pipeline: topology, i.e. which points are joined by springs.
//!
//! The dissertation's four ways to build springs (section 4.2 and 4.6) plus explicit pairs:
//! mesh edges, closest points (rebuilt every frame, weakened by spring count), nearest neighbours
//! (rebuilt every frame) and fixed neighbours (built once, by radius or by K nearest).

mod bands;
mod graph;
mod grid;
mod layout;
mod search;
mod slices;

pub use bands::{PackedSprings, SpringBands};
pub use graph::{NewLists, OneSided, Picks, SpringGraph, SpringLink, SpringRule};
pub(crate) use grid::Carried;
pub use grid::PointGrid;
pub use layout::GridLayout;
pub use search::{MAX_RADIUS_NEIGHBOURS, MAX_RADIUS_REACH, NeighbourQuery, SearchScratch};
pub use slices::SpringSlices;

use glam::Vec3;

use crate::parallel::{OneThread, Workers, for_each_item};

/// How a body's springs are built.
#[derive(Clone, Debug, PartialEq)]
pub enum Topology {
    /// One spring per triangle edge of the body's mesh (built once).
    MeshEdges,
    /// The mesh's edges plus a bending spring across every edge shared by two triangles (between
    /// the two vertices opposite it), which gives a surface resistance to folding (built once).
    MeshBending,
    /// A spring between every pair within `radius`, rebuilt every frame, each weakened by
    /// `2 / (n_i + n_j)`.
    ClosestPoints { radius: f32 },
    /// Each point's `k` nearest, rebuilt every frame; a pair is a spring if either point picked
    /// the other.
    NearestNeighbours { k: usize },
    /// Every pair within `radius` at creation, never rebuilt.
    FixedRadius { radius: f32 },
    /// Each point's `k` nearest at creation (symmetrised), never rebuilt.
    FixedNearest { k: usize },
    /// The listed pairs of point indices.
    Explicit(Vec<(u32, u32)>),
}

impl Topology {
    /// True for the topologies rebuilt every frame.
    pub fn is_dynamic(&self) -> bool {
        matches!(
            self,
            Topology::ClosestPoints { .. } | Topology::NearestNeighbours { .. }
        )
    }

    /// The neighbour query this topology runs, if it runs one.
    pub fn query(&self) -> Option<NeighbourQuery> {
        match *self {
            Topology::ClosestPoints { radius } | Topology::FixedRadius { radius } => {
                Some(NeighbourQuery::Radius(radius))
            }
            Topology::NearestNeighbours { k } | Topology::FixedNearest { k } => Some(NeighbourQuery::Nearest(k)),
            Topology::MeshEdges | Topology::MeshBending | Topology::Explicit(_) => None,
        }
    }

    /// Whether the spring stiffness is weakened by the points' spring counts.
    pub fn weakens_by_degree(&self) -> bool {
        matches!(self, Topology::ClosestPoints { .. })
    }

    /// A short human-readable name.
    pub fn label(&self) -> String {
        match self {
            Topology::MeshEdges => "mesh edges".into(),
            Topology::MeshBending => "mesh edges and bending springs".into(),
            Topology::ClosestPoints { radius } => {
                format!("closest points (r = {radius} m, every frame)")
            }
            Topology::NearestNeighbours { k } => {
                format!("nearest neighbours (K = {k}, every frame)")
            }
            Topology::FixedRadius { radius } => format!("fixed neighbours (r = {radius} m)"),
            Topology::FixedNearest { k } => format!("fixed neighbours (K = {k})"),
            Topology::Explicit(pairs) => format!("explicit ({} pairs)", pairs.len()),
        }
    }
}

/// Where a spring's rest length comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RestLength {
    /// The distance between the points when the spring is made.
    Initial,
    /// One length for every spring of the body (the dissertation's `springRest`), metres.
    Constant(f32),
}

/// Builds a body's spring graph from its current positions.
///
/// `triangles` are used by [`Topology::MeshEdges`]; `previous` lets a rebuild keep the rest
/// lengths of springs that survive (see [`SpringGraph::from_pairs`]).
pub fn build_springs(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    topology: &Topology,
    rule: SpringRule,
    previous: Option<&SpringGraph>,
) -> SpringGraph {
    let pairs: Vec<(u32, u32)> = match topology {
        Topology::MeshEdges => mesh_edges(triangles).collect(),
        Topology::MeshBending => mesh_edges(triangles).chain(bending_pairs(triangles)).collect(),
        Topology::Explicit(pairs) => pairs.clone(),
        Topology::ClosestPoints { radius } | Topology::FixedRadius { radius } => {
            picked_pairs(positions, NeighbourQuery::Radius(*radius))
        }
        Topology::NearestNeighbours { k } | Topology::FixedNearest { k } => {
            picked_pairs(positions, NeighbourQuery::Nearest(*k))
        }
    };
    SpringGraph::from_pairs(positions, &pairs, rule, previous)
}

/// What a body whose springs are rebuilt every frame keeps from one rebuild to the next: the
/// grid and buffers (reused, not reallocated) and each point's reach, where its next search looks
/// first.
#[derive(Clone, Debug, Default)]
pub struct RebuildState {
    grid: PointGrid,
    /// Per point, the squared distance of its farthest pick at the last rebuild.
    reach: Vec<f32>,
    /// Per piece of [`POINTS_PER_PIECE`] points, the lists it picked.
    pieces: Vec<(Picks, SearchScratch)>,
    picks: Picks,
    /// The picks that only one end of a pair made.
    one_sided: OneSided,
    /// A graph no longer used (the one before the previous), whose allocations the next rebuild
    /// fills; likewise slices.
    spare: SpringGraph,
    spare_slices: SpringSlices,
}

impl RebuildState {
    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
            + self.reach.capacity() * size_of::<f32>()
            + self
                .pieces
                .iter()
                .map(|(lists, scratch)| lists.memory_bytes() + scratch.memory_bytes())
                .sum::<usize>()
            + self.picks.memory_bytes()
            + self.one_sided.memory_bytes()
            + self.spare.memory_bytes()
            + self.spare_slices.memory_bytes()
    }

    /// The lists of the rebuilt graph: the points pick their neighbours a few hundred at a time
    /// on `workers`, each starting from its reach of the last rebuild.
    fn lists<'a>(
        &'a mut self,
        positions: &'a [Vec3],
        query: NeighbourQuery,
        rule: SpringRule,
        workers: &dyn Workers,
    ) -> NewLists<'a> {
        let n = positions.len();
        self.grid.rebuild(positions, query.cell_size(positions));
        self.reach.resize(n, 0.0);
        let pieces = n.div_ceil(POINTS_PER_PIECE);
        self.pieces.resize_with(pieces, Default::default);
        let grid = &self.grid;
        let mut work: Vec<(&mut (Picks, SearchScratch), &mut [f32])> = self
            .pieces
            .iter_mut()
            .zip(self.reach.chunks_mut(POINTS_PER_PIECE))
            .collect();
        for_each_item(workers, &mut work, |piece, ((lists, scratch), reach)| {
            lists.clear();
            query.picks_into(grid, positions, piece * POINTS_PER_PIECE, reach, lists, scratch);
        });
        self.picks.clear();
        for (lists, _) in &self.pieces {
            for i in 0..lists.point_count() {
                self.picks.push_list(lists.of(i));
            }
        }
        self.one_sided
            .lists(positions, &self.picks, Some(&self.reach), rule, workers)
    }
}

/// A body's spring graph and what rebuilding it every frame takes: the neighbour query of a
/// dynamic topology (none for springs built once) and the state kept between rebuilds. The
/// per-object architectures hold one per body.
#[derive(Clone, Debug, Default)]
pub struct BodySpringGraph {
    /// The springs now.
    pub graph: SpringGraph,
    query: Option<NeighbourQuery>,
    state: RebuildState,
}

impl BodySpringGraph {
    /// `graph`, rebuilt every frame by `topology`'s query where the topology is dynamic.
    pub fn new(graph: SpringGraph, topology: &Topology) -> Self {
        Self {
            graph,
            query: topology.is_dynamic().then(|| topology.query()).flatten(),
            state: RebuildState::default(),
        }
    }

    /// Whether the springs are rebuilt every frame.
    pub fn is_dynamic(&self) -> bool {
        self.query.is_some()
    }

    /// Rebuilds the springs from `positions` on one thread ([`rebuild_springs`]) where the
    /// topology is dynamic; returns whether it did.
    pub fn rebuild(&mut self, positions: &[Vec3], rule: SpringRule) -> bool {
        let Some(query) = self.query else { return false };
        rebuild_springs(positions, query, rule, &mut self.graph, &mut self.state, &OneThread);
        true
    }
}

/// Points per parallel search piece.
const POINTS_PER_PIECE: usize = 256;

/// Rebuilds the springs of a body whose topology runs `query` every frame, from its current
/// positions: `graph` holds the springs before and receives the new ones. The points pick their
/// neighbours a few hundred at a time on `workers`, and the graph is built from the picks in
/// point order, so it is the same however many workers there are (and the same as the ECS's
/// point-by-point rebuild). The new graph fills the allocations of the one before last, which
/// `state` keeps.
pub fn rebuild_springs(
    positions: &[Vec3],
    query: NeighbourQuery,
    rule: SpringRule,
    graph: &mut SpringGraph,
    state: &mut RebuildState,
    workers: &dyn Workers,
) {
    let mut spare = std::mem::take(&mut state.spare);
    let lists = state.lists(positions, query, rule, workers);
    spare.rebuild_from_lists(&lists, Some(graph), workers);
    state.spare = std::mem::replace(graph, spare);
}

/// [`rebuild_springs`] straight into slices (the same springs, laid out for the force stage).
pub fn rebuild_sliced_springs(
    positions: &[Vec3],
    query: NeighbourQuery,
    rule: SpringRule,
    slices: &mut SpringSlices,
    state: &mut RebuildState,
    workers: &dyn Workers,
) {
    let mut spare = std::mem::take(&mut state.spare_slices);
    let lists = state.lists(positions, query, rule, workers);
    spare.rebuild_from_lists(&lists, Some(slices), workers);
    state.spare_slices = std::mem::replace(slices, spare);
}

/// Every point's picks of a neighbour query over the whole point set.
fn picked_pairs(positions: &[Vec3], query: NeighbourQuery) -> Vec<(u32, u32)> {
    let grid = query.build_grid(positions);
    let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
    let mut pairs = Vec::new();
    for i in 0..positions.len() {
        query.picks(&grid, positions, i, 0.0, &mut out, &mut scratch);
        pairs.extend(out.iter().map(|&j| (i as u32, j)));
    }
    pairs
}

/// The three edges of every triangle (shared edges appear twice; the graph removes duplicates).
fn mesh_edges(triangles: &[[u32; 3]]) -> impl Iterator<Item = (u32, u32)> + '_ {
    triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
}

/// For every edge shared by exactly two triangles, the pair of vertices opposite it.
fn bending_pairs(triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    // (edge, opposite vertex), sorted so that the triangles sharing an edge sit side by side.
    let mut flaps: Vec<((u32, u32), u32)> = triangles
        .iter()
        .flat_map(|t| [((t[0], t[1]), t[2]), ((t[1], t[2]), t[0]), ((t[2], t[0]), t[1])])
        .map(|((a, b), o)| ((a.min(b), a.max(b)), o))
        .collect();
    flaps.sort_unstable();
    flaps
        .chunk_by(|x, y| x.0 == y.0)
        .filter(|group| group.len() == 2)
        .map(|group| (group[0].1, group[1].1))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::TwoThreads;
    use proptest::prelude::*;

    /// Every point's springs in slot order (slices hold NaN where there is none, which `==` would
    /// never find equal).
    fn lists_of(slices: &SpringSlices) -> Vec<Vec<SpringLink>> {
        (0..slices.point_count())
            .map(|i| slices.links_of(i).collect())
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// A rebuild every frame (reaches kept from the frame before, one-sided picks found from
        /// them, rest lengths carried over, laid out as a graph and as slices) gives the graph
        /// that building from every pair gives, frame after frame.
        #[test]
        fn rebuilds_match_building_from_pairs(
            raw in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 40..400),
            lattice in any::<bool>(),
            k in 1usize..30,
            radius in prop::option::of(0.05f32..0.5),
            moves in prop::collection::vec((-0.05f32..0.05, -0.05f32..0.05, -0.05f32..0.05), 3),
        ) {
            // Half the cases on a lattice, whose equal distances make ties everywhere.
            let mut positions: Vec<Vec3> = raw
                .iter()
                .enumerate()
                .map(|(i, &(x, y, z))| if lattice {
                    Vec3::new((i % 7) as f32, (i / 7 % 7) as f32, (i / 49) as f32) * 0.1
                } else {
                    Vec3::new(x, y, z)
                })
                .collect();
            let (topology, query) = match radius {
                Some(r) => (Topology::FixedRadius { radius: r }, NeighbourQuery::Radius(r)),
                None => (Topology::FixedNearest { k }, NeighbourQuery::Nearest(k)),
            };
            let rule = SpringRule { stiffness: 3.0, rest_length: RestLength::Initial, weaken_by_degree: radius.is_some() };
            let mut graph = build_springs(&positions, &[], &topology, rule, None);
            let mut slices = SpringSlices::from_graph(&graph, &OneThread);
            let (mut state, mut sliced_state) = (RebuildState::default(), RebuildState::default());
            for (frame, &(dx, dy, dz)) in moves.iter().enumerate() {
                for (i, p) in positions.iter_mut().enumerate() {
                    // Every point moves differently, so neighbours change.
                    *p += Vec3::new(dx, dy, dz) * ((i * 7 + frame) % 5) as f32;
                }
                let mut pairs = Vec::new();
                let grid = query.build_grid(&positions);
                let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
                for i in 0..positions.len() {
                    query.picks(&grid, &positions, i, 0.0, &mut out, &mut scratch);
                    pairs.extend(out.iter().map(|&j| (i as u32, j)));
                }
                let expected = SpringGraph::from_pairs(&positions, &pairs, rule, Some(&graph));
                rebuild_springs(&positions, query, rule, &mut graph, &mut state, &TwoThreads);
                prop_assert_eq!(&graph, &expected, "frame {}", frame);
                rebuild_sliced_springs(&positions, query, rule, &mut slices, &mut sliced_state, &TwoThreads);
                prop_assert_eq!(lists_of(&slices), lists_of(&SpringSlices::from_graph(&expected, &OneThread)), "frame {}", frame);
            }
        }
    }

    #[test]
    fn two_triangles_get_one_bending_spring_across_their_shared_edge() {
        let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let triangles = [[0, 1, 2], [1, 3, 2]];
        let rule = SpringRule {
            stiffness: 1.0,
            rest_length: RestLength::Initial,
            weaken_by_degree: false,
        };
        let edges = build_springs(&positions, &triangles, &Topology::MeshEdges, rule, None);
        assert_eq!(edges.spring_count(), 5);
        let bending = build_springs(&positions, &triangles, &Topology::MeshBending, rule, None);
        assert_eq!(bending.spring_count(), 6);
        assert_eq!(bending.rest_between(0, 3), Some(2f32.sqrt()));
    }
}

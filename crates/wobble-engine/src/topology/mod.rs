//! Stage 1 of the pipeline: topology, i.e. which points are joined by springs.
//!
//! The dissertation's four ways to build springs (section 4.2 and 4.6) plus explicit pairs:
//! mesh edges, closest points (rebuilt every frame, weakened by spring count), nearest neighbours
//! (rebuilt every frame) and fixed neighbours (built once, by radius or by K nearest).

mod bands;
mod graph;
mod grid;
mod search;
mod slices;

pub use bands::{PackedSprings, SpringBands};
pub use graph::{Picks, SpringGraph, SpringLink, SpringRule};
pub use grid::PointGrid;
pub use search::{MAX_RADIUS_NEIGHBOURS, MAX_RADIUS_REACH, NeighbourQuery, SearchScratch};
pub use slices::SpringSlices;

use glam::Vec3;

use crate::parallel::{Workers, for_each_item};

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
    /// Per task of [`POINTS_PER_SEARCH`] points, the rows it picked.
    tasks: Vec<Picks>,
    picks: Picks,
}

/// Points per parallel search task.
const POINTS_PER_SEARCH: usize = 256;

/// Rebuilds the springs of a body whose topology runs `query` every frame, from its current
/// positions. The points pick their neighbours a few hundred at a time on `workers`, and the
/// graph is built from the picks in point order, so it is the same however many workers there
/// are (and the same as the ECS's point-by-point rebuild).
pub fn rebuild_springs(
    positions: &[Vec3],
    query: NeighbourQuery,
    rule: SpringRule,
    previous: &SpringGraph,
    state: &mut RebuildState,
    workers: &dyn Workers,
) -> SpringGraph {
    let n = positions.len();
    state.grid.rebuild(positions, query.cell_size(positions));
    state.reach.resize(n, 0.0);
    let tasks = n.div_ceil(POINTS_PER_SEARCH);
    state.tasks.resize_with(tasks, Picks::default);
    let grid = &state.grid;
    let mut work: Vec<(&mut Picks, &mut [f32])> = state
        .tasks
        .iter_mut()
        .zip(state.reach.chunks_mut(POINTS_PER_SEARCH))
        .collect();
    for_each_item(workers, &mut work, |task, (rows, reach)| {
        let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
        rows.clear();
        for (k, reach) in reach.iter_mut().enumerate() {
            *reach = query.picks(
                grid,
                positions,
                task * POINTS_PER_SEARCH + k,
                *reach,
                &mut out,
                &mut scratch,
            );
            rows.push_row(&out);
        }
    });
    state.picks.clear();
    for rows in &state.tasks {
        for i in 0..rows.point_count() {
            state.picks.push_row(rows.of(i));
        }
    }
    SpringGraph::from_picks(positions, &state.picks, rule, Some(previous), workers)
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

//! Stage 1 of the pipeline: topology, i.e. which points are joined by springs.
//!
//! The dissertation's four ways to build springs (section 4.2 and 4.6) plus explicit pairs:
//! mesh edges, closest points (rebuilt every frame, weakened by spring count), nearest neighbours
//! (rebuilt every frame) and fixed neighbours (built once, by radius or by K nearest).

mod graph;
mod grid;
mod search;

pub use graph::{SpringGraph, SpringLink, SpringRule};
pub use grid::PointGrid;
pub use search::NeighbourQuery;

use glam::Vec3;

/// How a body's springs are built.
#[derive(Clone, Debug, PartialEq)]
pub enum Topology {
    /// One spring per triangle edge of the body's mesh (built once).
    MeshEdges,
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
            Topology::MeshEdges | Topology::Explicit(_) => None,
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
    let mut pairs: Vec<(u32, u32)> = match topology {
        Topology::MeshEdges => triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .collect(),
        Topology::Explicit(pairs) => pairs.clone(),
        _ => {
            let query = topology.query().expect("search topologies have a query");
            let grid = query.build_grid(positions);
            let (mut out, mut scratch) = (Vec::new(), Vec::new());
            let mut pairs = Vec::new();
            for i in 0..positions.len() {
                query.picks(&grid, positions, i, &mut out, &mut scratch);
                pairs.extend(out.iter().map(|&j| (i as u32, j)));
            }
            pairs
        }
    };
    SpringGraph::from_pairs(positions, &mut pairs, rule, previous)
}

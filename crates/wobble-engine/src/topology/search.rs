//! Neighbour search on a [`PointGrid`]: every point within a radius, or a point's K nearest.
//!
//! Both queries order candidates by `(squared distance, index)`, so ties (a lattice is full of
//! them) are broken the same way by the grid and by the brute-force reference, and the result
//! never depends on the order in which threads run.

use glam::Vec3;

use super::grid::PointGrid;

/// Most neighbours a radius query keeps per point: the nearest ones. A body that collapses into
/// a clump would otherwise join every pair of its points, O(points²) springs.
pub const MAX_RADIUS_NEIGHBOURS: usize = 128;

/// Most points a radius may reach from each point, on average over a body: past this, each query
/// costs far more than the [`MAX_RADIUS_NEIGHBOURS`] it keeps.
pub const MAX_RADIUS_REACH: usize = 1024;

/// Which neighbours a point picks when springs are (re)built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NeighbourQuery {
    /// Every other point within this distance (inclusive), in metres; at most
    /// [`MAX_RADIUS_NEIGHBOURS`], the nearest, when more are in range.
    Radius(f32),
    /// The K nearest other points.
    Nearest(usize),
}

impl NeighbourQuery {
    /// A cell size that makes this query cheap on a point set of this shape.
    pub fn cell_size(&self, positions: &[Vec3]) -> f32 {
        match *self {
            NeighbourQuery::Radius(r) => r.max(1e-6),
            NeighbourQuery::Nearest(k) => nearest_cell_size(positions, k),
        }
    }

    /// Builds a grid suited to this query.
    pub fn build_grid(&self, positions: &[Vec3]) -> PointGrid {
        PointGrid::build(positions, self.cell_size(positions))
    }

    /// Writes the neighbours point `i` picks into `out`, ascending by index. `scratch` is reused
    /// between calls to avoid allocation.
    pub fn picks(
        &self,
        grid: &PointGrid,
        positions: &[Vec3],
        i: usize,
        out: &mut Vec<u32>,
        scratch: &mut Vec<(f32, u32)>,
    ) {
        match *self {
            NeighbourQuery::Radius(r) => within_radius(grid, positions, i, r, out, scratch),
            NeighbourQuery::Nearest(k) => k_nearest(grid, positions, i, k, out, scratch),
        }
    }

    /// The same answer computed by looking at every pair: the reference the tests hold the grid to.
    pub fn picks_brute_force(&self, positions: &[Vec3], i: usize) -> Vec<u32> {
        let p = positions[i];
        let mut all: Vec<(f32, u32)> = positions
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(j, &q)| ((q - p).length_squared(), j as u32))
            .collect();
        let mut out: Vec<u32> = match *self {
            NeighbourQuery::Radius(r) => {
                all.retain(|(d2, _)| *d2 <= r * r);
                all.sort_by(order_candidates);
                all.iter().take(MAX_RADIUS_NEIGHBOURS).map(|&(_, j)| j).collect()
            }
            NeighbourQuery::Nearest(k) => {
                all.sort_by(order_candidates);
                all.iter().take(k).map(|&(_, j)| j).collect()
            }
        };
        out.sort_unstable();
        out
    }
}

fn order_candidates(a: &(f32, u32), b: &(f32, u32)) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
}

/// The spread axes of a point set (those not flat compared with the largest) and the measure
/// (length, area or volume) they span.
fn spread_measure(positions: &[Vec3]) -> Option<(usize, f32)> {
    if positions.len() < 2 {
        return None;
    }
    let (lo, hi) = positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let extent = hi - lo;
    let largest = extent.max_element();
    if largest.is_nan() || largest <= 0.0 {
        return None;
    }
    let spread: Vec<f32> = (0..3).map(|a| extent[a]).filter(|&e| e > largest * 1e-3).collect();
    Some((spread.len(), spread.iter().product()))
}

/// Cell size for K-nearest queries: about K/2 points per cell on average, so that the first ring
/// of cells nearly always holds the answer. Flat axes (a cloth, a line) do not count towards the
/// density: a sheet's points are spread over an area, not a volume.
fn nearest_cell_size(positions: &[Vec3], k: usize) -> f32 {
    let Some((dims, measure)) = spread_measure(positions) else {
        return 1.0;
    };
    let largest = positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
    let per_point = measure / positions.len() as f32 * (k.max(1) as f32 * 0.5);
    per_point.powf(1.0 / dims as f32).max(largest * 1e-6).max(1e-6)
}

impl NeighbourQuery {
    /// Counts, over every point, the other points within `radius` (before the
    /// [`MAX_RADIUS_NEIGHBOURS`] cap), stopping as soon as the count exceeds `limit`. The work is
    /// bounded by `limit` however the points cluster, so it is a cheap way to refuse a radius
    /// that would make too many springs, or cost too much to query, before making anything.
    pub fn count_in_radius_up_to(positions: &[Vec3], radius: f32, limit: usize) -> Result<usize, usize> {
        let grid = PointGrid::build(positions, radius.max(1e-6));
        let r2 = radius * radius;
        let mut total = 0usize;
        for (i, &p) in positions.iter().enumerate() {
            let mut over = false;
            grid.for_each_candidate(p, radius, |j| {
                if !over && j as usize != i && (positions[j as usize] - p).length_squared() <= r2 {
                    total += 1;
                    over = total > limit;
                }
            });
            if over {
                return Err(total);
            }
        }
        Ok(total)
    }
}

fn within_radius(
    grid: &PointGrid,
    positions: &[Vec3],
    i: usize,
    radius: f32,
    out: &mut Vec<u32>,
    candidates: &mut Vec<(f32, u32)>,
) {
    out.clear();
    candidates.clear();
    let p = positions[i];
    let r2 = radius * radius;
    grid.for_each_candidate(p, radius, |j| {
        let d2 = (positions[j as usize] - p).length_squared();
        if j as usize != i && d2 <= r2 {
            candidates.push((d2, j));
        }
    });
    if candidates.len() > MAX_RADIUS_NEIGHBOURS {
        candidates.select_nth_unstable_by(MAX_RADIUS_NEIGHBOURS - 1, order_candidates);
        candidates.truncate(MAX_RADIUS_NEIGHBOURS);
    }
    out.extend(candidates.iter().map(|&(_, j)| j));
    out.sort_unstable();
}

fn k_nearest(
    grid: &PointGrid,
    positions: &[Vec3],
    i: usize,
    k: usize,
    out: &mut Vec<u32>,
    candidates: &mut Vec<(f32, u32)>,
) {
    out.clear();
    candidates.clear();
    if k == 0 {
        return;
    }
    let p = positions[i];
    let centre = grid.cell_of(p);
    // Cells hold about K/2 points (see `nearest_cell_size`), so a ball of one cell's size around
    // the point holds about 2 K: the K nearest are usually within it.
    let likely = grid.cell_size() * grid.cell_size();
    let mut ring = 0;
    loop {
        grid.for_each_cell_in_ring(centre, ring, |cell| {
            for &j in grid.points_in_cell(cell) {
                if j as usize != i {
                    candidates.push(((positions[j as usize] - p).length_squared(), j));
                }
            }
        });
        if grid.ring_covers_grid(centre, ring) {
            break;
        }
        if candidates.len() >= k {
            let kth = select_k_smallest(candidates, k, likely);
            // Any point not yet visited is at least `bound` away (the grid subtracts a margin for
            // rounding); a strict inequality means none of them can tie with the K-th either.
            let bound = grid.distance_beyond_ring(p, centre, ring);
            if kth < bound * bound {
                break;
            }
        }
        ring += 1;
    }
    let take = k.min(candidates.len());
    if take > 0 && take < candidates.len() {
        select_k_smallest(candidates, take, likely);
    }
    out.extend(candidates[..take].iter().map(|&(_, j)| j));
    out.sort_unstable();
}

/// Puts the `k` smallest candidates (by [`order_candidates`]) first and returns the `k`-th
/// squared distance. Candidates within `likely` (a squared distance that usually holds `k` of
/// them) are moved to the front and selected among first: when at least `k` are there, they hold
/// the answer, and the selection runs over a few dozen instead of the few hundred the cells hold.
fn select_k_smallest(candidates: &mut [(f32, u32)], k: usize, likely: f32) -> f32 {
    let mut near = 0;
    for i in 0..candidates.len() {
        if candidates[i].0 <= likely {
            candidates.swap(i, near);
            near += 1;
        }
    }
    let pool = if near >= k { &mut candidates[..near] } else { candidates };
    pool.select_nth_unstable_by(k - 1, order_candidates);
    pool[k - 1].0
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn check_against_brute_force(positions: &[Vec3], query: NeighbourQuery) {
        let grid = query.build_grid(positions);
        let (mut out, mut scratch) = (Vec::new(), Vec::new());
        for i in 0..positions.len() {
            query.picks(&grid, positions, i, &mut out, &mut scratch);
            assert_eq!(out, query.picks_brute_force(positions, i), "point {i}, {query:?}");
        }
    }

    fn lattice(n: usize, h: f32) -> Vec<Vec3> {
        let mut v = Vec::new();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    v.push(Vec3::new(x as f32, y as f32, z as f32) * h);
                }
            }
        }
        v
    }

    #[test]
    fn lattice_ties_match_brute_force() {
        let pts = lattice(6, 0.05);
        for k in [1, 6, 7, 18, 26, 48, 64] {
            check_against_brute_force(&pts, NeighbourQuery::Nearest(k));
        }
        for r in [0.05, 0.0708, 0.087, 0.1] {
            check_against_brute_force(&pts, NeighbourQuery::Radius(r));
        }
    }

    #[test]
    fn radius_queries_keep_at_most_the_nearest_128() {
        let pts = lattice(8, 0.05);
        let query = NeighbourQuery::Radius(10.0);
        check_against_brute_force(&pts, query);
        let grid = query.build_grid(&pts);
        let (mut out, mut scratch) = (Vec::new(), Vec::new());
        query.picks(&grid, &pts, 0, &mut out, &mut scratch);
        assert_eq!(out.len(), MAX_RADIUS_NEIGHBOURS);
        assert_eq!(NeighbourQuery::count_in_radius_up_to(&pts, 10.0, 1000), Err(1001));
        let within = NeighbourQuery::count_in_radius_up_to(&pts, 0.0501, usize::MAX).unwrap();
        // Each of the 3 axes has 7 adjacent pairs per line of 8, 64 lines: both ends count.
        assert_eq!(within, 2 * 3 * 7 * 64);
    }

    #[test]
    fn far_from_the_origin_matches_brute_force() {
        // Where rounding of coordinates (1e-4 at 1000 m) is larger than a relative margin.
        let pts: Vec<Vec3> = lattice(6, 0.05)
            .into_iter()
            .map(|p| p + Vec3::new(1000.0, -2000.0, 500.0))
            .collect();
        for k in [6, 18, 26] {
            check_against_brute_force(&pts, NeighbourQuery::Nearest(k));
        }
        for r in [0.05, 0.0708, 0.1] {
            check_against_brute_force(&pts, NeighbourQuery::Radius(r));
        }
    }

    #[test]
    fn k_larger_than_the_set_returns_everyone_else() {
        let pts = lattice(2, 1.0);
        let grid = NeighbourQuery::Nearest(20).build_grid(&pts);
        let (mut out, mut scratch) = (Vec::new(), Vec::new());
        NeighbourQuery::Nearest(20).picks(&grid, &pts, 0, &mut out, &mut scratch);
        assert_eq!(out, (1..8).collect::<Vec<u32>>());
    }

    #[test]
    fn flat_cloth_matches_brute_force() {
        let pts: Vec<Vec3> = (0..200)
            .map(|i| Vec3::new((i % 20) as f32 * 0.05, 1.0, (i / 20) as f32 * 0.05))
            .collect();
        check_against_brute_force(&pts, NeighbourQuery::Nearest(12));
        check_against_brute_force(&pts, NeighbourQuery::Radius(0.101));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn random_sets_match_brute_force(
            raw in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -0.3f32..0.3), 2..300),
            k in 1usize..40,
            radius in 0.01f32..0.6,
            clustered in any::<bool>(),
            offset in prop::sample::select(vec![0.0f32, 300.0, -4096.0]),
        ) {
            let pts: Vec<Vec3> = raw.iter().enumerate().map(|(i, &(x, y, z))| {
                let p = Vec3::new(x, y, z) + Vec3::splat(offset);
                // Some sets put half the points in a tight clump far from the rest.
                if clustered && i % 2 == 0 { (p - Vec3::splat(offset)) * 0.01 + Vec3::splat(5.0 + offset) } else { p }
            }).collect();
            check_against_brute_force(&pts, NeighbourQuery::Nearest(k));
            check_against_brute_force(&pts, NeighbourQuery::Radius(radius));
        }
    }
}

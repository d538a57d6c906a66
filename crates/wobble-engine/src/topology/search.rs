//! Neighbour search on a [`PointGrid`]: every point within a radius, or a point's K nearest.
//!
//! Both queries order candidates by `(squared distance, index)`, so ties (a lattice is full of
//! them) are broken the same way by the grid and by the brute-force reference, and the result
//! never depends on the order in which threads run.

use glam::Vec3;

use super::Picks;
use super::grid::PointGrid;
use crate::lanes::{self, Real, run_in_widest_lanes};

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

    /// Writes the neighbours point `i` picks into `out`, ascending by index, and returns the
    /// squared distance of the farthest one kept (0 when none). `grid` must have been built from
    /// `positions`, and they must be finite (a simulation stops at a state that is not, before
    /// it rebuilds anything).
    ///
    /// `reach_hint` is where a K-nearest search looks first: the value this call returned for
    /// the same point when the points were last searched (they have moved little since), or 0
    /// when there is none. Any hint gives the same answer; a good one makes it cheap. `scratch`
    /// is reused between calls to avoid allocation.
    pub fn picks(
        &self,
        grid: &PointGrid,
        positions: &[Vec3],
        i: usize,
        reach_hint: f32,
        out: &mut Vec<u32>,
        scratch: &mut SearchScratch,
    ) -> f32 {
        let mut reach = [reach_hint];
        run_in_widest_lanes(Picking {
            query: *self,
            grid,
            positions,
            first: i,
            reach: &mut reach,
            out,
            scratch,
            lists: None,
        });
        reach[0]
    }

    /// [`Self::picks`] for the points `first..first + reach.len()`: `reach` holds their hints
    /// and receives what each search returns, and `lists` gets each point's picks as a list. One
    /// call for many points runs all their searches in the widest vectors at once.
    pub fn picks_into(
        &self,
        grid: &PointGrid,
        positions: &[Vec3],
        first: usize,
        reach: &mut [f32],
        lists: &mut Picks,
        scratch: &mut SearchScratch,
    ) {
        let mut out = std::mem::take(&mut scratch.out);
        run_in_widest_lanes(Picking {
            query: *self,
            grid,
            positions,
            first,
            reach,
            out: &mut out,
            scratch,
            lists: Some(lists),
        });
        scratch.out = out;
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

/// Cell size for K-nearest queries: about K/8 points per cell on average, so that the cells a
/// search reads (those within about 1.05 times the K-th distance, see `HINT_SLACK`) hold not
/// many more points than that ball. Flat axes (a cloth, a line) do not count towards the
/// density: a sheet's points are spread over an area, not a volume.
fn nearest_cell_size(positions: &[Vec3], k: usize) -> f32 {
    let Some((dims, measure)) = spread_measure(positions) else {
        return 1.0;
    };
    let largest = positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
    let per_point = measure / positions.len() as f32 * (k.max(1) as f32 / 8.0);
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

/// How much farther than its previous K-th neighbour a point looks first, in squared distance:
/// 5% farther. Neighbours move little in a frame, and the next shell of a lattice (2 h against
/// √3 h) stays outside.
const HINT_SLACK: f32 = 1.1025;

/// A squared distance as an integer in the order of [`f32::total_cmp`].
fn total_order_bits(x: f32) -> u32 {
    let bits = x.to_bits();
    // Negative values count down from the sign bit, positive ones up from it.
    bits ^ ((((bits as i32) >> 31) as u32) >> 1) ^ 0x8000_0000
}

/// The squared distance a candidate key was made from.
fn key_distance(key: u64) -> f32 {
    let bits = (key >> 32) as u32;
    f32::from_bits(if bits & 0x8000_0000 != 0 {
        bits ^ 0x8000_0000
    } else {
        !bits
    })
}

/// A candidate as one integer whose order is [`order_candidates`]: the squared distance above,
/// the index below.
fn candidate_key(d2: f32, j: u32) -> u64 {
    ((total_order_bits(d2) as u64) << 32) | j as u64
}

/// Buffers a neighbour query reuses from one call to the next, so that a search allocates
/// nothing once the buffers have grown to the largest query.
#[derive(Clone, Debug, Default)]
pub struct SearchScratch {
    /// Candidate keys: a query uses the front, the rest is room left from earlier queries
    /// (neither cleared nor refilled between them).
    keys: Vec<u64>,
    /// One point's picks, on their way into lists.
    out: Vec<u32>,
}

impl SearchScratch {
    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.keys.capacity() * size_of::<u64>() + self.out.capacity() * size_of::<u32>()
    }
}

/// Searches for points `first..` one after another, in lanes `W`.
struct Picking<'a> {
    query: NeighbourQuery,
    grid: &'a PointGrid,
    positions: &'a [Vec3],
    first: usize,
    reach: &'a mut [f32],
    out: &'a mut Vec<u32>,
    scratch: &'a mut SearchScratch,
    lists: Option<&'a mut Picks>,
}

crate::lane_kernel!(Picking<'_> => (), |kernel| pick_in_lanes::<W>(kernel));

/// The search of [`Picking`], in lanes `W`.
#[inline(always)]
fn pick_in_lanes<W: Real>(kernel: Picking<'_>) {
    let Picking {
        query,
        grid,
        positions,
        first,
        reach,
        out,
        scratch,
        mut lists,
    } = kernel;
    for (k, reach) in reach.iter_mut().enumerate() {
        let i = first + k;
        *reach = match query {
            NeighbourQuery::Radius(r) => within_radius::<W>(grid, positions[i], i, r, out, scratch),
            NeighbourQuery::Nearest(k) => k_nearest::<W>(grid, positions, i, k, *reach, out, scratch),
        };
        if let Some(lists) = lists.as_deref_mut() {
            lists.push_list(out);
        }
    }
}

/// Writes the key of every point but `i` whose squared distance from `p` is at most `reach2`
/// into `scratch.keys[kept..]`, and returns where they end.
#[inline(always)]
fn collect_within<W: Real>(
    grid: &PointGrid,
    p: Vec3,
    i: usize,
    reach2: f32,
    scratch: &mut SearchScratch,
    kept: usize,
) -> usize {
    let (lo, hi) = grid.cells_within(p, reach2.max(0.0).sqrt());
    scan_rows::<W>(RowScan {
        grid,
        p,
        i: i as u32,
        reach2,
        lo,
        hi,
        scratch,
        kept,
    })
}

/// [`collect_within`] over the rows of cells `lo..=hi`.
struct RowScan<'a> {
    grid: &'a PointGrid,
    p: Vec3,
    i: u32,
    reach2: f32,
    lo: [i32; 3],
    hi: [i32; 3],
    scratch: &'a mut SearchScratch,
    kept: usize,
}

/// Each row of cells is one contiguous run of positions in cell order, read a row of lanes at a
/// time: the squared distances of a row, then the lanes within reach, one bit each, and a key
/// for each of those (most candidates are rejected without a branch of their own).
#[inline(always)]
fn scan_rows<W: Real>(scan: RowScan) -> usize {
    let RowScan {
        grid,
        p,
        i,
        reach2,
        lo,
        hi,
        scratch,
        mut kept,
    } = scan;
    let ([xs, ys, zs], points) = (grid.sorted_positions(), grid.sorted_points());
    let lanes = W::LANES;
    // Rows of lanes may run past a run's end by up to `lanes - 1`, into the grid's slack.
    assert!(
        lanes <= PointGrid::ROW_SLACK && [xs, ys, zs].iter().all(|a| a.len() >= points.len() + lanes),
        "the grid keeps a row of lanes of slack after its positions"
    );
    let (px, py, pz, within) = (W::splat(p.x), W::splat(p.y), W::splat(p.z), W::splat(reach2));
    let mut distances = [0.0f32; PointGrid::ROW_SLACK];
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            let run = grid.row_slots(lo[0], hi[0], y, z);
            if scratch.keys.len() < kept + run.len() {
                scratch.keys.resize((kept + run.len()).max(2 * scratch.keys.len()), 0);
            }
            for start in run.clone().step_by(lanes) {
                // SAFETY: `start < points.len()`, and every array holds `points.len() + lanes`.
                let (dx, dy, dz) = unsafe {
                    (
                        W::load_unchecked(xs, start) - px,
                        W::load_unchecked(ys, start) - py,
                        W::load_unchecked(zs, start) - pz,
                    )
                };
                // The same operations as `(q - p).length_squared()`, so the same bits.
                let d2 = dx * dx + dy * dy + dz * dz;
                let taken = (run.end - start).min(lanes);
                let mut near = W::bits(d2.le(within)) & lanes::first_lanes::<W>(taken);
                if near == 0 {
                    continue;
                }
                d2.store(&mut distances, 0);
                while near != 0 {
                    let lane = near.trailing_zeros() as usize;
                    near &= near - 1;
                    let j = points[start + lane];
                    scratch.keys[kept] = candidate_key(distances[lane], j);
                    kept += (j != i) as usize;
                }
            }
        }
    }
    kept
}

#[inline(always)]
fn within_radius<W: Real>(
    grid: &PointGrid,
    p: Vec3,
    i: usize,
    radius: f32,
    out: &mut Vec<u32>,
    scratch: &mut SearchScratch,
) -> f32 {
    out.clear();
    if radius.is_nan() || radius < 0.0 {
        return 0.0;
    }
    let kept = collect_within::<W>(grid, p, i, radius * radius, scratch, 0);
    let mut keys = &mut scratch.keys[..kept];
    if keys.len() > MAX_RADIUS_NEIGHBOURS {
        keys.select_nth_unstable(MAX_RADIUS_NEIGHBOURS - 1);
        keys = &mut keys[..MAX_RADIUS_NEIGHBOURS];
    }
    out.extend(keys.iter().map(|&key| key as u32));
    out.sort_unstable();
    keys.iter().copied().max().map_or(0.0, key_distance)
}

#[inline(always)]
fn k_nearest<W: Real>(
    grid: &PointGrid,
    positions: &[Vec3],
    i: usize,
    k: usize,
    reach_hint: f32,
    out: &mut Vec<u32>,
    scratch: &mut SearchScratch,
) -> f32 {
    out.clear();
    if k == 0 {
        return 0.0;
    }
    let p = positions[i];
    // First within a reach that usually holds a few more than K: the hint, or else one and a
    // half cells (cells hold about K/8 points, see `nearest_cell_size`, so a ball of that
    // radius about 1.8 K). Every point in that reach is collected, so when K or more are there
    // they are the first candidates in order, and the K nearest are among them.
    let first = if reach_hint.is_finite() && reach_hint > 0.0 {
        reach_hint * HINT_SLACK
    } else {
        (1.5 * grid.cell_size()).powi(2)
    };
    let mut reach2 = first;
    let mut kept = collect_within::<W>(grid, p, i, reach2, scratch, 0);
    // Fewer than K there: 1.5 times farther each time, until K are found; once the reach
    // touches every cell, every point (and the reach stops growing).
    while kept < k && reach2.is_finite() {
        reach2 = if grid.reach_covers_grid(p, reach2.max(0.0).sqrt()) {
            f32::INFINITY
        } else {
            (reach2 * 2.25).max(grid.cell_size() * grid.cell_size())
        };
        kept = collect_within::<W>(grid, p, i, reach2, scratch, 0);
    }
    let keys = &mut scratch.keys[..kept];
    let take = k.min(keys.len());
    if take == 0 {
        return 0.0;
    }
    if keys.len() <= MAX_RANKED {
        return key_distance(rank_picks(keys, take, out));
    }
    if take < keys.len() {
        keys.select_nth_unstable(take - 1);
    }
    let kth = keys[..take].iter().copied().max().map_or(0.0, key_distance);
    out.extend(keys[..take].iter().map(|&key| key as u32));
    out.sort_unstable();
    kth
}

/// Most candidates [`rank_picks`] takes: it compares every pair (quadratic, but without a
/// branch, in vector lanes), which beats a selection and a sort over a few dozen candidates;
/// more take those.
const MAX_RANKED: usize = 64;

/// Writes the indices of the `take` smallest of `keys` (distinct, at most [`MAX_RANKED`]) into
/// `out`, ascending, and returns the largest of those keys. Each key's rank is the number of
/// keys below it, which is where it goes: one sort by key, then one of the kept indices.
#[inline(always)]
fn rank_picks(keys: &[u64], take: usize, out: &mut Vec<u32>) -> u64 {
    let n = keys.len();
    assert!(0 < take && take <= n && n <= MAX_RANKED, "ranks {take} of {n} keys");
    if n <= MAX_RANKED / 2 && n - take <= MAX_DROPPED {
        return drop_farthest(keys, take, out);
    }
    // Above every key (a finite distance's bits are below `u32::MAX`), so the padding never
    // counts, and the compiler gets loops of one fixed length.
    let mut padded = [u64::MAX; MAX_RANKED];
    padded[..n].copy_from_slice(keys);
    let mut sorted = padded;
    if n <= MAX_RANKED / 2 {
        let front: [u64; MAX_RANKED / 2] = std::array::from_fn(|k| padded[k]);
        sorted[..MAX_RANKED / 2].copy_from_slice(&sort_distinct(front));
    } else {
        sorted = sort_distinct(padded);
    }
    let mut picked = [u32::MAX; MAX_RANKED / 2];
    out.clear();
    if take <= picked.len() {
        for (p, &key) in picked.iter_mut().zip(&sorted[..take]) {
            *p = key as u32;
        }
        out.extend_from_slice(&sort_distinct::<u32, { MAX_RANKED / 2 }>(picked)[..take]);
    } else {
        out.extend(sorted[..take].iter().map(|&key| key as u32));
        out.sort_unstable();
    }
    sorted[take - 1]
}

/// Most candidates [`drop_farthest`] removes one by one.
const MAX_DROPPED: usize = 8;

/// [`rank_picks`] when only a few candidates are too many (the search's first reach holds a few
/// more than K): the largest key is found and removed until `take` are left, then the indices
/// are sorted by rank.
#[inline(always)]
fn drop_farthest(keys: &[u64], take: usize, out: &mut Vec<u32>) -> u64 {
    const N: usize = MAX_RANKED / 2;
    // Padding below every key (a distance's bits have the top bit set once made
    // `total_order_bits` of a non-negative number), so it is never the largest.
    let mut left = [0u64; N];
    left[..keys.len()].copy_from_slice(keys);
    for _ in take..keys.len() {
        let largest = left.iter().copied().fold(0, u64::max);
        for key in &mut left {
            // Keys are distinct: this removes one.
            *key = if *key == largest { 0 } else { *key };
        }
    }
    let kth = left.iter().copied().fold(0, u64::max);
    // The indices of the keys left, padded above every index, sorted by rank.
    let mut picked = [u32::MAX; N];
    let mut kept = 0;
    for &key in &left {
        picked[kept % N] = if key != 0 { key as u32 } else { u32::MAX };
        kept += (key != 0) as usize;
    }
    out.clear();
    out.extend_from_slice(&sort_distinct(picked)[..take]);
    kth
}

/// `values` in ascending order, all of them distinct: each goes where its rank (how many are
/// below it) says, every pair compared in vector lanes.
#[inline(always)]
fn sort_distinct<T: Copy + Ord + Default, const N: usize>(values: [T; N]) -> [T; N] {
    let mut below = [0u32; N];
    for &v in &values {
        for (b, &w) in below.iter_mut().zip(&values) {
            *b += (v < w) as u32;
        }
    }
    let mut sorted = [T::default(); N];
    for (&v, &b) in values.iter().zip(&below) {
        sorted[b as usize % N] = v;
    }
    sorted
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn check_against_brute_force(positions: &[Vec3], query: NeighbourQuery) {
        let grid = query.build_grid(positions);
        let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
        for i in 0..positions.len() {
            let expected = query.picks_brute_force(positions, i);
            let reach = query.picks(&grid, positions, i, 0.0, &mut out, &mut scratch);
            assert_eq!(out, expected, "point {i}, {query:?}");
            // The answer does not depend on the hint: the point's own reach, one far too small,
            // one far too large.
            for hint in [reach, reach * 0.01, reach * 100.0 + 1.0] {
                query.picks(&grid, positions, i, hint, &mut out, &mut scratch);
                assert_eq!(out, expected, "point {i}, {query:?}, hint {hint}");
            }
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
        let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
        query.picks(&grid, &pts, 0, 0.0, &mut out, &mut scratch);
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
        let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
        NeighbourQuery::Nearest(20).picks(&grid, &pts, 0, 0.0, &mut out, &mut scratch);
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

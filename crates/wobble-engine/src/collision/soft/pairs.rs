//! Phase 4 of soft-soft contact: the touching pairs of the snapshot, and each point's list of
//! contacts as that point sees them.

use std::ops::Range;

use glam::Vec3;

use super::snapshot::Snapshot;
use crate::collision::filter::BodyPairFilter;
use crate::collision::response::{PointContact, point_contact};
use crate::lanes::{self, Integer, Real, V3};
use crate::parallel::{Workers, for_each_item};
use crate::topology::PointGrid;

/// Slots of the grid's cell order per piece of work: small enough to balance between threads,
/// large enough to cost little each.
#[cfg(not(test))]
const SLOTS_PER_PIECE: usize = 2048;
/// Small pieces in tests, so that their snapshots are split too.
#[cfg(test)]
const SLOTS_PER_PIECE: usize = 32;

/// Every point's contacts, point after point.
#[derive(Clone, Debug, Default)]
pub(super) struct ContactLists {
    /// How many contacts each snapshot point has.
    pub(super) counts: Vec<u32>,
    /// Every point's contacts (the other point's index, the contact as this point sees it), each
    /// point's in ascending order of the other point.
    pub(super) lists: Vec<(u32, PointContact)>,
    /// Where each point's contacts start in `lists` (one more entry than points).
    pub(super) starts: Vec<u32>,
    /// Scratch: the touching pairs found from each piece of the cell order (with the contact as
    /// the first point sees it), and where each point's next contact goes.
    found: Vec<Vec<(u32, u32, PointContact)>>,
    cursor: Vec<u32>,
}

impl ContactLists {
    /// Finds every point's contacts: each touching pair once (from the point that comes first in
    /// the grid's cell order), the cell order cut into pieces that `workers` share; then each
    /// pair into both points' lists, each list in ascending order of the other point (so that a
    /// point's sum does not depend on the grid). The result does not depend on the workers.
    pub(super) fn find(&mut self, snapshot: &Snapshot, filter: &BodyPairFilter, workers: &dyn Workers) {
        let slots = snapshot.points.len();
        let pieces = slots.div_ceil(SLOTS_PER_PIECE).max(1);
        self.found.resize_with(pieces, Vec::new);
        self.found.truncate(pieces);
        for_each_item(workers, &mut self.found, |piece, pairs| {
            pairs.clear();
            let first = piece * SLOTS_PER_PIECE;
            lanes::run_in_widest_lanes(PairSearch {
                snapshot,
                filter: filter.filters_any().then_some(filter),
                slots: first..(first + SLOTS_PER_PIECE).min(slots),
                found: pairs,
            });
        });
        self.fill_lists(slots);
        self.sort_lists(slots, workers);
    }

    /// Each pair into both points' lists (a counting sort by point), with the contact as that
    /// point sees it.
    fn fill_lists(&mut self, points: usize) {
        // Slices in locals: their pointers stay in registers through the loops that write them.
        let found = &self.found[..];
        self.counts.clear();
        self.counts.resize(points, 0);
        let counts = &mut self.counts[..];
        for &(a, b, _) in found.iter().flatten() {
            counts[a as usize] += 1;
            counts[b as usize] += 1;
        }
        self.starts.clear();
        self.starts.push(0);
        let mut total = 0;
        self.starts.extend(counts.iter().map(|&n| {
            total += n;
            total
        }));
        let unset = PointContact {
            normal: Vec3::ZERO,
            depth: 0.0,
        };
        self.lists.clear();
        self.lists.resize(total as usize, (0, unset));
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.starts[..points]);
        let (lists, cursor) = (&mut self.lists[..], &mut self.cursor[..]);
        for &(a, b, contact) in found.iter().flatten() {
            // The other point sees the opposite normal (`point_contact` both ways round; the
            // subtraction from zero keeps the zero components +0, as it gives them).
            let seen_by_b = PointContact {
                normal: Vec3::ZERO - contact.normal,
                depth: contact.depth,
            };
            for (i, j, contact) in [(a, b, contact), (b, a, seen_by_b)] {
                lists[cursor[i as usize] as usize] = (j, contact);
                cursor[i as usize] += 1;
            }
        }
    }

    /// Each list in ascending order of the other point, the points in pieces `workers` share.
    fn sort_lists(&mut self, points: usize, workers: &dyn Workers) {
        let starts = &self.starts;
        let mut pieces = Vec::with_capacity(points.div_ceil(SLOTS_PER_PIECE));
        let (mut rest, mut first) = (&mut self.lists[..], 0);
        while first < points {
            let end = (first + SLOTS_PER_PIECE).min(points);
            let piece = crate::parallel::split_front(&mut rest, (starts[end] - starts[first]) as usize);
            pieces.push((first..end, piece));
            first = end;
        }
        for_each_item(workers, &mut pieces, |_, (points, piece)| {
            let base = starts[points.start];
            for i in points.clone() {
                let (start, end) = ((starts[i] - base) as usize, (starts[i + 1] - base) as usize);
                if end - start > 1 {
                    piece[start..end].sort_unstable_by_key(|&(j, _)| j);
                }
            }
        });
    }
}

/// The touching pairs found from a range of slots of the grid's cell order: for each point
/// there, the points after it in the rows of cells within its reach, a row of lanes at a time.
struct PairSearch<'a> {
    snapshot: &'a Snapshot,
    /// Which bodies may touch, where some two may not (any two different ones otherwise).
    filter: Option<&'a BodyPairFilter>,
    slots: Range<usize>,
    found: &'a mut Vec<(u32, u32, PointContact)>,
}

crate::lane_kernel!(PairSearch<'_> => (), |search| find_pairs::<W>(search));

/// The snapshot's columns in the grid's cell order, which the pair search reads (copied into
/// each loop that reads them, so that their pointers stay in registers past the pushes).
#[derive(Clone, Copy)]
struct CellOrder<'a> {
    positions: [&'a [f32]; 3],
    radii: &'a [f32],
    /// Each point's body.
    bodies: &'a [u32],
    /// Each slot's snapshot index.
    points: &'a [u32],
}

/// Appends every touching pair `(i, j, contact)` (snapshot indices, the contact as `i` sees it)
/// found from the points in the search's slots. A pair touches when the bodies differ and
/// [`point_contact`]'s overlap test holds, computed here in lanes with the same operations (so
/// with the same answer, which is also the same both ways round).
#[inline(always)]
fn find_pairs<W: Real>(search: PairSearch) {
    let PairSearch {
        snapshot,
        filter,
        slots,
        found: out,
    } = search;
    // Appended to a list of its own, handed back at the end: the pieces' lists lie side by
    // side, and a length written at every pair would bounce between the threads.
    let mut found = std::mem::take(out);
    let grid = &snapshot.grid;
    let columns = CellOrder {
        positions: grid.sorted_positions(),
        radii: &snapshot.radii_in_cell_order,
        bodies: &snapshot.bodies_in_cell_order,
        points: grid.sorted_points(),
    };
    let [xs, ys, zs] = columns.positions;
    // Rows of lanes may run past a run's end by up to `lanes - 1`, into the slack.
    assert!(
        W::LANES <= PointGrid::ROW_SLACK
            && [xs, ys, zs, columns.radii]
                .iter()
                .all(|a| a.len() >= columns.points.len() + W::LANES)
            && columns.bodies.len() >= columns.points.len() + W::LANES,
        "the cell-ordered columns keep a row of lanes of slack"
    );
    // The rows of cells a cell's points search, found once per cell: the own row first.
    let reach = Reach::of(snapshot);
    let mut rows = Vec::with_capacity(9);
    let mut slot = slots.start;
    while slot < slots.end {
        let own = grid.cell_of(Vec3::new(xs[slot], ys[slot], zs[slot]));
        // (At least one slot: were a point's bin not its cell, the search would still end.)
        let cell_end = grid.cell_slots(own).end.clamp(slot + 1, slots.end);
        rows_searched_from(grid, &reach, own, &mut rows);
        for slot in slot..cell_end {
            pairs_of_slot::<W>(columns, slot, &rows, filter, &mut found);
        }
        slot = cell_end;
    }
    *out = found;
}

/// How far the points of a cell reach: into the cells next to it, or within `half` of its centre.
struct Reach {
    /// Cells are wider than the contact reach, with room for the rounding of the binning (a few
    /// ulps of a coordinate of up to `dims` cells), as the snapshot's are (`CELL_OVER_REACH`):
    /// every point a cell's points can touch is in the cells next to it, found without dividing.
    next_cells_suffice: bool,
    /// Otherwise: every point of a cell is within half a cell of its centre (a little more for
    /// the rounding) and reaches at most twice the largest radius from there.
    half: f32,
}

impl Reach {
    fn of(snapshot: &Snapshot) -> Self {
        let grid = &snapshot.grid;
        let widest = grid.dims().iter().copied().max().unwrap_or(1) as f32;
        Self {
            next_cells_suffice: 2.0 * snapshot.max_radius * (1.0 + 1e-3)
                + grid.cell_size() * widest * 8.0 * f32::EPSILON
                < grid.cell_size(),
            half: 0.5 * grid.cell_size() * (1.0 + 1e-4) + 2.0 * snapshot.max_radius,
        }
    }
}

/// The runs of slots the points of cell `own` search: the rows of cells around it from its own
/// row on (rows before it, in z then y, hold only earlier slots), its own row first.
#[inline(always)]
fn rows_searched_from(grid: &PointGrid, reach: &Reach, own: [i32; 3], rows: &mut Vec<Range<usize>>) {
    let dims = grid.dims();
    let (lo, hi) = if reach.next_cells_suffice {
        (
            own.map(|c| (c - 1).max(0)),
            std::array::from_fn(|a| (own[a] + 1).min(dims[a] - 1)),
        )
    } else {
        grid.cells_within(grid.cell_centre(own), reach.half)
    };
    rows.clear();
    for z in own[2]..=hi[2] {
        let first_y = if z == own[2] { own[1] } else { lo[1] };
        for y in first_y..=hi[1] {
            rows.push(grid.row_slots(lo[0], hi[0], y, z));
        }
    }
}

/// Appends the touching pairs of the point in `slot` with the points after it in `rows` (in
/// its own row, the first, only the slots after its own), a row of lanes at a time; with a
/// `filter`, only those of bodies it lets touch.
#[inline(always)]
fn pairs_of_slot<W: Real>(
    columns: CellOrder,
    slot: usize,
    rows: &[Range<usize>],
    filter: Option<&BodyPairFilter>,
    found: &mut Vec<(u32, u32, PointContact)>,
) {
    let CellOrder {
        positions: [xs, ys, zs],
        radii,
        bodies,
        points,
    } = columns;
    let (p, radius) = (Vec3::new(xs[slot], ys[slot], zs[slot]), radii[slot]);
    let (pw, rw, pb) = (V3::<W>::splat(p), W::splat(radius), W::Int::splat(bodies[slot]));
    let (own_index, own_slot) = (points[slot], slot);
    for (k, run) in rows.iter().enumerate() {
        let run = if k == 0 {
            run.start.max(slot + 1)..run.end
        } else {
            run.clone()
        };
        // (A plain loop: `step_by` divides to count its steps.)
        let mut start = run.start;
        while start < run.end {
            // SAFETY: `start < points.len()`, and every column holds `points.len() + lanes`.
            let (overlaps, qb) = unsafe { overlaps_in_lanes::<W>(pw, rw, columns, start) };
            let taken = (run.end - start).min(W::LANES);
            let other_body = W::and_not(overlaps, W::equal(qb, pb));
            let mut touching = W::bits(other_body) & lanes::first_lanes::<W>(taken);
            while touching != 0 {
                let lane = touching.trailing_zeros() as usize;
                touching &= touching - 1;
                let (other, slot) = (points[start + lane], start + lane);
                if filter.is_some_and(|filter| !filter.allows(bodies[own_slot], bodies[slot])) {
                    continue;
                }
                // From the columns just loaded (copies of the point's own position and radius),
                // not the point itself, which lies elsewhere in memory.
                let q = Vec3::new(xs[slot], ys[slot], zs[slot]);
                // Some: the lanes ran the same test.
                if let Some(contact) = point_contact(p, radius, q, radii[slot], own_index < other) {
                    found.push((own_index, other, contact));
                }
            }
            start += W::LANES;
        }
    }
}

/// Whether the boxes of the points in slots `start..start + lanes` of `columns` overlap the box
/// of `p` and `radius` in every lane (`point_contact`'s test: 0 < reach - |q - p| on every axis),
/// and their bodies.
///
/// # Safety
/// `start + W::LANES` is within every column.
#[inline(always)]
unsafe fn overlaps_in_lanes<W: Real>(p: V3<W>, radius: W, columns: CellOrder, start: usize) -> (W::Mask, W::Int) {
    let CellOrder {
        positions: [xs, ys, zs],
        radii,
        bodies,
        ..
    } = columns;
    // SAFETY: the caller keeps `start + lanes` within the columns.
    let (qx, qy, qz, qr, qb) = unsafe {
        (
            W::load_unchecked(xs, start),
            W::load_unchecked(ys, start),
            W::load_unchecked(zs, start),
            W::load_unchecked(radii, start),
            W::Int::load_unchecked(bodies, start),
        )
    };
    let (zero, reach) = (W::splat(0.0), radius + qr);
    let overlaps = W::and(
        W::and(zero.lt(reach - (qx - p.x).abs()), zero.lt(reach - (qy - p.y).abs())),
        zero.lt(reach - (qz - p.z).abs()),
    );
    (overlaps, qb)
}

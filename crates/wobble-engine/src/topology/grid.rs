//! A uniform grid over a set of points, filled by counting sort.
//!
//! It is the one spatial structure of the engine: neighbour search (radius and K nearest) and the
//! soft-soft broad phase both query it, so every query costs O(points nearby), never O(all points).

use glam::Vec3;

use super::GridLayout;
use crate::parallel::{Workers, for_each_item, split_front};

/// Largest number of cells per point before the grid coarsens its cells, so that a few points
/// spread far apart cannot make it allocate a huge, empty grid.
const MAX_CELLS_PER_POINT: usize = 4;

/// Per-point columns that [`PointGrid::rebuild_in_cells`] writes in the grid's cell order beside
/// the positions, each as `(one value per point, the list to write)`.
pub(crate) struct Carried<'a, const K: usize, const J: usize> {
    /// Columns of numbers.
    pub(crate) values: [(&'a [f32], &'a mut Vec<f32>); K],
    /// Columns of indices.
    pub(crate) indices: [(&'a [u32], &'a mut Vec<u32>); J],
}

/// Points binned into cubic cells. Within a cell, points keep ascending index order, so every
/// query visits candidates in an order that does not depend on threads.
#[derive(Clone, Debug, Default)]
pub struct PointGrid {
    layout: GridLayout,
    cell_start: Vec<u32>,
    sorted_points: Vec<u32>,
    /// x, y and z of `sorted_points[s]` at `s`, then [`PointGrid::ROW_SLACK`] zeros: queries read
    /// the candidates of a row of cells as one contiguous run of each, in whole rows of lanes.
    sorted_positions: [Vec<f32>; 3],
}

impl PointGrid {
    /// Zeros after the last of [`Self::sorted_positions`]: a row of vector lanes that starts at
    /// any point may be read whole.
    pub const ROW_SLACK: usize = 16;

    /// Bins `positions` into cells of at least `min_cell_size` metres (larger if the point cloud
    /// is so spread out that the grid would need more than a few cells per point).
    pub fn build(positions: &[Vec3], min_cell_size: f32) -> Self {
        let mut grid = Self::default();
        grid.rebuild(positions, min_cell_size);
        grid
    }

    /// Rebuilds in place, reusing the allocations of the previous build.
    pub fn rebuild(&mut self, positions: &[Vec3], min_cell_size: f32) {
        self.rebuild_with_density(positions, min_cell_size, MAX_CELLS_PER_POINT);
    }

    /// [`Self::rebuild`] allowing up to `max_cells_per_point` cells per point before the cells
    /// grow (more cells: fewer candidates per query over a sparse, spread-out cloud).
    pub fn rebuild_with_density(&mut self, positions: &[Vec3], min_cell_size: f32, max_cells_per_point: usize) {
        let (lo, hi) = bounds(positions);
        let extent = (hi - lo).max(Vec3::ZERO);
        let cell = if min_cell_size.is_finite() && min_cell_size > 0.0 {
            min_cell_size
        } else {
            extent.max_element().max(1.0)
        };
        let max_cells = max_cells_per_point * positions.len() + 64;
        self.layout = GridLayout::fit(lo, extent, cell, max_cells, 1.5);
        self.sort_into_cells(positions, |grid, _, p| grid.cell_index(grid.cell_of(p)));
    }

    /// Bins `positions` into a grid of `layout`, point `i` into the cell of index `cells[i]`,
    /// which must be the cell [`Self::cell_of`] gives it: for a caller that has already binned
    /// the points with the same arithmetic, so that they are not binned twice. Each `carried`
    /// column (one entry per point) is written into its list in the grid's cell order, as the
    /// positions are, with [`Self::ROW_SLACK`] zeros after it. The work is shared among
    /// `workers`: a counting sort in ranges of cells, one per worker.
    pub(crate) fn rebuild_in_cells<const K: usize, const J: usize>(
        &mut self,
        layout: GridLayout,
        positions: &[Vec3],
        cells: &[u32],
        carried: Carried<'_, K, J>,
        workers: &dyn Workers,
    ) {
        assert_eq!(positions.len(), cells.len(), "one cell per point");
        assert!(
            carried.values.iter().all(|(column, _)| column.len() == positions.len())
                && carried
                    .indices
                    .iter()
                    .all(|(column, _)| column.len() == positions.len()),
            "one carried entry per point"
        );
        let count = layout.cell_count();
        assert!(
            cells.iter().all(|&c| (c as usize) < count),
            "every cell lies in the grid"
        );
        self.layout = layout;
        let slots = self.count_in_ranges(cells, count, workers);
        self.place_in_ranges(positions, cells, carried, &slots, workers);
    }

    /// The counting half of [`Self::rebuild_in_cells`]: each range of cells counts its own
    /// points (and those before it, where its slots begin) and sums its counts into the cells'
    /// running ends. Returns each range's first cell, end cell and slot end.
    fn count_in_ranges(&mut self, cells: &[u32], count: usize, workers: &dyn Workers) -> Vec<(usize, usize, usize)> {
        let ranges = workers.members().clamp(1, count.max(1));
        let per_range = count.div_ceil(ranges).max(1);
        // (Each range clears its own starts: no serial pass over every cell.)
        self.cell_start.resize(count + 1, 0);
        let mut counted: Vec<(usize, &mut [u32], usize, usize)> = self.cell_start[..count]
            .chunks_mut(per_range)
            .enumerate()
            .map(|(r, starts)| (r * per_range, starts, 0, 0))
            .collect();
        for_each_item(workers, &mut counted, |_, (first, starts, before_range, in_range)| {
            let end = *first + starts.len();
            starts.fill(0);
            // Counted in locals: the ranges lie side by side, written from different threads.
            let (mut before, mut own) = (0, 0);
            for &c in cells {
                let c = c as usize;
                if c < *first {
                    before += 1;
                } else if c < end {
                    starts[c - *first] += 1;
                    own += 1;
                }
            }
            (*before_range, *in_range) = (before, own);
            let mut total = before as u32;
            for start in starts.iter_mut() {
                total += *start;
                *start = total;
            }
        });
        let slots: Vec<(usize, usize, usize)> = counted
            .iter()
            .map(|&(first, ref starts, before, own)| (first, first + starts.len(), before + own))
            .collect();
        drop(counted);
        slots
    }

    /// The placing half of [`Self::rebuild_in_cells`]: each range places its points, last
    /// first, each at one before its cell's running end, so that the ends become the cells'
    /// starts and the points keep ascending order within a cell.
    fn place_in_ranges<const K: usize, const J: usize>(
        &mut self,
        positions: &[Vec3],
        cells: &[u32],
        carried: Carried<'_, K, J>,
        slots: &[(usize, usize, usize)],
        workers: &dyn Workers,
    ) {
        let count = self.cell_start.len() - 1;
        let total = positions.len();
        self.cell_start[count] = total as u32;
        // Every slot is written below: the lists are only resized (`resize` writes only the
        // entries a list did not have), then given their slack.
        self.sorted_points.resize(total, 0);
        let (values, value_lists): (Vec<&[f32]>, Vec<&mut Vec<f32>>) = carried.values.into_iter().unzip();
        let (indices, index_lists): (Vec<&[u32]>, Vec<&mut Vec<u32>>) = carried.indices.into_iter().unzip();
        // The x, y and z columns first, then the carried numbers.
        let mut value_columns = with_slack(self.sorted_positions.iter_mut().chain(value_lists), total);
        let mut index_columns = with_slack(index_lists.into_iter(), total);
        // Each range's slots, from where the range before ends.
        let mut placed = Vec::with_capacity(slots.len());
        let (mut points, mut starts) = (&mut self.sorted_points[..], &mut self.cell_start[..count]);
        let mut taken = 0;
        for &(first, end, slot_end) in slots {
            let n = slot_end - taken;
            let own_points = split_front(&mut points, n);
            let own_starts = split_front(&mut starts, end - first);
            let own_values: Vec<&mut [f32]> = value_columns.iter_mut().map(|c| split_front(c, n)).collect();
            let own_indices: Vec<&mut [u32]> = index_columns.iter_mut().map(|c| split_front(c, n)).collect();
            placed.push((first, taken, own_starts, own_points, own_values, own_indices));
            taken = slot_end;
        }
        let (values, indices) = (&values, &indices);
        for_each_item(
            workers,
            &mut placed,
            |_, (first, first_slot, starts, points, value_columns, index_columns)| {
                let end = *first + starts.len();
                for (i, &c) in cells.iter().enumerate().rev() {
                    let c = c as usize;
                    if (*first..end).contains(&c) {
                        starts[c - *first] -= 1;
                        let slot = starts[c - *first] as usize - *first_slot;
                        let p = positions[i];
                        points[slot] = i as u32;
                        let [xs, ys, zs, carried @ ..] = &mut value_columns[..] else {
                            unreachable!("the x, y and z columns come first");
                        };
                        (xs[slot], ys[slot], zs[slot]) = (p.x, p.y, p.z);
                        for (column, values) in carried.iter_mut().zip(values) {
                            column[slot] = values[i];
                        }
                        for (column, indices) in index_columns.iter_mut().zip(indices) {
                            column[slot] = indices[i];
                        }
                    }
                }
            },
        );
    }

    /// The counting sort of the points into the cells `cell_of(grid, i, position)` names.
    #[inline(always)]
    fn sort_into_cells(&mut self, positions: &[Vec3], cell_of: impl Fn(&Self, usize, Vec3) -> usize) {
        let cells = self.layout.cell_count();
        // Each cell counted two entries up and the counts summed: entry c + 1 is then where cell
        // c starts, and serves as its cursor, so that after the scatter it is where c ends, which
        // is where c + 1 starts (no copy of the starts to count with).
        self.cell_start.clear();
        self.cell_start.resize(cells + 2, 0);
        for (i, &p) in positions.iter().enumerate() {
            let c = cell_of(self, i, p);
            self.cell_start[c + 2] += 1;
        }
        // The running sum in a register (adding in place would chain every cell's store to the
        // next cell's load).
        let mut total = 0;
        for start in &mut self.cell_start {
            total += *start;
            *start = total;
        }
        self.sorted_points.clear();
        self.sorted_points.resize(positions.len(), 0);
        for axis in &mut self.sorted_positions {
            axis.clear();
            axis.resize(positions.len() + Self::ROW_SLACK, 0.0);
        }
        for (i, &p) in positions.iter().enumerate() {
            let c = cell_of(self, i, p);
            let slot = self.cell_start[c + 1] as usize;
            self.sorted_points[slot] = i as u32;
            for a in 0..3 {
                self.sorted_positions[a][slot] = p[a];
            }
            self.cell_start[c + 1] += 1;
        }
        self.cell_start.truncate(cells + 1);
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        (self.cell_start.capacity() + self.sorted_points.capacity()) * size_of::<u32>()
            + self
                .sorted_positions
                .iter()
                .map(|a| a.capacity() * size_of::<f32>())
                .sum::<usize>()
    }

    /// Edge length of a cell in metres.
    pub fn cell_size(&self) -> f32 {
        self.layout.cell_size
    }

    /// Number of cells along each axis (signed, for the offsets of neighbouring cells).
    pub fn dims(&self) -> [i32; 3] {
        self.layout.dims.map(|d| d as i32)
    }

    /// Integer cell coordinates of a point, clamped into the grid ([`GridLayout::cell_of`]).
    pub fn cell_of(&self, p: Vec3) -> [i32; 3] {
        self.layout.cell_of(p).map(|c| c as i32)
    }

    fn cell_index(&self, c: [i32; 3]) -> usize {
        self.layout.index(c.map(|c| c as usize))
    }

    /// Points in one cell, ascending by index.
    pub fn points_in_cell(&self, c: [i32; 3]) -> &[u32] {
        &self.sorted_points[self.cell_slots(c)]
    }

    /// Calls `visit` for every point in the cells that a sphere of `radius` around `centre` can
    /// touch. Candidates still have to be tested by distance.
    pub fn for_each_candidate(&self, centre: Vec3, radius: f32, mut visit: impl FnMut(u32)) {
        let (lo, hi) = self.cells_within(centre, radius);
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    for &j in self.points_in_cell([x, y, z]) {
                        visit(j);
                    }
                }
            }
        }
    }

    /// The first and last cell (clamped) on each axis that a sphere of `radius` around `centre`
    /// can touch.
    pub(crate) fn cells_within(&self, centre: Vec3, radius: f32) -> ([i32; 3], [i32; 3]) {
        // Cell coordinates are monotonic in position, so a margin that covers the rounding of
        // `centre ± reach` (a few ulps of the coordinates) means no point within `radius` is missed.
        let reach = radius * (1.0 + 1e-5) + self.rounding_margin(centre);
        (
            self.cell_of(centre - Vec3::splat(reach)),
            self.cell_of(centre + Vec3::splat(reach)),
        )
    }

    /// The slots of [`Self::sorted_points`] in one cell.
    pub(crate) fn cell_slots(&self, c: [i32; 3]) -> std::ops::Range<usize> {
        let i = self.cell_index(c);
        self.cell_start[i] as usize..self.cell_start[i + 1] as usize
    }

    /// The centre of a cell.
    pub(crate) fn cell_centre(&self, c: [i32; 3]) -> Vec3 {
        self.layout.origin + (Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) + 0.5) * self.layout.cell_size
    }

    /// The slots of [`Self::sorted_points`] in the cells `first_x..=last_x` of row `(y, z)`:
    /// consecutive cells hold consecutive slots.
    pub(crate) fn row_slots(&self, first_x: i32, last_x: i32, y: i32, z: i32) -> std::ops::Range<usize> {
        self.cell_start[self.cell_index([first_x, y, z])] as usize
            ..self.cell_start[self.cell_index([last_x, y, z]) + 1] as usize
    }

    /// The points in cell order: cell after cell (x fastest, then y, then z), each cell's in
    /// ascending index order. [`Self::for_each_run`] names ranges of this slice.
    pub fn sorted_points(&self) -> &[u32] {
        &self.sorted_points
    }

    /// x, y and z of [`Self::sorted_points`], slot for slot, as they were when the grid was
    /// built, each followed by [`Self::ROW_SLACK`] zeros.
    pub fn sorted_positions(&self) -> [&[f32]; 3] {
        let [x, y, z] = &self.sorted_positions;
        [x, y, z]
    }

    /// Calls `visit(range)` with the range of [`Self::sorted_points`] in each row of cells (along
    /// x) that a sphere of `radius` around `centre` can touch: the candidates of
    /// [`Self::for_each_candidate`], as at most one contiguous run per row instead of one per cell.
    pub fn for_each_run(&self, centre: Vec3, radius: f32, mut visit: impl FnMut(std::ops::Range<usize>)) {
        let (lo, hi) = self.cells_within(centre, radius);
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let run = self.row_slots(lo[0], hi[0], y, z);
                if !run.is_empty() {
                    visit(run);
                }
            }
        }
    }

    /// An absolute distance that covers the rounding of coordinate arithmetic near `p`.
    fn rounding_margin(&self, p: Vec3) -> f32 {
        let scale = p.abs().max_element() + self.layout.origin.abs().max_element() + self.layout.cell_size;
        8.0 * f32::EPSILON * scale
    }

    /// True when a sphere of `radius` around `centre` can touch every cell of the grid.
    pub fn reach_covers_grid(&self, centre: Vec3, radius: f32) -> bool {
        let (lo, hi) = self.cells_within(centre, radius);
        let dims = self.dims();
        (0..3).all(|a| lo[a] == 0 && hi[a] == dims[a] - 1)
    }
}

fn bounds(positions: &[Vec3]) -> (Vec3, Vec3) {
    positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}

/// Each list resized to `total` entries followed by [`PointGrid::ROW_SLACK`] zeros, cut to its
/// first `total` (the entries the placing pass writes).
fn with_slack<'a, T: Copy + Default + 'a>(
    lists: impl Iterator<Item = &'a mut Vec<T>>,
    total: usize,
) -> Vec<&'a mut [T]> {
    lists
        .map(|list| {
            list.resize(total + PointGrid::ROW_SLACK, T::default());
            list[total..].fill(T::default());
            &mut list[..total]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Binning points into cells found beforehand, in ranges of cells on two threads (or
        /// one), lays the grid out exactly as binning them itself does, and carries a column
        /// into the same order.
        #[test]
        fn points_binned_in_given_cells_are_laid_out_as_binned_here(
            raw in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0u8..4), 0..300),
            cell in 0.05f32..0.8,
            two_threads in any::<bool>(),
        ) {
            // Some points repeated, so that cells hold several.
            let points: Vec<Vec3> = raw.iter().enumerate().map(|(i, &(x, y, z, copy))| {
                if copy == 0 && i > 0 { let (x, y, z, _) = raw[i / 2]; Vec3::new(x, y, z) } else { Vec3::new(x, y, z) }
            }).collect();
            let here = PointGrid::build(&points, cell);
            let cells: Vec<u32> = points.iter().map(|&p| here.cell_index(here.cell_of(p)) as u32).collect();
            let mut given = PointGrid::default();
            let workers: &dyn Workers = if two_threads { &crate::parallel::TwoThreads } else { &crate::parallel::OneThread };
            // Stale contents first, which the rebuild must not keep.
            let (numbers, mut carried) = ((0..points.len()).map(|i| i as f32).collect::<Vec<f32>>(), vec![7.0; 5]);
            given.sorted_points = vec![9; 3];
            let layout = here.layout;
            let (ids, mut carried_ids) = ((0..points.len() as u32).rev().collect::<Vec<u32>>(), vec![3; 2]);
            given.rebuild_in_cells(layout, &points, &cells, Carried { values: [(&numbers[..], &mut carried)], indices: [(&ids[..], &mut carried_ids)] }, workers);
            prop_assert_eq!(&given.cell_start, &here.cell_start);
            prop_assert_eq!(&given.sorted_points, &here.sorted_points);
            let expected: Vec<f32> = here.sorted_points.iter().map(|&i| i as f32).chain([0.0; PointGrid::ROW_SLACK]).collect();
            prop_assert_eq!(carried, expected);
            let expected: Vec<u32> = here.sorted_points.iter().map(|&i| ids[i as usize]).chain([0; PointGrid::ROW_SLACK]).collect();
            prop_assert_eq!(carried_ids, expected);
            for axis in 0..3 {
                let bits = |g: &PointGrid| g.sorted_positions[axis].iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(&given), bits(&here));
            }
        }
    }

    #[test]
    fn every_point_is_binned_once() {
        let pts: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new(i as f32 * 0.1, (i % 7) as f32, (i % 3) as f32))
            .collect();
        let grid = PointGrid::build(&pts, 0.5);
        let mut seen = vec![0; pts.len()];
        let dims = grid.dims();
        for z in 0..dims[2] {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    for &i in grid.points_in_cell([x, y, z]) {
                        seen[i as usize] += 1;
                    }
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
    }

    #[test]
    fn far_apart_points_do_not_allocate_a_huge_grid() {
        let pts = vec![Vec3::ZERO, Vec3::splat(1.0e6)];
        let grid = PointGrid::build(&pts, 0.01);
        assert!(grid.layout.cell_count() <= MAX_CELLS_PER_POINT * 2 + 64);
    }

    #[test]
    fn empty_and_single_point_sets_work() {
        let grid = PointGrid::build(&[], 1.0);
        assert_eq!(grid.sorted_points.len(), 0);
        let grid = PointGrid::build(&[Vec3::ONE], 1.0);
        assert_eq!(grid.points_in_cell(grid.cell_of(Vec3::ONE)), &[0]);
    }
}

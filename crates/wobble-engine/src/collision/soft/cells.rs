//! The cells of the region where bodies meet: which bodies each cell's neighbourhood holds (the
//! fine filter of phase 2), and the layout of the snapshot's grid (phase 3).

use glam::Vec3;

use crate::lanes::{self, Integer, Real, V3, run_in_widest_lanes};
use crate::parallel::{Workers, for_each_item};
use crate::topology::GridLayout;

/// Cells are this much wider than the contact reach (twice the largest radius), so that the
/// points a cell's points can touch lie in the cells next to it, with room for the rounding of
/// the cell arithmetic (which would otherwise add a row of cells each way).
pub(super) const CELL_OVER_REACH: f32 = 1.01;

/// A coarse grid that marks where points of two different bodies are close: the fine filter of
/// the soft-soft broad phase, for bodies whose bounds overlap (bounds alone let in every point of
/// two bodies pressed into each other's bounding boxes).
///
/// Cells are at least the contact reach (twice the largest point radius) wide, so two points in
/// contact lie in the same or in neighbouring cells; a point is near another body if the cells
/// around its own hold a point of a body other than its own. That is a superset of the points
/// with a contact, so a snapshot of those points has the same contacts and responses as one of
/// every point. Each cell keeps the lowest and the highest body index among its points; the
/// neighbourhood's are found by a minimum and a maximum over three cells along each axis in
/// turn (three passes over the cells, which vectorise, instead of 27 scattered reads per cell).
/// The body indices are kept in 16 bits while every body marked fits (a quarter of the memory
/// the passes go through with 32), in 32 from the first that does not.
#[derive(Clone, Debug, Default)]
pub struct SharedCells {
    layout: GridLayout,
    /// The cells' bodies in 16 bits, while `wide` is not in use.
    narrow: CellBodies<u16>,
    /// The cells' bodies in 32 bits, once a body past 16 bits has been marked.
    wide: CellBodies<u32>,
    is_wide: bool,
}

/// A body index as [`SharedCells`] keeps it per cell.
trait CellBody: Copy + Ord + Send + Sync + Into<u32> {
    /// No body: the lowest index of an empty cell.
    const NONE: Self;
    /// No body: the highest index of an empty cell.
    const ZERO: Self;
}

impl CellBody for u16 {
    const NONE: Self = u16::MAX;
    const ZERO: Self = 0;
}

impl CellBody for u32 {
    const NONE: Self = u32::MAX;
    const ZERO: Self = 0;
}

/// Per cell, the lowest and highest body among its points, then, after `finish`, among the
/// points of the cells around it.
#[derive(Clone, Debug, Default)]
struct CellBodies<T> {
    /// The lowest body index (`NONE` for none).
    lowest: Vec<T>,
    /// The highest (`ZERO` for none).
    highest: Vec<T>,
    /// What each pass writes: the next `lowest` and `highest`.
    next_lowest: Vec<T>,
    next_highest: Vec<T>,
}

impl<T: CellBody> CellBodies<T> {
    fn reset(&mut self, cells: usize) {
        self.lowest.clear();
        self.lowest.resize(cells, T::NONE);
        self.highest.clear();
        self.highest.resize(cells, T::ZERO);
    }

    #[inline(always)]
    fn mark(&mut self, body: T, k: usize) {
        self.lowest[k] = self.lowest[k].min(body);
        self.highest[k] = self.highest[k].max(body);
    }

    fn finish(&mut self, dims: [usize; 3], workers: &dyn Workers) {
        #[cfg(not(test))]
        const CELLS_PER_PIECE: usize = 16384;
        // Small pieces in tests, so that their grids are split too.
        #[cfg(test)]
        const CELLS_PER_PIECE: usize = 40;
        let [nx, ny, nz] = dims;
        let len = self.lowest.len();
        self.next_lowest.resize(len, T::ZERO);
        self.next_highest.resize(len, T::ZERO);
        // Along x, then y, then z: the stride between neighbours along each axis. Each pass
        // writes the next values beside the current ones, which then trade places.
        for (stride, along) in [(1, nx), (nx, ny), (nx * ny, nz)] {
            if along > 1 {
                let (lowest, highest) = (&self.lowest, &self.highest);
                let mut pieces: Vec<_> = self
                    .next_lowest
                    .chunks_mut(CELLS_PER_PIECE)
                    .zip(self.next_highest.chunks_mut(CELLS_PER_PIECE))
                    .collect();
                for_each_item(workers, &mut pieces, |piece, (next_lowest, next_highest)| {
                    let first = piece * CELLS_PER_PIECE;
                    spread_part(lowest, next_lowest, first, stride, along, T::min);
                    spread_part(highest, next_highest, first, stride, along, T::max);
                });
                std::mem::swap(&mut self.lowest, &mut self.next_lowest);
                std::mem::swap(&mut self.highest, &mut self.next_highest);
            }
        }
    }

    #[inline(always)]
    fn is_near_in(&self, body: u32, k: usize) -> bool {
        self.lowest[k].into() < body || self.highest[k].into() > body
    }
}

impl SharedCells {
    /// Most cells per point added.
    const MAX_CELLS_PER_POINT: usize = 8;

    /// Clears the grid for points within `lo..=hi` whose contacts reach at most `reach`, about
    /// `points` of them.
    pub fn reset(&mut self, lo: Vec3, hi: Vec3, reach: f32, points: usize) {
        let extent = (hi - lo).max(Vec3::ZERO);
        let cell = (reach * CELL_OVER_REACH).max(extent.max_element() / 1024.0).max(1e-6);
        self.layout = GridLayout::fit(lo, extent, cell, Self::MAX_CELLS_PER_POINT * points + 64, 1.25);
        self.narrow.reset(self.cell_count());
        self.is_wide = false;
    }

    /// The layout of the cells.
    pub(super) fn layout(&self) -> GridLayout {
        self.layout
    }

    fn cell_count(&self) -> usize {
        self.layout.cell_count()
    }

    pub(super) fn cell_of(&self, p: Vec3) -> [usize; 3] {
        self.layout.cell_of(p)
    }

    fn index(&self, c: [usize; 3]) -> usize {
        self.layout.index(c)
    }

    /// Marks a point of `body` at `position`; returns its cell.
    #[inline]
    pub fn add(&mut self, body: u32, position: Vec3) -> u32 {
        let cell = self.cell_index_of(position);
        self.mark(body, cell);
        cell
    }

    /// The index of the cell that holds `position`.
    pub(crate) fn cell_index_of(&self, position: Vec3) -> u32 {
        self.index(self.cell_of(position)) as u32
    }

    /// Appends to `out` the cell of each point `indices[k]` of `positions` (x, y and z columns):
    /// the cells [`Self::add`] would return, computed a row of lanes at a time.
    pub fn cells_of(&self, positions: [&[f32]; 3], indices: &[u32], out: &mut Vec<u32>) {
        let start = out.len();
        out.resize(start + indices.len(), 0);
        self.cells_into(positions, indices, &mut out[start..]);
    }

    /// [`Self::cells_of`] into `out`, which holds one entry per index.
    pub fn cells_into(&self, positions: [&[f32]; 3], indices: &[u32], out: &mut [u32]) {
        let len = positions.iter().map(|c| c.len()).min().unwrap_or(0);
        assert!(
            indices.iter().all(|&i| (i as usize) < len) && out.len() == indices.len(),
            "every index names a point of the columns, and has its entry"
        );
        run_in_widest_lanes(CellsOf {
            cells: self,
            positions,
            indices,
            out,
        });
    }

    /// Marks a point of `body` in `cell` (as [`Self::add`] or [`Self::cells_of`] gave it).
    #[inline]
    pub fn mark(&mut self, body: u32, cell: u32) {
        let k = cell as usize;
        match u16::try_from(body) {
            Ok(narrow) if !self.is_wide && narrow != u16::NONE => self.narrow.mark(narrow, k),
            _ => {
                if !self.is_wide {
                    self.widen();
                }
                self.wide.mark(body, k);
            }
        }
    }

    /// Moves the cells' bodies marked so far into 32 bits.
    fn widen(&mut self) {
        let (narrow, wide) = (&self.narrow, &mut self.wide);
        wide.lowest.clear();
        // An empty cell's lowest is the largest index of each width.
        wide.lowest.extend(
            narrow
                .lowest
                .iter()
                .map(|&b| if b == u16::NONE { u32::NONE } else { b.into() }),
        );
        wide.highest.clear();
        wide.highest.extend(narrow.highest.iter().map(|&b| u32::from(b)));
        self.is_wide = true;
    }

    /// After every point is added: spreads each cell's lowest and highest body to the cells
    /// around it.
    /// The cells are cut into pieces that `workers` share (the result does not depend on them).
    pub fn finish(&mut self, workers: &dyn Workers) {
        if self.is_wide {
            self.wide.finish(self.layout.dims, workers);
        } else {
            self.narrow.finish(self.layout.dims, workers);
        }
    }

    /// Whether a point of `body` in `cell` (as [`Self::add`] returned it) may touch a point of
    /// another body.
    #[inline]
    pub fn is_near_in(&self, body: u32, cell: u32) -> bool {
        if self.is_wide {
            self.wide.is_near_in(body, cell as usize)
        } else {
            self.narrow.is_near_in(body, cell as usize)
        }
    }
}

/// The cells of some points of a body, a row of lanes at a time: see [`SharedCells::cells_of`].
struct CellsOf<'a> {
    cells: &'a SharedCells,
    positions: [&'a [f32]; 3],
    indices: &'a [u32],
    out: &'a mut [u32],
}

crate::lane_kernel!(CellsOf<'_> => (), |kernel| cells_in_lanes::<W>(kernel));

/// [`SharedCells::cells_into`], a row of lanes at a time, the rest one point at a time.
#[inline(always)]
fn cells_in_lanes<W: Real>(kernel: CellsOf<'_>) {
    let CellsOf {
        cells,
        positions: [x, y, z],
        indices,
        out,
    } = kernel;
    let lanes = W::LANES;
    let mut k = 0;
    // SAFETY (both loops): `k + lanes <= indices.len()` (one lane for `f32`), and
    // `cells_of` checked every index against the columns.
    while k + lanes <= indices.len() {
        let p = unsafe {
            V3::new(
                W::gather_unchecked(x, indices, k),
                W::gather_unchecked(y, indices, k),
                W::gather_unchecked(z, indices, k),
            )
        };
        cells.cell_in_lanes(p).store(out, k);
        k += lanes;
    }
    for (k, out) in out.iter_mut().enumerate().skip(k) {
        let p = unsafe {
            V3::new(
                f32::gather_unchecked(x, indices, k),
                f32::gather_unchecked(y, indices, k),
                f32::gather_unchecked(z, indices, k),
            )
        };
        *out = cells.cell_in_lanes(p);
    }
}

impl SharedCells {
    /// `index(cell_of(p))` in lanes.
    #[inline(always)]
    pub(crate) fn cell_in_lanes<R: Real>(&self, p: V3<R>) -> R::Int {
        let GridLayout {
            origin,
            cell_size,
            dims: [nx, ny, nz],
        } = self.layout;
        let cx = cell_coordinate(p.x, origin.x, cell_size, nx);
        let cy = cell_coordinate(p.y, origin.y, cell_size, ny);
        let cz = cell_coordinate(p.z, origin.z, cell_size, nz);
        cx + R::Int::splat(nx as u32) * (cy + R::Int::splat(ny as u32) * cz)
    }
}

/// `((value - origin) / cell).max(0) as usize).min(cells - 1)` in lanes: the same division, NaN
/// and values below the grid to the first cell, past it to the last (clamped before the
/// truncation, which then takes the floor of a value in `0..=cells - 1`).
#[inline(always)]
fn cell_coordinate<R: Real>(value: R, origin: f32, cell: f32, cells: usize) -> R::Int {
    let c = (value - R::splat(origin)) / R::splat(cell);
    lanes::min(lanes::max(c, R::splat(0.0)), R::splat((cells - 1) as f32)).truncate()
}

/// Writes into `out`, the cells `first..first + out.len()`, `pick` of each cell of `values`
/// (cells laid out with `stride` between neighbours along one axis, `along` cells on that axis)
/// and its neighbours before and after on that axis.
#[inline(always)]
fn spread_part<T: Copy>(
    values: &[T],
    out: &mut [T],
    first: usize,
    stride: usize,
    along: usize,
    pick: impl Fn(T, T) -> T,
) {
    let (len, end) = (values.len(), first + out.len());
    out.copy_from_slice(&values[first..end]);
    // Whole slices shifted by one stride: the loops the compiler turns into vector min and max.
    // A cell at the start (end) of its axis has no neighbour before (after): the shifted slice
    // would reach the last (first) cell of the row before (after), so those are put back.
    let from = first.max(stride);
    if from < end {
        for (v, before) in out[from - first..].iter_mut().zip(&values[from - stride..end - stride]) {
            *v = pick(*v, *before);
        }
    }
    let to = end.min(len - stride);
    if first < to {
        for (v, after) in out[..to - first].iter_mut().zip(&values[first + stride..to + stride]) {
            *v = pick(*v, *after);
        }
    }
    let row = stride * along;
    let within = |layer: usize| layer.max(first)..(layer + stride).min(end);
    for start in (first / row * row..end).step_by(row) {
        // The first layer of this row took the last layer of the row before; the last layer
        // took the first of the row after: recompute both.
        for k in within(start) {
            out[k - first] = pick(values[k], values[k + stride]);
        }
        for k in within(start + (along - 1) * stride) {
            out[k - first] = pick(values[k], values[k - stride]);
        }
    }
}

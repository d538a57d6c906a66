//! The layout every uniform grid of the engine shares: the point grid of neighbour search and of
//! the soft-soft snapshot, the soft-soft stage's shared cells and the scene boxes' grid.

use glam::Vec3;

/// Cells along any axis at most, whatever the extent.
const MAX_CELLS_PER_AXIS: usize = 1 << 20;

/// Where a grid's cell (0, 0, 0) starts, the side of its cubic cells and how many cells it has
/// along x, y and z. Cell `[x, y, z]` has index `x + dims[0] * (y + dims[1] * z)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GridLayout {
    /// The low corner of cell (0, 0, 0).
    pub origin: Vec3,
    /// The side of a cell.
    pub cell_size: f32,
    /// Cells along x, y and z (at least 1 each).
    pub dims: [usize; 3],
}

impl GridLayout {
    /// The layout over `extent` from `origin` with cells `cell_size` wide, widened by `growth`
    /// at a time while the grid would have more than `max_cells` cells (so that a few points or
    /// boxes spread far apart cannot make a huge, empty grid).
    pub fn fit(origin: Vec3, extent: Vec3, cell_size: f32, max_cells: usize, growth: f32) -> Self {
        let mut layout = Self {
            origin,
            cell_size,
            dims: dims_for(extent, cell_size),
        };
        while layout.cell_count() > max_cells {
            layout.cell_size *= growth;
            layout.dims = dims_for(extent, layout.cell_size);
        }
        layout
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.dims.iter().product()
    }

    /// The cell that holds `p`; points outside the grid, and NaN, go to the nearest cell at its
    /// edge (below it and NaN to the first).
    #[inline]
    pub fn cell_of(&self, p: Vec3) -> [usize; 3] {
        // Truncation is the floor for the non-negative values kept (`floor` is a library call).
        let c = (p - self.origin) / self.cell_size;
        std::array::from_fn(|a| (c[a].max(0.0) as usize).min(self.dims[a] - 1))
    }

    /// The index of cell `c`.
    #[inline]
    pub fn index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }
}

/// Cells along each axis for cells `cell` wide over `extent`: one more than the extent holds
/// whole, at least 1 and at most [`MAX_CELLS_PER_AXIS`] (1 where the ratio is not finite).
fn dims_for(extent: Vec3, cell: f32) -> [usize; 3] {
    std::array::from_fn(|a| {
        let n = (extent[a] / cell).floor();
        if n.is_finite() {
            (n as i64 + 1).clamp(1, MAX_CELLS_PER_AXIS as i64) as usize
        } else {
            1
        }
    })
}

//! A heightfield's cells as the way to its triangles: the cells a query box covers follow from
//! its corners by a division, so a point finds the triangles near it without walking a tree.
//!
//! The triangles are stored row by row along x, rows along z, two to a cell, so that going
//! through a box's cells row by row gives them in ascending order, as the tree's walk does.

use glam::{Vec2, Vec3, Vec3A};

use super::tree::meets;

/// Cells (a fraction of one) added on each side of a query's range, and more for a query far
/// from the grid's corner (eight [`f32::EPSILON`] of its distance in cells), so that the
/// rounding of the corners' coordinates and of the division leaves out no cell whose triangles'
/// boxes meet the query, however long the grid; each triangle of the range is then tested
/// against the query by its own box.
const RANGE_SLACK: f32 = 0.01;

/// A heightfield's grid of cells over its triangles' boxes.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightCells {
    /// The heights the heightfield was built from, row by row.
    heights: Vec<f32>,
    /// The lowest x and z of cell (0, 0).
    origin: Vec2,
    /// A cell's side along x and along z.
    spacing: Vec2,
    /// Cells along x (a row) and along z (the rows).
    cells: [u32; 2],
    /// Half the mesh's thickness, by which every triangle's box is wider than its triangle.
    half_thickness: f32,
    /// Each triangle's box (lowest and highest corner), in the stored order.
    boxes: Vec<(Vec3A, Vec3A)>,
    /// The box that holds every triangle's.
    bounds: (Vec3, Vec3),
}

impl HeightCells {
    /// The cells of a heightfield of `heights` with `cells` cells along x and z, the lowest
    /// corner of cell (0, 0) at `origin` (x, z), `spacing` apart, whose triangles (two a cell,
    /// row by row) have the boxes `boxes`, each widened by `half_thickness`.
    pub fn new(
        heights: &[f32],
        origin: Vec2,
        spacing: Vec2,
        cells: [u32; 2],
        half_thickness: f32,
        boxes: &[(Vec3, Vec3)],
    ) -> Self {
        debug_assert_eq!(boxes.len() as u64, 2 * cells[0] as u64 * cells[1] as u64);
        let bounds = boxes
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &(box_lo, box_hi)| {
                (lo.min(box_lo), hi.max(box_hi))
            });
        Self {
            heights: heights.to_vec(),
            origin,
            spacing,
            cells,
            half_thickness,
            boxes: boxes.iter().map(|&(lo, hi)| (lo.into(), hi.into())).collect(),
            bounds,
        }
    }

    /// The triangles (by their stored index) whose boxes meet `lo..=hi`, in ascending order,
    /// from triangle `first` on.
    #[inline(always)]
    pub fn meeting(&self, lo: Vec3, hi: Vec3, first: u32) -> CellMeeting<'_> {
        let (lo, hi): (Vec3A, Vec3A) = (lo.into(), hi.into());
        let mut walk = CellMeeting {
            boxes: &self.boxes,
            lo,
            hi,
            row_cells: self.cells[0],
            columns: (0, 0),
            rows: (1, 0),
            next: 0,
            row_end: 0,
            first,
        };
        if meets((self.bounds.0.into(), self.bounds.1.into()), lo, hi) {
            let range = |axis: usize, lo: f32, hi: f32| {
                let reach = |at: f32, side: f32| {
                    let cells = (at - self.origin[axis] + side * self.half_thickness) / self.spacing[axis];
                    let slack = RANGE_SLACK + cells.abs() * 8.0 * f32::EPSILON;
                    // Clamped as integers (`as` saturates, and truncates toward zero: the
                    // floor of a value no less than zero), exact however many cells.
                    ((cells + side * slack).max(0.0) as u32).min(self.cells[axis] - 1)
                };
                (reach(lo, -1.0), reach(hi, 1.0))
            };
            walk.columns = range(0, lo.x, hi.x);
            walk.rows = range(1, lo.z, hi.z);
            walk.rows.0 = walk.rows.0.max(first / 2 / self.cells[0]);
            if walk.rows.0 <= walk.rows.1 {
                walk.start_row(walk.rows.0);
            }
        }
        walk
    }

    /// The box of the triangle stored `t`-th.
    #[inline(always)]
    pub fn triangle_box(&self, t: usize) -> (Vec3, Vec3) {
        let (lo, hi) = self.boxes[t];
        (lo.into(), hi.into())
    }

    /// The box that holds every triangle's.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// The heights, the columns a row and the spacing the cells were built from.
    pub fn grid(&self) -> (&[f32], usize, (f32, f32)) {
        (
            &self.heights,
            self.cells[0] as usize + 1,
            (self.spacing.x, self.spacing.y),
        )
    }
}

/// The walk of [`HeightCells::meeting`]: the rows of cells the query covers, each from its
/// first covered cell to its last, both triangles of each cell.
pub struct CellMeeting<'a> {
    boxes: &'a [(Vec3A, Vec3A)],
    lo: Vec3A,
    hi: Vec3A,
    /// Cells a row.
    row_cells: u32,
    /// The first and last cell along x the query covers.
    columns: (u32, u32),
    /// The row being walked and the last one the query covers (none when the first is past it).
    rows: (u32, u32),
    /// The next triangle to test, and the end of the row's range.
    next: u32,
    row_end: u32,
    first: u32,
}

impl CellMeeting<'_> {
    /// Points the walk at the covered cells of row `z`.
    #[inline(always)]
    fn start_row(&mut self, z: u32) {
        let cell = z * self.row_cells;
        self.next = (2 * (cell + self.columns.0)).max(self.first);
        self.row_end = 2 * (cell + self.columns.1 + 1);
    }
}

impl Iterator for CellMeeting<'_> {
    type Item = u32;

    #[inline(always)]
    fn next(&mut self) -> Option<u32> {
        loop {
            while self.next < self.row_end {
                let t = self.next;
                self.next += 1;
                if meets(self.boxes[t as usize], self.lo, self.hi) {
                    return Some(t);
                }
            }
            if self.rows.0 >= self.rows.1 {
                return None;
            }
            self.rows.0 += 1;
            self.start_row(self.rows.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::super::{MeshSides, TriangleMesh};
    use super::*;

    /// The stored triangles from `first` on whose boxes meet `lo..=hi`, one by one.
    fn brute_force(mesh: &TriangleMesh, lo: Vec3, hi: Vec3, first: u32) -> Vec<u32> {
        (first..mesh.triangles().len() as u32)
            .filter(|&t| {
                let (box_lo, box_hi) = mesh.triangle_box(t as usize);
                box_lo.cmple(hi).all() && box_hi.cmpge(lo).all()
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// A heightfield's cells give exactly the triangles a brute-force test of every box
        /// finds, in ascending order, for boxes inside, across and beyond its edges, with and
        /// without thickness, from any first triangle.
        #[test]
        fn the_cells_find_what_brute_force_finds(
            (columns, rows) in (2usize..9, 2usize..9),
            spacing in (0.01f32..0.7, 0.01f32..0.7),
            seed in 0u32..1000,
            thickness in prop_oneof![Just(0.0f32), 0.0f32..0.2],
            corner in (-3.0f32..3.0, -0.5f32..0.5, -3.0f32..3.0),
            size in (0.0f32..2.0, 0.0f32..0.6, 0.0f32..2.0),
            first in 0u32..140,
        ) {
            let heights: Vec<f32> = (0..columns * rows)
                .map(|i| 0.2 * ((i as f32 * 1.7 + seed as f32).sin()))
                .collect();
            let mesh = TriangleMesh::heightfield(&heights, columns, spacing, MeshSides::Both { thickness }).unwrap();
            let lo = Vec3::from(corner);
            let hi = lo + Vec3::from(size);
            let found: Vec<u32> = mesh.meeting(lo, hi, first).collect();
            prop_assert_eq!(found, brute_force(&mesh, lo, hi, first));
        }
    }

    /// Boxes that just touch each triangle's box (to the bit) find it, as brute force does.
    fn touching_boxes_find_what_brute_force_finds(mesh: &TriangleMesh, triangles: impl Iterator<Item = usize>) {
        for t in triangles {
            let (lo, hi) = mesh.triangle_box(t);
            for (query_lo, query_hi) in [(hi, hi + Vec3::ONE), (lo - Vec3::ONE, lo), (lo, lo), (hi, hi)] {
                let found: Vec<u32> = mesh.meeting(query_lo, query_hi, 0).collect();
                assert!(found.contains(&(t as u32)), "triangle {t} for {query_lo}..{query_hi}");
                assert_eq!(found, brute_force(mesh, query_lo, query_hi, 0));
            }
        }
    }

    /// Touching boxes on spacings that binary fractions do not hold, with a thickness, and far
    /// along a grid so long that a fixed fraction of a cell is below the rounding there.
    #[test]
    fn touching_boxes_find_their_triangles_on_any_spacing_and_any_length() {
        let heights: Vec<f32> = (0..7 * 6).map(|i| 0.02 * (i % 5) as f32).collect();
        let thick = TriangleMesh::heightfield(&heights, 7, (0.1, 0.07), MeshSides::Both { thickness: 0.013 }).unwrap();
        touching_boxes_find_what_brute_force_finds(&thick, 0..thick.triangles().len());
        let columns = 262_147;
        let long = TriangleMesh::heightfield(&vec![0.0; 2 * columns], columns, (1.0, 1.0), MeshSides::Front).unwrap();
        let p = Vec3::new(131_072.0, 0.0, 0.0);
        assert_eq!(long.meeting(p, p, 0).collect::<Vec<_>>(), brute_force(&long, p, p, 0));
        touching_boxes_find_what_brute_force_finds(&long, (0..40).chain(524_250..524_292));
    }

    /// A box that just touches a cell's edge (to the bit) finds that cell's triangles; a query
    /// over all space finds every triangle once, and one with a NaN bound finds none.
    #[test]
    fn edges_all_space_and_nan_queries_find_what_brute_force_finds() {
        let heights: Vec<f32> = (0..6 * 5).map(|i| 0.01 * (i % 4) as f32).collect();
        let mesh = TriangleMesh::heightfield(&heights, 6, (0.25, 0.5), MeshSides::Front).unwrap();
        let all: Vec<u32> = mesh.meeting(Vec3::NEG_INFINITY, Vec3::INFINITY, 0).collect();
        assert_eq!(all, (0..mesh.triangles().len() as u32).collect::<Vec<_>>());
        let nan = Vec3::new(f32::NAN, 0.0, 0.0);
        assert_eq!(mesh.meeting(nan, Vec3::INFINITY, 0).count(), 0);
        assert_eq!(mesh.meeting(Vec3::NEG_INFINITY, nan, 0).count(), 0);
        // Infinite on some axes only.
        let strip = (
            Vec3::new(-0.3, f32::NEG_INFINITY, 0.1),
            Vec3::new(0.2, f32::INFINITY, f32::INFINITY),
        );
        assert_eq!(
            mesh.meeting(strip.0, strip.1, 3).collect::<Vec<_>>(),
            brute_force(&mesh, strip.0, strip.1, 3)
        );
        touching_boxes_find_what_brute_force_finds(&mesh, 0..mesh.triangles().len());
    }
}

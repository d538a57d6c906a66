//! Broad phase of the scene contacts: a uniform grid over the scene's static boxes, so that a row
//! of points tests only the boxes near it instead of every box (the dissertation's all-pairs
//! AABB test, which its conclusion names as a bottleneck).
//!
//! The grid is exact, not approximate: a static box can change a point only if the box overlaps
//! the point's box swept along this step's path (the rejection that
//! [`collide_point_with_box`](super::collide_point_with_box) makes first), so leaving out every
//! box that misses a row's swept bounds changes no result. Moving boxes, and boxes too large
//! for the grid's cells (a ground plane), are candidates of every row.

use glam::Vec3;

use crate::topology::GridLayout;

use super::colliders::BoxCollider;

/// Scenes with fewer boxes than this test every box in lanes, which is cheaper than asking a grid.
pub const BROAD_PHASE_FROM_BOXES: usize = 16;

/// Boxes per cell the grid aims at, through its cell size.
const MAX_CELLS_PER_BOX: usize = 8;
/// A static box spanning more cells than this on some axis is a candidate of every row.
const MAX_SPAN_IN_CELLS: f32 = 4.0;

/// The scene's boxes binned into a uniform grid; rebuilt when the static boxes change.
#[derive(Clone, Debug, Default)]
pub struct BoxGrid {
    /// The static boxes the grid was built for, with their indices (to know when to rebuild).
    built_for: Vec<(usize, Vec3, Vec3)>,
    box_count: usize,
    /// The cells over the gridded boxes' bounds (none where no box is gridded).
    layout: Option<GridLayout>,
    /// The far corner of the gridded boxes' bounds.
    region_end: Vec3,
    /// Per cell, where its boxes start in `cell_boxes` (one more entry than cells).
    cell_start: Vec<u32>,
    /// Box indices by cell, ascending within a cell.
    cell_boxes: Vec<u32>,
    /// Candidates of every row: moving and large boxes, ascending.
    everywhere: Vec<u32>,
    /// Per box, the bounds a row's swept bounds must overlap for the box to be able to touch
    /// one of its points: the widened bounds of a static box, everything for a moving one.
    reach: Vec<(Vec3, Vec3)>,
}

impl BoxGrid {
    /// Brings the grid up to date with `boxes` (a scene's boxes at this step, in scene order).
    /// Costs a comparison when only moving boxes moved.
    pub fn update(&mut self, boxes: &[BoxCollider]) {
        // Same static boxes at the same indices: the grid stands (moving boxes are not in it).
        let unchanged = self.box_count == boxes.len() && self.built_for.iter().copied().eq(static_boxes(boxes));
        if !unchanged {
            self.rebuild(boxes);
        }
    }

    fn rebuild(&mut self, boxes: &[BoxCollider]) {
        let fixed = |b: &BoxCollider| b.velocity == Vec3::ZERO;
        self.box_count = boxes.len();
        self.built_for.clear();
        self.built_for.extend(static_boxes(boxes));
        self.everywhere.clear();
        self.reach.clear();
        self.cell_start.clear();
        self.cell_boxes.clear();

        // Cell size: the median static box's largest size, so a typical box spans a cell or two.
        let mut sizes: Vec<f32> = boxes
            .iter()
            .filter(|b| fixed(b))
            .map(|b| 2.0 * b.half_extents.max_element())
            .filter(|s| s.is_finite() && *s > 0.0)
            .collect();
        sizes.sort_unstable_by(f32::total_cmp);
        let median = sizes.get(sizes.len() / 2).copied().unwrap_or(1.0);
        let in_grid = |b: &BoxCollider| {
            fixed(b)
                && b.center.is_finite()
                && b.half_extents.is_finite()
                && b.half_extents.cmpge(Vec3::ZERO).all()
                && 2.0 * b.half_extents.max_element() <= MAX_SPAN_IN_CELLS * median
        };
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for (i, b) in boxes.iter().enumerate() {
            if in_grid(b) {
                let (blo, bhi) = widened_bounds(b);
                lo = lo.min(blo);
                hi = hi.max(bhi);
                self.reach.push((blo, bhi));
            } else {
                self.everywhere.push(i as u32);
                // A static box too large for the cells still reaches only its own bounds; a
                // moving one, anywhere its motion takes it.
                let (blo, bhi) = widened_bounds(b);
                let bounded = fixed(b) && b.half_extents.cmpge(Vec3::ZERO).all() && blo.is_finite() && bhi.is_finite();
                self.reach.push(if bounded {
                    (blo, bhi)
                } else {
                    (Vec3::NEG_INFINITY, Vec3::INFINITY)
                });
            }
        }
        let gridded = boxes.len() - self.everywhere.len();
        if gridded == 0 {
            self.layout = None;
            return;
        }
        let extent = (hi - lo).max(Vec3::splat(median * 1e-3));
        let cell = median.max(extent.max_element() / 1024.0);
        let layout = GridLayout::fit(lo, extent, cell, MAX_CELLS_PER_BOX * gridded + 64, 1.25);
        (self.layout, self.region_end) = (Some(layout), hi);

        // Counting sort of (cell, box) pairs, boxes ascending within a cell.
        let cells = layout.cell_count();
        let starts = &mut self.cell_start;
        starts.resize(cells + 1, 0);
        for b in boxes.iter().filter(|b| in_grid(b)) {
            let (lo, hi) = widened_bounds(b);
            for_each_cell_in(layout, lo, hi, |c| starts[c + 1] += 1);
        }
        for c in 0..cells {
            starts[c + 1] += starts[c];
        }
        self.cell_boxes.resize(starts[cells] as usize, 0);
        let mut next = starts.clone();
        for (i, b) in boxes.iter().enumerate().filter(|(_, b)| in_grid(b)) {
            let (lo, hi) = widened_bounds(b);
            for_each_cell_in(layout, lo, hi, |c| {
                self.cell_boxes[next[c] as usize] = i as u32;
                next[c] += 1;
            });
        }
    }

    /// Writes into `out`, ascending and without repeats, every box that may touch a point whose
    /// box swept along this step's path lies within `lo..=hi`: the boxes of the grid cells that
    /// range overlaps, and the boxes that are candidates everywhere.
    pub fn candidates(&self, lo: Vec3, hi: Vec3, out: &mut Vec<u32>) {
        out.clear();
        out.extend_from_slice(&self.everywhere);
        // Most rows of most scenes are nowhere near the gridded boxes: nothing to sort then.
        if let Some(layout) = self.layout
            && lo.cmple(self.region_end).all()
            && hi.cmpge(layout.origin).all()
        {
            for_each_cell_in(layout, lo, hi, |c| {
                let range = self.cell_start[c] as usize..self.cell_start[c + 1] as usize;
                out.extend_from_slice(&self.cell_boxes[range]);
            });
            if out.len() > self.everywhere.len() {
                out.sort_unstable();
                out.dedup();
            }
        }
    }

    /// The bounds that a row's swept bounds (as [`Self::candidates`] takes them) must overlap
    /// for box `index` to be able to touch one of its points: a static box's own, widened for
    /// the rounding, or every point for a moving box (or one not finite, or inside out). Of the
    /// candidates of some bounds, those whose reach overlaps narrower bounds within them are
    /// candidates of the narrower bounds. Everything for a box the grid was not built with.
    pub fn reach_of(&self, index: u32) -> (Vec3, Vec3) {
        self.reach
            .get(index as usize)
            .copied()
            .unwrap_or((Vec3::NEG_INFINITY, Vec3::INFINITY))
    }

    /// Boxes the grid holds in cells (the others are candidates everywhere).
    pub fn gridded_boxes(&self) -> usize {
        self.box_count - self.everywhere.len()
    }
}

/// The static boxes of `boxes` with their indices: what a grid is built for.
fn static_boxes(boxes: &[BoxCollider]) -> impl Iterator<Item = (usize, Vec3, Vec3)> + '_ {
    boxes
        .iter()
        .enumerate()
        .filter(|(_, b)| b.velocity == Vec3::ZERO)
        .map(|(i, b)| (i, b.center, b.half_extents))
}

/// A box's bounds widened by a little more than the rounding of the box-relative arithmetic of
/// [`collide_point_with_box`](super::collide_point_with_box) at the box's distance from the
/// origin (the rows' bounds are widened likewise at theirs).
fn widened_bounds(b: &BoxCollider) -> (Vec3, Vec3) {
    let margin = 1e-4 * (1.0 + b.center.abs().max_element() + b.half_extents.max_element());
    (
        b.center - b.half_extents - Vec3::splat(margin),
        b.center + b.half_extents + Vec3::splat(margin),
    )
}

/// Calls `visit` with the index of every cell of the grid that `lo..=hi` overlaps (clamped to
/// the grid; nothing when the range lies wholly outside it or is not finite).
fn for_each_cell_in(layout: GridLayout, lo: Vec3, hi: Vec3, mut visit: impl FnMut(usize)) {
    let GridLayout {
        origin,
        cell_size: cell,
        dims,
    } = layout;
    if !(lo.is_finite() && hi.is_finite()) {
        return;
    }
    let (a, b) = (((lo - origin) / cell).to_array(), ((hi - origin) / cell).to_array());
    let mut range = [(0usize, 0usize); 3];
    for axis in 0..3 {
        let last = dims[axis] - 1;
        // Truncation is the floor for the non-negative values kept (`floor` is a library call).
        if b[axis] < 0.0 || a[axis].max(0.0) as usize > last {
            return;
        }
        range[axis] = (a[axis].max(0.0) as usize, (b[axis] as usize).min(last));
    }
    for z in range[2].0..=range[2].1 {
        for y in range[1].0..=range[1].1 {
            for x in range[0].0..=range[0].1 {
                visit(layout.index([x, y, z]));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn static_box(center: Vec3, half_extents: Vec3) -> BoxCollider {
        BoxCollider {
            center,
            half_extents,
            velocity: Vec3::ZERO,
            friction: 0.5,
        }
    }

    /// Boxes whose closed bounds overlap `lo..=hi`, the brute-force answer.
    fn overlapping(boxes: &[BoxCollider], lo: Vec3, hi: Vec3) -> Vec<u32> {
        (0..boxes.len() as u32)
            .filter(|&i| {
                let b = &boxes[i as usize];
                (b.center - b.half_extents).cmple(hi).all() && (b.center + b.half_extents).cmpge(lo).all()
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn candidates_include_every_overlapping_box_in_ascending_order(
            raw in prop::collection::vec((-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0, 0.01f32..0.6, 0.01f32..0.6, 0.01f32..0.6, 0u8..10), 1..300),
            queries in prop::collection::vec((-6.0f32..6.0, -6.0f32..6.0, -6.0f32..6.0, 0.0f32..2.0), 1..20),
        ) {
            let mut boxes: Vec<BoxCollider> = raw
                .iter()
                .map(|&(x, y, z, hx, hy, hz, kind)| {
                    let mut b = static_box(Vec3::new(x, y, z), Vec3::new(hx, hy, hz));
                    if kind == 0 {
                        b.velocity = Vec3::X; // moving
                    }
                    if kind == 1 {
                        b.half_extents *= 40.0; // large
                    }
                    b
                })
                .collect();
            boxes.push(static_box(Vec3::new(0.0, -50.0, 0.0), Vec3::new(1000.0, 50.0, 1000.0)));
            let mut grid = BoxGrid::default();
            grid.update(&boxes);
            let mut out = Vec::new();
            for &(x, y, z, size) in &queries {
                let (lo, hi) = (Vec3::new(x, y, z), Vec3::new(x, y, z) + Vec3::splat(size));
                grid.candidates(lo, hi, &mut out);
                prop_assert!(out.windows(2).all(|w| w[0] < w[1]), "ascending, no repeats");
                for i in overlapping(&boxes, lo, hi) {
                    prop_assert!(out.binary_search(&i).is_ok(), "box {} overlaps {:?}..{:?}", i, lo, hi);
                }
                // Moving boxes are candidates everywhere (where they are now says nothing of
                // where they will be).
                for (i, b) in boxes.iter().enumerate() {
                    if b.velocity != Vec3::ZERO {
                        prop_assert!(out.binary_search(&(i as u32)).is_ok());
                        prop_assert_eq!(grid.reach_of(i as u32), (Vec3::NEG_INFINITY, Vec3::INFINITY));
                    }
                }
                // Narrower bounds within: the candidates whose reach overlaps them hold every
                // box that overlaps them, and every moving box.
                let (sub_lo, sub_hi) = (lo + Vec3::splat(0.25 * size), lo + Vec3::new(0.5, 0.75, 0.6) * size);
                let narrowed: Vec<u32> = out
                    .iter()
                    .copied()
                    .filter(|&b| {
                        let (rlo, rhi) = grid.reach_of(b);
                        rlo.cmple(sub_hi).all() && rhi.cmpge(sub_lo).all()
                    })
                    .collect();
                for i in overlapping(&boxes, sub_lo, sub_hi) {
                    prop_assert!(narrowed.contains(&i), "box {} overlaps {:?}..{:?}", i, sub_lo, sub_hi);
                }
                for (i, b) in boxes.iter().enumerate() {
                    if b.velocity != Vec3::ZERO {
                        prop_assert!(narrowed.contains(&(i as u32)));
                    }
                }
            }
        }
    }

    #[test]
    fn a_field_of_boxes_is_gridded_and_a_query_sees_few_of_them() {
        let boxes: Vec<BoxCollider> = (0..1000)
            .map(|i| {
                let (x, z) = ((i % 32) as f32 * 0.4, (i / 32) as f32 * 0.4);
                static_box(Vec3::new(x, 0.1, z), Vec3::new(0.1, 0.1, 0.1))
            })
            .collect();
        let mut grid = BoxGrid::default();
        grid.update(&boxes);
        assert_eq!(grid.gridded_boxes(), 1000);
        let mut out = Vec::new();
        grid.candidates(Vec3::new(1.15, 0.0, 1.15), Vec3::new(1.25, 0.3, 1.25), &mut out);
        assert!(out.len() <= 4, "{out:?}");
        assert!(out.contains(&(3 + 32 * 3)));
        // A moved static box is seen after the next update.
        let mut moved = boxes.clone();
        moved[0].center = Vec3::new(1.2, 0.1, 1.2);
        grid.update(&moved);
        grid.candidates(Vec3::new(1.15, 0.0, 1.15), Vec3::new(1.25, 0.3, 1.25), &mut out);
        assert!(out.contains(&0));
    }

    #[test]
    fn the_same_boxes_at_other_indices_rebuild_the_grid() {
        let mut boxes: Vec<BoxCollider> = (0..20)
            .map(|i| static_box(Vec3::new(i as f32, 0.0, 0.0), Vec3::splat(0.1)))
            .collect();
        let mut moving = static_box(Vec3::new(50.0, 0.0, 0.0), Vec3::splat(0.1));
        moving.velocity = Vec3::X;
        boxes.insert(0, moving);
        let mut grid = BoxGrid::default();
        grid.update(&boxes);
        // The moving box moves from the front to the back: every static box's index shifts.
        let first = boxes.remove(0);
        boxes.push(first);
        grid.update(&boxes);
        let mut out = Vec::new();
        grid.candidates(Vec3::new(2.95, -0.05, -0.05), Vec3::new(3.05, 0.05, 0.05), &mut out);
        assert!(out.contains(&3), "the box at x = 3 is now index 3: {out:?}");
        assert!(
            out.contains(&20),
            "the moving box, now last, is a candidate everywhere: {out:?}"
        );
    }
}

//! Broad phase of the scene contacts: a uniform grid over the scene's static colliders (boxes,
//! and shaped colliders apart), so that a row of points tests only the colliders near it instead
//! of every one (the dissertation's all-pairs AABB test, which its conclusion names as a
//! bottleneck).
//!
//! The grid is exact, not approximate: a collider can change a point only if the collider's
//! reach overlaps the point's box swept along this step's path (the rejection that
//! [`collide_point_with_box`](super::collide_point_with_box) and
//! [`collide_point_with_shape`](super::collide_point_with_shape) make first), so leaving out
//! every collider that misses a row's swept bounds changes no result. Moving colliders, and
//! colliders too large for the grid's cells (a ground), are candidates of every row.

use std::marker::PhantomData;

use glam::Vec3;

use crate::topology::GridLayout;

use super::colliders::BoxCollider;
use super::shapes::ShapeCollider;

/// Scenes with fewer colliders of a kind than this test every one of them in lanes, which is
/// cheaper than asking a grid.
pub const BROAD_PHASE_FROM_BOXES: usize = 16;

/// Colliders per cell the grid aims at, through its cell size.
const MAX_CELLS_PER_BOX: usize = 8;
/// A static collider spanning more cells than this on some axis is a candidate of every row.
const MAX_SPAN_IN_CELLS: f32 = 4.0;

/// A collider a [`ColliderGrid`] can bin.
pub trait Gridded {
    /// The bounds a point's swept bounds must overlap for the collider to be able to touch the
    /// point this step, widened for the rounding of the contact's arithmetic (not finite or
    /// inside out: anywhere).
    fn reach(&self) -> (Vec3, Vec3);
    /// Whether the collider stays where it is from step to step: only such colliders are kept in
    /// cells, the others are candidates of every row.
    fn is_static(&self) -> bool;
}

impl Gridded for BoxCollider {
    /// The box's bounds, widened by a little more than the rounding of the box-relative
    /// arithmetic of [`collide_point_with_box`](super::collide_point_with_box) at the box's
    /// distance from the origin (the rows' bounds are widened likewise at theirs).
    fn reach(&self) -> (Vec3, Vec3) {
        let margin = 1e-4 * (1.0 + self.center.abs().max_element() + self.half_extents.max_element());
        (
            self.center - self.half_extents - Vec3::splat(margin),
            self.center + self.half_extents + Vec3::splat(margin),
        )
    }

    fn is_static(&self) -> bool {
        self.velocity == Vec3::ZERO
    }
}

impl Gridded for ShapeCollider {
    /// [`ShapeCollider::reach`], which the contact formula itself tests.
    fn reach(&self) -> (Vec3, Vec3) {
        self.reach
    }

    fn is_static(&self) -> bool {
        self.velocity == Vec3::ZERO && self.end_axes == self.axes
    }
}

/// The scene's boxes in a grid.
pub type BoxGrid = ColliderGrid<BoxCollider>;
/// The scene's shaped colliders in a grid.
pub type ShapeGrid = ColliderGrid<ShapeCollider>;

/// The scene's colliders of one kind binned into a uniform grid; rebuilt when the static ones
/// change.
#[derive(Clone, Debug)]
pub struct ColliderGrid<T> {
    /// The static colliders the grid was built for, with their indices and reaches (to know
    /// when to rebuild).
    built_for: Vec<(usize, Vec3, Vec3)>,
    collider_count: usize,
    /// The cells over the gridded colliders' reach (none where no collider is gridded).
    layout: Option<GridLayout>,
    /// The far corner of the gridded colliders' reach.
    region_end: Vec3,
    /// Per cell, where its colliders start in `cell_colliders` (one more entry than cells).
    cell_start: Vec<u32>,
    /// Collider indices by cell, ascending within a cell.
    cell_colliders: Vec<u32>,
    /// Candidates of every row: moving and large colliders, ascending.
    everywhere: Vec<u32>,
    /// Per collider, the bounds a row's swept bounds must overlap for the collider to be able
    /// to touch one of its points: a static collider's reach, everything for a moving one.
    reach: Vec<(Vec3, Vec3)>,
    kind: PhantomData<fn(&T)>,
}

impl<T> Default for ColliderGrid<T> {
    fn default() -> Self {
        Self {
            built_for: Vec::new(),
            collider_count: 0,
            layout: None,
            region_end: Vec3::ZERO,
            cell_start: Vec::new(),
            cell_colliders: Vec::new(),
            everywhere: Vec::new(),
            reach: Vec::new(),
            kind: PhantomData,
        }
    }
}

/// The static colliders of `colliders` with their indices and reaches: what a grid is built for.
fn static_colliders<T: Gridded>(colliders: &[T]) -> impl Iterator<Item = (usize, Vec3, Vec3)> + '_ {
    colliders
        .iter()
        .enumerate()
        .filter(|(_, c)| c.is_static())
        .map(|(i, c)| {
            let (lo, hi) = c.reach();
            (i, lo, hi)
        })
}

/// Whether `lo..=hi` is finite bounds, not inside out.
fn bounded(lo: Vec3, hi: Vec3) -> bool {
    lo.is_finite() && hi.is_finite() && lo.cmple(hi).all()
}

impl<T: Gridded> ColliderGrid<T> {
    /// Brings the grid up to date with `colliders` (a scene's colliders of this kind at this
    /// step, in scene order). Costs a comparison when only moving colliders moved.
    pub fn update(&mut self, colliders: &[T]) {
        // Same static colliders at the same indices: the grid stands (moving ones are not in it).
        let unchanged =
            self.collider_count == colliders.len() && self.built_for.iter().copied().eq(static_colliders(colliders));
        if !unchanged {
            self.rebuild(colliders);
        }
    }

    fn rebuild(&mut self, colliders: &[T]) {
        self.collider_count = colliders.len();
        self.built_for.clear();
        self.built_for.extend(static_colliders(colliders));
        self.everywhere.clear();
        self.reach.clear();
        self.cell_start.clear();
        self.cell_colliders.clear();

        // Cell size: the median static collider's largest size, so a typical one spans a cell
        // or two.
        let mut sizes: Vec<f32> = self
            .built_for
            .iter()
            .filter(|&&(_, lo, hi)| bounded(lo, hi))
            .map(|&(_, lo, hi)| (hi - lo).max_element())
            .filter(|s| *s > 0.0)
            .collect();
        sizes.sort_unstable_by(f32::total_cmp);
        let median = sizes.get(sizes.len() / 2).copied().unwrap_or(1.0);
        let in_grid = |c: &T| {
            let (lo, hi) = c.reach();
            c.is_static() && bounded(lo, hi) && (hi - lo).max_element() <= MAX_SPAN_IN_CELLS * median
        };
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for (i, c) in colliders.iter().enumerate() {
            let (clo, chi) = c.reach();
            if in_grid(c) {
                lo = lo.min(clo);
                hi = hi.max(chi);
            } else {
                self.everywhere.push(i as u32);
            }
            // A static collider too large for the cells (or unbounded on some side, as a
            // ground plane) still reaches only its own bounds; a moving one, anywhere its
            // motion takes it.
            self.reach.push(if c.is_static() && clo.cmple(chi).all() {
                (clo, chi)
            } else {
                (Vec3::NEG_INFINITY, Vec3::INFINITY)
            });
        }
        let gridded = colliders.len() - self.everywhere.len();
        if gridded == 0 {
            self.layout = None;
            return;
        }
        let extent = (hi - lo).max(Vec3::splat(median * 1e-3));
        let cell = median.max(extent.max_element() / 1024.0);
        let layout = GridLayout::fit(lo, extent, cell, MAX_CELLS_PER_BOX * gridded + 64, 1.25);
        (self.layout, self.region_end) = (Some(layout), hi);

        // Counting sort of (cell, collider) pairs, colliders ascending within a cell.
        let cells = layout.cell_count();
        let starts = &mut self.cell_start;
        starts.resize(cells + 1, 0);
        for c in colliders.iter().filter(|c| in_grid(c)) {
            let (lo, hi) = c.reach();
            for_each_cell_in(layout, lo, hi, |cell| starts[cell + 1] += 1);
        }
        for c in 0..cells {
            starts[c + 1] += starts[c];
        }
        self.cell_colliders.resize(starts[cells] as usize, 0);
        let mut next = starts.clone();
        for (i, c) in colliders.iter().enumerate().filter(|(_, c)| in_grid(c)) {
            let (lo, hi) = c.reach();
            for_each_cell_in(layout, lo, hi, |cell| {
                self.cell_colliders[next[cell] as usize] = i as u32;
                next[cell] += 1;
            });
        }
    }

    /// Writes into `out`, ascending and without repeats, every collider that may touch a point
    /// whose box swept along this step's path lies within `lo..=hi`: the colliders of the grid
    /// cells that range overlaps, and the colliders that are candidates everywhere.
    pub fn candidates(&self, lo: Vec3, hi: Vec3, out: &mut Vec<u32>) {
        out.clear();
        out.extend_from_slice(&self.everywhere);
        // Most rows of most scenes are nowhere near the gridded colliders: nothing to sort then.
        if let Some(layout) = self.layout
            && lo.cmple(self.region_end).all()
            && hi.cmpge(layout.origin).all()
        {
            for_each_cell_in(layout, lo, hi, |c| {
                let range = self.cell_start[c] as usize..self.cell_start[c + 1] as usize;
                out.extend_from_slice(&self.cell_colliders[range]);
            });
            if out.len() > self.everywhere.len() {
                out.sort_unstable();
                out.dedup();
            }
        }
    }

    /// The bounds that a row's swept bounds (as [`Self::candidates`] takes them) must overlap
    /// for collider `index` to be able to touch one of its points: a static collider's reach,
    /// or every point for a moving one (or one whose reach is NaN, or inside out). Of the
    /// candidates of some bounds, those whose reach overlaps narrower bounds within them are
    /// candidates of the narrower bounds. Everything for a collider the grid was not built with.
    pub fn reach_of(&self, index: u32) -> (Vec3, Vec3) {
        self.reach
            .get(index as usize)
            .copied()
            .unwrap_or((Vec3::NEG_INFINITY, Vec3::INFINITY))
    }

    /// Colliders the grid holds in cells (the others are candidates everywhere).
    pub fn gridded_colliders(&self) -> usize {
        self.collider_count - self.everywhere.len()
    }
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
        assert_eq!(grid.gridded_colliders(), 1000);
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

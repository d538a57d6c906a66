//! Phase 2 of soft-soft contact: in each body, the points whose box reaches the bounds of
//! another body (found a row of lanes at a time), and of those the ones with a point of another
//! body in the cells around their own ([`SharedCells`]): a superset of the points with a contact.

use glam::Vec3;

#[cfg(doc)]
use super::bounds::near_another_body;
use super::bounds::{BodyBounds, ContactRegion, boxes_overlap};
use super::{ContactBody, SharedCells};
use crate::lanes::{self, Integer, Real, V3, run_in_widest_lanes};
use crate::parallel::{Workers, for_each_item};

/// The points of each body that may touch another body.
#[derive(Clone, Debug, Default)]
pub(super) struct NearPoints {
    /// Per contact body, the indices of its points near another body, ascending.
    pub(super) points: Vec<Vec<u32>>,
    /// Per contact body, the cell of each of those points in `cells`.
    pub(super) cells_of_points: Vec<Vec<u32>>,
    /// The cells of the region where bodies meet, and which bodies each cell's neighbourhood
    /// holds.
    pub(super) cells: SharedCells,
}

impl NearPoints {
    /// Finds each body's near points in `region` (nothing where it is `None`), the bodies shared
    /// among `workers`; returns how many there are in all.
    pub(super) fn find(
        &mut self,
        bodies: &[ContactBody<'_>],
        bounds: &BodyBounds,
        region: Option<ContactRegion>,
        workers: &dyn Workers,
    ) -> usize {
        for lists in [&mut self.points, &mut self.cells_of_points] {
            lists.resize_with(bodies.len(), Vec::new);
            lists.truncate(bodies.len());
            lists.iter_mut().for_each(Vec::clear);
        }
        let Some(region) = region else {
            return 0;
        };
        self.cells.reset(region.lo, region.hi, region.reach, region.points);
        // The coarse filter: the points whose box reaches the bounds of a body that meets theirs.
        let cells = &self.cells;
        let mut lists: Vec<_> = self.points.iter_mut().zip(&mut self.cells_of_points).collect();
        for_each_item(workers, &mut lists, |k, (points, cells_of_points)| {
            let (body, others) = (&bodies[k], &bounds.others[k]);
            if !others.is_empty() {
                points_near_in_cells(body.positions, body.radii, others, cells, points, cells_of_points);
            }
        });
        if self.points.iter().all(Vec::is_empty) {
            return 0;
        }
        self.keep_those_with_another_body_around(bodies, workers)
    }

    /// The fine filter: marks every near point's body in its cell, spreads the marks to the
    /// cells around, and keeps the points whose neighbourhood holds another body.
    fn keep_those_with_another_body_around(&mut self, bodies: &[ContactBody<'_>], workers: &dyn Workers) -> usize {
        for (body, cells_of_points) in bodies.iter().zip(&self.cells_of_points) {
            for &cell in cells_of_points {
                self.cells.mark(body.index, cell);
            }
        }
        self.cells.finish(workers);
        let cells = &self.cells;
        let mut lists: Vec<_> = self.points.iter_mut().zip(&mut self.cells_of_points).collect();
        for_each_item(workers, &mut lists, |k, (points, cells_of_points)| {
            // One cell per near point, in the same order: both keep the near ones.
            let body = bodies[k].index;
            let mut kept = 0;
            for n in 0..points.len() {
                if cells.is_near_in(body, cells_of_points[n]) {
                    (points[kept], cells_of_points[kept]) = (points[n], cells_of_points[n]);
                    kept += 1;
                }
            }
            points.truncate(kept);
            cells_of_points.truncate(kept);
        });
        self.points.iter().map(Vec::len).sum()
    }
}

/// Appends to `out` the index of every point of a packed body whose box overlaps (closed) one
/// of `others` (the bounds of the other bodies near it): the points
/// [`near_another_body`] selects, found a row at a time.
/// Returns the largest radius among them (0 for none; NaN radii are passed over).
pub fn points_near(positions: [&[f32]; 3], radii: &[f32], others: &[(Vec3, Vec3)], out: &mut Vec<u32>) -> f32 {
    // Appended to a list of its own, handed back at the end: callers on several threads keep
    // their lists side by side, and a length written at every point would bounce between them.
    let mut own = std::mem::take(out);
    let largest = run_in_widest_lanes(PointsNear {
        positions,
        radii,
        others,
        out: &mut own,
        cells: None,
    });
    *out = own;
    largest
}

/// [`points_near`], and the cell of each of those points in `cells` (what
/// [`SharedCells::cells_of`] gives), appended to `in_cell`, found in the same pass.
pub fn points_near_in_cells(
    positions: [&[f32]; 3],
    radii: &[f32],
    others: &[(Vec3, Vec3)],
    cells: &SharedCells,
    out: &mut Vec<u32>,
    in_cell: &mut Vec<u32>,
) -> f32 {
    // Filled as lists of their own and handed back, as in `points_near`.
    let (mut own, mut own_cells) = (std::mem::take(out), std::mem::take(in_cell));
    let largest = run_in_widest_lanes(PointsNear {
        positions,
        radii,
        others,
        out: &mut own,
        cells: Some((cells, &mut own_cells)),
    });
    (*out, *in_cell) = (own, own_cells);
    largest
}

struct PointsNear<'a> {
    positions: [&'a [f32]; 3],
    radii: &'a [f32],
    others: &'a [(Vec3, Vec3)],
    out: &'a mut Vec<u32>,
    /// Where to write the cell of each point written to `out`, if anywhere.
    cells: Option<(&'a SharedCells, &'a mut Vec<u32>)>,
}

crate::lane_kernel!(PointsNear<'_> => f32, |kernel| points_near_in_lanes::<W>(kernel));

/// [`points_near`] and [`points_near_in_cells`], a row of lanes at a time.
#[inline(always)]
fn points_near_in_lanes<W: Real>(kernel: PointsNear<'_>) -> f32 {
    let [px, py, pz] = kernel.positions;
    let (len, lanes) = (px.len(), W::LANES);
    let mut cells = kernel.cells;
    let mut found = [0u32; 16];
    let mut largest = W::splat(0.0);
    let mut k = 0;
    while k + lanes <= len {
        let p = V3::new(W::load(px, k), W::load(py, k), W::load(pz, k));
        let radius = W::load(kernel.radii, k);
        let near = lanes_near(p, radius, kernel.others);
        largest = W::select(W::and(near, largest.lt(radius)), radius, largest);
        let mut near = W::bits(near);
        if near != 0
            && let Some((cells, in_cell)) = &mut cells
        {
            cells.cell_in_lanes(p).store(&mut found, 0);
            let mut lanes_left = near;
            while lanes_left != 0 {
                let lane = lanes_left.trailing_zeros() as usize;
                lanes_left &= lanes_left - 1;
                in_cell.push(found[lane]);
            }
        }
        while near != 0 {
            kernel.out.push((k + near.trailing_zeros() as usize) as u32);
            near &= near - 1;
        }
        k += lanes;
    }
    let mut largest = largest.max_lane();
    for k in k..len {
        let (p, radius) = (V3::new(px[k], py[k], pz[k]), kernel.radii[k]);
        if lanes_near(p, radius, kernel.others) {
            kernel.out.push(k as u32);
            if let Some((cells, in_cell)) = &mut cells {
                in_cell.push(cells.cell_in_lanes(p));
            }
            largest = if largest < radius { radius } else { largest };
        }
    }
    largest
}

/// The lanes whose point box overlaps one of `others` (the comparisons of
/// [`near_another_body`], lane by lane).
#[inline(always)]
fn lanes_near<W: Real>(p: V3<W>, r: W, others: &[(Vec3, Vec3)]) -> W::Mask {
    let (lo, hi) = (p - V3::new(r, r, r), p + V3::new(r, r, r));
    let mut near = lanes::no_lane::<W>();
    for &(blo, bhi) in others {
        near = W::or(near, boxes_overlap(lo, hi, blo, bhi));
    }
    near
}

//! Phase 3 of soft-soft contact: the near points' state at the start of the contact stage, in a
//! grid laid out by the cells of phase 2 (the points keep the cells found there).

use glam::Vec3;

use super::near::NearPoints;
use super::{ContactBody, ContactPoint};
use crate::parallel::{Workers, for_each_item, split_front};
use crate::topology::{Carried, PointGrid};

/// The points that may touch a point of another body, in ascending id order, and their grid.
#[derive(Clone, Debug, Default)]
pub(super) struct Snapshot {
    /// Each point's id.
    pub(super) ids: Vec<u32>,
    /// Each point's state.
    pub(super) points: Vec<ContactPoint>,
    /// The largest radius among the points.
    pub(super) max_radius: f32,
    /// The points in cells; its x, y and z columns in cell order are what the pair search reads.
    pub(super) grid: PointGrid,
    /// Radius of each point in the grid's cell order, then [`PointGrid::ROW_SLACK`] zeros.
    pub(super) radii_in_cell_order: Vec<f32>,
    /// Body of each point in the grid's cell order, then [`PointGrid::ROW_SLACK`] zeros.
    pub(super) bodies_in_cell_order: Vec<u32>,
    /// Scratch in snapshot order, which the grid carries into cell order: each point's
    /// position, cell, radius and body.
    positions: Vec<Vec3>,
    cells: Vec<u32>,
    radii: Vec<f32>,
    bodies: Vec<u32>,
}

/// One body's stretch of the snapshot's lists.
struct Stretch<'a> {
    ids: &'a mut [u32],
    points: &'a mut [ContactPoint],
    positions: &'a mut [Vec3],
    cells: &'a mut [u32],
    radii: &'a mut [f32],
    bodies: &'a mut [u32],
}

impl<'a> Stretch<'a> {
    /// The first `len` entries of each list, cut off the front of `self`.
    fn split_front(&mut self, len: usize) -> Stretch<'a> {
        Stretch {
            ids: split_front(&mut self.ids, len),
            points: split_front(&mut self.points, len),
            positions: split_front(&mut self.positions, len),
            cells: split_front(&mut self.cells, len),
            radii: split_front(&mut self.radii, len),
            bodies: split_front(&mut self.bodies, len),
        }
    }
}

impl Snapshot {
    /// Takes the `kept` near points of `bodies` into the snapshot, each body's into its own
    /// stretch of the lists (the bodies shared among `workers`), then bins them in the grid of
    /// the near points' cells.
    pub(super) fn take(&mut self, bodies: &[ContactBody<'_>], near: &NearPoints, kept: usize, workers: &dyn Workers) {
        if kept == 0 {
            self.clear();
            return;
        }
        // Every entry is written below: the lists are only resized (`resize` writes only the
        // entries a list did not have).
        let unset = ContactPoint {
            position: Vec3::ZERO,
            velocity: Vec3::ZERO,
            radius: 0.0,
            inverse_mass: 0.0,
            friction: 0.0,
            body: 0,
        };
        self.ids.resize(kept, 0);
        self.points.resize(kept, unset);
        self.positions.resize(kept, Vec3::ZERO);
        self.cells.resize(kept, 0);
        self.radii.resize(kept, 0.0);
        self.bodies.resize(kept, 0);
        let mut rest = Stretch {
            ids: &mut self.ids,
            points: &mut self.points,
            positions: &mut self.positions,
            cells: &mut self.cells,
            radii: &mut self.radii,
            bodies: &mut self.bodies,
        };
        // Each stretch's largest radius beside it.
        let mut stretches: Vec<_> = near
            .points
            .iter()
            .enumerate()
            .map(|(k, points)| (k, rest.split_front(points.len()), 0.0f32))
            .collect();
        for_each_item(workers, &mut stretches, |_, (k, out, found)| {
            let (body, points) = (&bodies[*k], &near.points[*k]);
            // Found in a local: the stretches lie side by side, written from different threads.
            let mut largest = 0.0f32;
            for (n, &i) in points.iter().enumerate() {
                let point = body.point(i as usize);
                (out.ids[n], out.points[n], out.positions[n]) = (body.first_id + i, point, point.position);
                (out.radii[n], out.bodies[n]) = (point.radius, point.body);
                largest = largest.max(point.radius);
            }
            out.cells.copy_from_slice(&near.cells_of_points[*k]);
            *found = largest;
        });
        self.max_radius = stretches.iter().fold(0.0, |largest, &(.., found)| largest.max(found));
        let carried = Carried {
            values: [(&self.radii[..], &mut self.radii_in_cell_order)],
            indices: [(&self.bodies[..], &mut self.bodies_in_cell_order)],
        };
        self.grid
            .rebuild_in_cells(near.cells.layout(), &self.positions, &self.cells, carried, workers);
    }

    /// No points: the snapshot of a step where no two bodies meet.
    fn clear(&mut self) {
        self.ids.clear();
        self.points.clear();
        self.positions.clear();
        self.cells.clear();
        self.radii.clear();
        self.bodies.clear();
        self.max_radius = 0.0;
        self.grid.rebuild(&[], 1.0);
        self.radii_in_cell_order.clear();
        self.radii_in_cell_order.resize(PointGrid::ROW_SLACK, 0.0);
        self.bodies_in_cell_order.clear();
        self.bodies_in_cell_order.resize(PointGrid::ROW_SLACK, 0);
    }
}

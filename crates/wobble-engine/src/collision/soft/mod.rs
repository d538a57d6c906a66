//! Soft-soft contact: the points of different bodies collide with each other.
//!
//! The dissertation tried this with elastic collisions and dropped it as inconsistent. Here every
//! point's response is computed from one snapshot of the step (a Jacobi update): each contact's
//! impulse is seen with opposite signs by its two points, so momentum is conserved, and the result
//! does not depend on how points are split over threads.
//!
//! An architecture hands over its bodies ([`ContactBody`]: columns of positions, velocities, radii
//! and inverse masses) and calls [`SoftContacts::rebuild`], which takes the snapshot in phases,
//! each in its own module with its own scratch:
//! 1. [`bounds`]: each body's bounds, and the bounds of the other bodies that meet them;
//! 2. [`near`]: in each body, the points whose box reaches another body's bounds, and of those
//!    the ones with a point of another body in the cells around ([`SharedCells`], in [`cells`]);
//! 3. [`snapshot`]: those points, binned in a grid of the same cells;
//! 4. [`pairs`]: the touching pairs, and each point's list of contacts.
//!
//! Then [`responses`] sums each point's response over its contacts, which the architecture adds
//! to its points.

mod bounds;
mod cells;
mod collect;
mod near;
mod pairs;
mod responses;
mod snapshot;

use glam::Vec3;

pub use bounds::{body_bounds, body_bounds_and_largest_radius, near_another_body, point_box};
pub use cells::SharedCells;
pub use collect::CollectedBodies;
pub use near::{points_near, points_near_in_cells};

use super::filter::BodyPairFilter;
use super::response::{PointContact, point_contact};
use crate::parallel::Workers;

/// One body's points as the soft-soft stage reads them: columns of equal length, point `i` at
/// index `i` of each.
#[derive(Clone, Copy, Debug)]
pub struct ContactBody<'a> {
    /// The body's index in the scene; points of one body never collide with each other.
    pub index: u32,
    /// Id of the body's point 0; point `i` has id `first_id + i`. Ids ascend from body to body.
    pub first_id: u32,
    /// Surface friction of the body.
    pub friction: f32,
    /// x, y and z of each point: the centre of its box.
    pub positions: [&'a [f32]; 3],
    /// x, y and z of each point's velocity after the force stage.
    pub velocities: [&'a [f32]; 3],
    /// Half extent of each point's box.
    pub radii: &'a [f32],
    /// Inverse mass of each point (0 for pinned points).
    pub inverse_masses: &'a [f32],
}

impl ContactBody<'_> {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    /// Whether the body has no points.
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }

    /// Point `i` as the snapshot keeps it.
    #[inline]
    fn point(&self, i: usize) -> ContactPoint {
        let ([x, y, z], [vx, vy, vz]) = (self.positions, self.velocities);
        ContactPoint {
            position: Vec3::new(x[i], y[i], z[i]),
            velocity: Vec3::new(vx[i], vy[i], vz[i]),
            radius: self.radii[i],
            inverse_mass: self.inverse_masses[i],
            friction: self.friction,
            body: self.index,
        }
    }

    /// Whether every column has one entry per point.
    fn is_whole(&self) -> bool {
        let len = self.len();
        self.positions.iter().chain(&self.velocities).all(|c| c.len() == len) && self.inverse_masses.len() == len
    }
}

/// What the soft-soft stage knows about one mass point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPoint {
    /// Centre of the point's box.
    pub position: Vec3,
    /// Velocity after the force stage.
    pub velocity: Vec3,
    /// Half extent of the point's box.
    pub radius: f32,
    /// Inverse mass (0 for pinned points).
    pub inverse_mass: f32,
    /// Surface friction of the point's body.
    pub friction: f32,
    /// Which body the point belongs to; points of one body never collide with each other.
    pub body: u32,
}

/// The change soft-soft contact makes to one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SoftContactResponse {
    /// Added to the point's velocity.
    pub velocity_change: Vec3,
    /// Added to the point's position.
    pub position_change: Vec3,
    /// How many points of other bodies it touches.
    pub contacts: u32,
}

/// One step's soft-soft contacts: the phases' results, each kept for the next step's
/// allocations.
#[derive(Clone, Debug, Default)]
pub struct SoftContacts {
    /// Which bodies may touch.
    filter: BodyPairFilter,
    bounds: bounds::BodyBounds,
    near: near::NearPoints,
    snapshot: snapshot::Snapshot,
    contacts: pairs::ContactLists,
}

impl SoftContacts {
    /// Contacts between the bodies `filter` lets touch (every two by default).
    pub fn with_filter(filter: BodyPairFilter) -> Self {
        Self {
            filter,
            ..Self::default()
        }
    }

    /// Lets only the bodies `filter` allows touch from the next rebuild on.
    pub fn set_filter(&mut self, filter: BodyPairFilter) {
        self.filter = filter;
    }

    /// Which bodies may touch.
    pub fn filter(&self) -> &BodyPairFilter {
        &self.filter
    }

    /// Takes the step's snapshot of `bodies` (ids ascending from body to body) and finds every
    /// point's contacts, `workers` sharing each phase (the result does not depend on them).
    /// Only the points that may touch a point of another body enter the snapshot;
    /// [`Self::index_of_id`] maps an id to its index there, if it is there.
    pub fn rebuild(&mut self, bodies: &[ContactBody<'_>], workers: &dyn Workers) {
        assert!(
            bodies.iter().all(ContactBody::is_whole),
            "every column of a contact body has one entry per point"
        );
        debug_assert!(
            bodies
                .windows(2)
                .all(|w| w[0].first_id as usize + w[0].len() <= w[1].first_id as usize),
            "ids must ascend from body to body"
        );
        let region = self.bounds.find(bodies, &self.filter, workers);
        let kept = self.near.find(bodies, &self.bounds, region, workers);
        self.snapshot.take(bodies, &self.near, kept, workers);
        self.contacts.find(&self.snapshot, &self.filter, workers);
    }

    /// Ids of the snapshot's points, ascending.
    pub fn ids(&self) -> &[u32] {
        &self.snapshot.ids
    }

    /// Snapshot index of the point with this id, if it is in the snapshot.
    pub fn index_of_id(&self, id: u32) -> Option<usize> {
        self.snapshot.ids.binary_search(&id).ok()
    }

    /// Number of points in the snapshot.
    pub fn len(&self) -> usize {
        self.snapshot.points.len()
    }

    /// Whether the snapshot is empty.
    pub fn is_empty(&self) -> bool {
        self.snapshot.points.is_empty()
    }

    /// Calls `visit(j, contact)` for every point `j` of another body that may touch point `i`'s
    /// and whose box overlaps point `i`'s, found through the snapshot's grid.
    pub fn for_each_contact(&self, i: usize, mut visit: impl FnMut(usize, PointContact)) {
        let snapshot = &self.snapshot;
        let p = snapshot.points[i];
        let reach = p.radius + snapshot.max_radius;
        snapshot.grid.for_each_run(p.position, reach, |run| {
            for &j in &snapshot.grid.sorted_points()[run] {
                let (j, q) = (j as usize, &snapshot.points[j as usize]);
                if !self.filter.allows(p.body, q.body) {
                    continue;
                }
                if let Some(contact) = point_contact(p.position, p.radius, q.position, q.radius, i < j) {
                    visit(j, contact);
                }
            }
        });
    }

    /// Every touching pair of point ids `(a, b)` with `a < b`, found through the grid.
    pub fn pairs(&self) -> Vec<(u32, u32)> {
        let ids = &self.snapshot.ids;
        let mut pairs = Vec::new();
        for i in 0..self.len() {
            self.for_each_contact(i, |j, _| {
                if i < j {
                    pairs.push((ids[i], ids[j]));
                }
            });
        }
        pairs.sort_unstable();
        pairs
    }

    /// The same pairs found by testing every pair of `points` whose bodies `filter` allows: the
    /// reference the tests hold the broad phase to.
    pub fn pairs_brute_force(points: &[(u32, ContactPoint)], filter: &BodyPairFilter) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for (i, (id_p, p)) in points.iter().enumerate() {
            for (id_q, q) in &points[i + 1..] {
                if filter.allows(p.body, q.body)
                    && point_contact(p.position, p.radius, q.position, q.radius, true).is_some()
                {
                    pairs.push((*id_p.min(id_q), *id_p.max(id_q)));
                }
            }
        }
        pairs.sort_unstable();
        pairs
    }
}

#[cfg(test)]
mod tests;

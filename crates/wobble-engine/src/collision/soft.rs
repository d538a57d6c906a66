//! Soft-soft contact: the points of different bodies collide with each other.
//!
//! The dissertation tried this with elastic collisions and dropped it as inconsistent. Here every
//! point's response is computed from one snapshot of the step (a Jacobi update): each contact's
//! impulse is seen with opposite signs by its two points, so momentum is conserved, and the result
//! does not depend on how points are split over threads. A uniform grid is the broad phase.

use glam::Vec3;

use super::response::{
    PointContact, combine_friction, combine_friction_in, contact_share, point_contact, soft_contact_response,
    soft_contact_response_in,
};
use crate::lanes::{self, Real, V3, run_in_widest_lanes};
use crate::parallel::{Workers, for_each_item};
use crate::topology::PointGrid;

/// The points of one body near another, for [`SoftContacts::rebuild_from_near_in_cells`].
#[derive(Clone, Copy, Debug)]
pub struct NearBody<'a, F> {
    /// Id of the body's point 0; point `i` has id `first_id + i`.
    pub first_id: u32,
    /// The body's points near another body, ascending.
    pub points: &'a [u32],
    /// Each of those points' cell in the caller's [`SharedCells`].
    pub cells: &'a [u32],
    /// The snapshot of point `i`.
    pub point: F,
}

/// What the soft-soft stage needs to know about one mass point.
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

/// The snapshot of one step's soft-soft contacts: points, grid and per-point contact counts.
#[derive(Clone, Debug, Default)]
pub struct SoftContacts {
    incoming: Vec<(u32, ContactPoint)>,
    body_bounds: Vec<Option<(Vec3, Vec3)>>,
    ids: Vec<u32>,
    points: Vec<ContactPoint>,
    positions: Vec<Vec3>,
    /// The cell each point was given, when the caller binned them
    /// ([`Self::rebuild_from_near_in_cells`]).
    point_cells: Vec<u32>,
    /// Radius of each point, and its body as an `f32`, in snapshot order, when the caller
    /// binned them: carried into cell order by the grid.
    radii_by_point: Vec<f32>,
    bodies_by_point: Vec<f32>,
    /// The points in cells; its x, y and z columns in cell order are what the pair search reads.
    grid: PointGrid,
    /// Radius of each point in the grid's cell order, then [`PointGrid::ROW_SLACK`] zeros.
    radii_in_cell_order: Vec<f32>,
    /// Body of each point in the grid's cell order as an `f32` (exact: see
    /// `bodies_fit_lanes`), then [`PointGrid::ROW_SLACK`] zeros.
    bodies_in_cell_order: Vec<f32>,
    /// Whether every body index is below 2^24, so that its `f32` is exact and the pair search
    /// can tell bodies apart in lanes (otherwise it asks the points one by one).
    bodies_fit_lanes: bool,
    max_radius: f32,
    contact_counts: Vec<u32>,
    /// Every point's contacts (the other point's index, the contact), point after point.
    contacts: Vec<(u32, PointContact)>,
    /// Where each point's contacts start in `contacts` (one more entry than points).
    contact_start: Vec<u32>,
    /// Scratch: the touching pairs found from each part of the cell order (with the contact as
    /// the first point sees it), and where each point's next contact goes.
    found: Vec<Vec<(u32, u32, PointContact)>>,
    cursor: Vec<u32>,
}

/// Cells of the snapshot's grid are this much wider than the contact reach (twice the largest
/// radius), so that the points a cell's points can touch lie in the cells next to it, with room
/// for the rounding of the cell arithmetic (which would otherwise add a row of cells each way).
const CELL_OVER_REACH: f32 = 1.01;

/// Body indices below this are exact as `f32`.
const LANE_EXACT_BODIES: u32 = 1 << 24;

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

impl SoftContacts {
    /// Takes a new snapshot from `(id, point)` pairs in ascending id order.
    ///
    /// Only points whose box reaches the bounding box of another body can touch anything, so only
    /// those enter the grid (a body-level broad phase: bodies apart from each other cost nothing).
    /// [`Self::index_of_global`] maps an id to its index in the snapshot, if it is there.
    pub fn rebuild(&mut self, points: impl IntoIterator<Item = (u32, ContactPoint)>) {
        let mut incoming = std::mem::take(&mut self.incoming);
        incoming.clear();
        incoming.extend(points);
        let mut bounds = std::mem::take(&mut self.body_bounds);
        bounds.clear();
        for (_, p) in &incoming {
            let body = p.body as usize;
            if bounds.len() <= body {
                bounds.resize(body + 1, None);
            }
            let (lo, hi) = point_box(p.position, p.radius);
            let b = bounds[body].get_or_insert((lo, hi));
            *b = (b.0.min(lo), b.1.max(hi));
        }
        let near = incoming
            .iter()
            .copied()
            .filter(|(_, p)| near_another_body(&bounds, p.body, p.position, p.radius));
        self.take_points(near);
        self.body_bounds = bounds;
        self.incoming = incoming;
        self.finish();
    }

    /// Takes a new snapshot from the points already known to be near another body: `bounds` are
    /// the bodies' bounds (by body index: the union of their point boxes) and `near` yields, in
    /// ascending id order, at least every point that touches a point of another body (for
    /// example those [`near_another_body`] or [`SharedCells`] select). Its contacts and
    /// responses are those of [`Self::rebuild`] over every point, for a caller that filters
    /// faster.
    pub fn rebuild_from_near(
        &mut self,
        bounds: Vec<Option<(Vec3, Vec3)>>,
        near: impl IntoIterator<Item = (u32, ContactPoint)>,
    ) {
        self.body_bounds = bounds;
        self.take_points(near);
        self.finish();
    }

    /// [`Self::rebuild_from_near`] for points binned in the cells of `cells` already, body by
    /// body in ascending id order: each point comes with the cell [`SharedCells::add`] or
    /// [`SharedCells::cells_of`] gave it, and the snapshot's grid takes those cells instead of
    /// binning the points again. Same contacts and responses, whatever `workers` share the work.
    pub fn rebuild_from_near_in_cells<'a, F: Fn(u32) -> ContactPoint + Send + 'a>(
        &mut self,
        bounds: Vec<Option<(Vec3, Vec3)>>,
        cells: &SharedCells,
        near: impl IntoIterator<Item = NearBody<'a, F>>,
        workers: &dyn Workers,
    ) {
        self.body_bounds = bounds;
        let near: Vec<NearBody<'a, F>> = near.into_iter().collect();
        let total = near.iter().map(|body| body.points.len()).sum();
        for body in &near {
            assert_eq!(body.points.len(), body.cells.len(), "one cell per point");
            debug_assert!(body.points.windows(2).all(|w| w[0] < w[1]), "ids must ascend");
        }
        debug_assert!(
            near.windows(2)
                .all(|w| match (w[0].points.last(), w[1].points.first()) {
                    (Some(&a), Some(&b)) => w[0].first_id + a < w[1].first_id + b,
                    _ => true,
                }),
            "ids must ascend"
        );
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
        self.ids.resize(total, 0);
        self.points.resize(total, unset);
        self.positions.resize(total, Vec3::ZERO);
        self.point_cells.resize(total, 0);
        self.radii_by_point.resize(total, 0.0);
        self.bodies_by_point.resize(total, 0.0);
        // Each body's points into its own stretch of the lists, the bodies shared among the
        // workers; each stretch's largest radius, and whether its bodies fit the lanes, beside it.
        let mut stretches = Vec::with_capacity(near.len());
        let mut rest = (
            &mut self.ids[..],
            &mut self.points[..],
            &mut self.positions[..],
            &mut self.point_cells[..],
            &mut self.radii_by_point[..],
            &mut self.bodies_by_point[..],
        );
        for body in near {
            let n = body.points.len();
            let (ids, rest_ids) = std::mem::take(&mut rest.0).split_at_mut(n);
            let (points, rest_points) = std::mem::take(&mut rest.1).split_at_mut(n);
            let (positions, rest_positions) = std::mem::take(&mut rest.2).split_at_mut(n);
            let (cells, rest_cells) = std::mem::take(&mut rest.3).split_at_mut(n);
            let (radii, rest_radii) = std::mem::take(&mut rest.4).split_at_mut(n);
            let (bodies, rest_bodies) = std::mem::take(&mut rest.5).split_at_mut(n);
            rest = (
                rest_ids,
                rest_points,
                rest_positions,
                rest_cells,
                rest_radii,
                rest_bodies,
            );
            stretches.push((body, (ids, points, positions, cells, radii, bodies), (0.0f32, true)));
        }
        for_each_item(workers, &mut stretches, |_, (body, out, found)| {
            let (ids, points, positions, cells, radii, bodies) = out;
            // Found in locals: the stretches lie side by side, written from different threads.
            let (mut largest, mut fit) = (0.0f32, true);
            for (k, &i) in body.points.iter().enumerate() {
                let point = (body.point)(i);
                (ids[k], points[k], positions[k]) = (body.first_id + i, point, point.position);
                (radii[k], bodies[k]) = (point.radius, point.body as f32);
                largest = largest.max(point.radius);
                fit &= point.body < LANE_EXACT_BODIES;
            }
            cells.copy_from_slice(body.cells);
            *found = (largest, fit);
        });
        self.max_radius = stretches.iter().fold(0.0, |largest, (.., found)| largest.max(found.0));
        self.bodies_fit_lanes = stretches.iter().all(|(.., found)| found.1);
        let dims = cells.dims.map(|d| d as i32);
        self.grid.rebuild_in_cells(
            cells.origin,
            cells.cell,
            dims,
            &self.positions,
            &self.point_cells,
            [
                (&self.radii_by_point[..], &mut self.radii_in_cell_order),
                (&self.bodies_by_point[..], &mut self.bodies_in_cell_order),
            ],
            workers,
        );
        self.clear_contacts();
    }

    /// The snapshot's points, from `(id, point)` pairs in ascending id order.
    fn take_points(&mut self, points: impl IntoIterator<Item = (u32, ContactPoint)>) {
        self.ids.clear();
        self.points.clear();
        for (id, p) in points {
            debug_assert!(self.ids.last().is_none_or(|&last| last < id), "ids must ascend");
            self.ids.push(id);
            self.points.push(p);
        }
    }

    /// The bodies' bounds the last snapshot was taken with, to be reused for the next one.
    pub fn take_body_bounds(&mut self) -> Vec<Option<(Vec3, Vec3)>> {
        std::mem::take(&mut self.body_bounds)
    }

    /// Ids of the snapshot's points, ascending.
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// The grid and the contact counts over the snapshot's points.
    fn finish(&mut self) {
        self.take_positions();
        // Two boxes can only touch if their centres are within 2 · max radius on every axis.
        // Contact points lie in thin layers where bodies meet, spread over a large volume: a
        // dense grid keeps the cells at the contact reach there.
        self.grid
            .rebuild_with_density(&self.positions, (CELL_OVER_REACH * 2.0 * self.max_radius).max(1e-6), 32);
        self.finish_columns();
    }

    /// The points' positions and largest radius.
    fn take_positions(&mut self) {
        self.positions.clear();
        self.positions.extend(self.points.iter().map(|p| p.position));
        self.max_radius = self.points.iter().map(|p| p.radius).fold(0.0, f32::max);
    }

    /// The columns in the grid's cell order beside its positions, and the contact counts.
    fn finish_columns(&mut self) {
        self.bodies_fit_lanes = self.points.iter().all(|p| p.body < LANE_EXACT_BODIES);
        let in_cell_order = self.grid.sorted_points();
        let slack = std::iter::repeat_n(0.0, PointGrid::ROW_SLACK);
        self.radii_in_cell_order.clear();
        self.radii_in_cell_order.extend(
            in_cell_order
                .iter()
                .map(|&j| self.points[j as usize].radius)
                .chain(slack.clone()),
        );
        self.bodies_in_cell_order.clear();
        self.bodies_in_cell_order.extend(
            in_cell_order
                .iter()
                .map(|&j| self.points[j as usize].body as f32)
                .chain(slack),
        );
        self.clear_contacts();
    }

    /// No contacts yet: the counts and lists of a snapshot just taken.
    fn clear_contacts(&mut self) {
        self.contact_counts.clear();
        self.contact_counts.resize(self.points.len(), 0);
        self.contacts.clear();
        self.contact_start.clear();
        self.contact_start.resize(self.points.len() + 1, 0);
    }

    /// Finds every point's contacts, which [`Self::response`] needs: each touching pair once
    /// (from the point that comes first in the grid's cell order), the cell order cut into parts
    /// that `workers` share; then each point's contacts, as that point sees them. The result does
    /// not depend on the workers. Each point's contacts are kept in ascending order of the other
    /// point, so that their sum does not depend on the grid.
    pub fn count_all_contacts(&mut self, workers: &dyn Workers) {
        // Parts small enough to balance between the members, large enough to cost little each.
        #[cfg(not(test))]
        const SLOTS_PER_PART: usize = 2048;
        // Small parts in tests, so that their snapshots are split too.
        #[cfg(test)]
        const SLOTS_PER_PART: usize = 32;
        let slots = self.points.len();
        let parts = slots.div_ceil(SLOTS_PER_PART).max(1);
        let mut found = std::mem::take(&mut self.found);
        found.resize_with(parts, Vec::new);
        found.truncate(parts);
        {
            let shared = &*self;
            for_each_item(workers, &mut found, |part, pairs| {
                pairs.clear();
                let first = part * SLOTS_PER_PART;
                run_in_widest_lanes(PairSearch {
                    contacts: shared,
                    slots: first..(first + SLOTS_PER_PART).min(slots),
                    found: pairs,
                });
            });
        }
        // Each pair into both points' lists (a counting sort by point), each list then in
        // ascending order of the other point, with the contact as that point sees it.
        let mut counts = std::mem::take(&mut self.contact_counts);
        counts.clear();
        counts.resize(self.points.len(), 0);
        for &(a, b, _) in found.iter().flatten() {
            counts[a as usize] += 1;
            counts[b as usize] += 1;
        }
        self.contact_start.clear();
        self.contact_start.push(0);
        let mut total = 0;
        self.contact_start.extend(counts.iter().map(|&n| {
            total += n;
            total
        }));
        let mut contacts = std::mem::take(&mut self.contacts);
        let unset = PointContact {
            normal: Vec3::ZERO,
            depth: 0.0,
        };
        contacts.clear();
        contacts.resize(total as usize, (0, unset));
        let mut cursor = std::mem::take(&mut self.cursor);
        cursor.clear();
        cursor.extend_from_slice(&self.contact_start[..self.points.len()]);
        for &(a, b, contact) in found.iter().flatten() {
            // The other point sees the opposite normal (`point_contact` both ways round; the
            // subtraction from zero keeps the zero components +0, as it gives them).
            let seen_by_b = PointContact {
                normal: Vec3::ZERO - contact.normal,
                depth: contact.depth,
            };
            for (i, j, contact) in [(a, b, contact), (b, a, seen_by_b)] {
                contacts[cursor[i as usize] as usize] = (j, contact);
                cursor[i as usize] += 1;
            }
        }
        // Each list in ascending order of the other point, the points in parts the workers share.
        let starts = &self.contact_start;
        let mut parts = Vec::with_capacity(parts);
        let (mut rest, mut first) = (&mut contacts[..], 0);
        while first < slots {
            let end = (first + SLOTS_PER_PART).min(slots);
            let (part, tail) = rest.split_at_mut((starts[end] - starts[first]) as usize);
            parts.push((first..end, part));
            (rest, first) = (tail, end);
        }
        for_each_item(workers, &mut parts, |_, (points, part)| {
            let base = starts[points.start];
            for i in points.clone() {
                let (start, end) = ((starts[i] - base) as usize, (starts[i + 1] - base) as usize);
                if end - start > 1 {
                    part[start..end].sort_unstable_by_key(|&(j, _)| j);
                }
            }
        });
        self.cursor = cursor;
        self.found = found;
        self.contact_counts = counts;
        self.contacts = contacts;
    }

    /// Snapshot index of the point with this id, if it is in the snapshot.
    pub fn index_of_global(&self, id: u32) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    /// Number of points in the snapshot.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the snapshot is empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Calls `visit(j, contact)` for every point `j` of another body whose box overlaps point `i`'s.
    pub fn for_each_contact(&self, i: usize, mut visit: impl FnMut(usize, PointContact)) {
        let p = self.points[i];
        let reach = p.radius + self.max_radius;
        self.grid.for_each_run(p.position, reach, |run| {
            for &j in &self.grid.sorted_points()[run] {
                let (j, q) = (j as usize, &self.points[j as usize]);
                if q.body == p.body {
                    continue;
                }
                if let Some(contact) = point_contact(p.position, p.radius, q.position, q.radius, i < j) {
                    visit(j, contact);
                }
            }
        });
    }

    /// The response of point `i` to all its contacts, summed in ascending order of the other
    /// point (so that the sum's bits depend only on the contacts, not on which other points the
    /// snapshot holds or how the grid is laid out). Needs [`Self::count_all_contacts`].
    pub fn response(&self, i: usize) -> SoftContactResponse {
        let range = self.contact_start[i] as usize..self.contact_start[i + 1] as usize;
        self.sum_responses(i, &self.contacts[range])
    }

    /// Calls `visit(i, response)` for every point `i` of `points` that touches another, in
    /// ascending order, with the response [`Self::response`] gives it (the same bits), the
    /// contacts computed a row of lanes at a time. Needs [`Self::count_all_contacts`].
    pub fn for_each_response(&self, points: std::ops::Range<usize>, visit: impl FnMut(usize, SoftContactResponse)) {
        assert!(
            points.start <= points.end && points.end <= self.len(),
            "the points are the snapshot's"
        );
        run_in_widest_lanes(Responses {
            contacts: self,
            points,
            visit,
        });
    }

    fn sum_responses(&self, i: usize, contacts: &[(u32, PointContact)]) -> SoftContactResponse {
        let p = self.points[i];
        let mut out = SoftContactResponse::default();
        for &(j, contact) in contacts {
            let j = j as usize;
            let q = &self.points[j];
            let share = contact_share(self.contact_counts[i] as f32, self.contact_counts[j] as f32);
            let friction = combine_friction(p.friction, q.friction);
            let (dv, dp) = soft_contact_response(
                contact,
                p.velocity,
                p.inverse_mass,
                q.velocity,
                q.inverse_mass,
                friction,
                share,
            );
            out.velocity_change += dv;
            out.position_change += dp;
            out.contacts += 1;
        }
        out
    }

    /// Every touching pair of point ids `(a, b)` with `a < b`, found through the broad phase.
    pub fn pairs(&self) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for i in 0..self.points.len() {
            self.for_each_contact(i, |j, _| {
                if i < j {
                    pairs.push((self.ids[i], self.ids[j]));
                }
            });
        }
        pairs.sort_unstable();
        pairs
    }

    /// The same pairs found by testing every pair of `points`: the reference the tests hold the
    /// broad phase to.
    pub fn pairs_brute_force(points: &[(u32, ContactPoint)]) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for (i, (id_p, p)) in points.iter().enumerate() {
            for (id_q, q) in &points[i + 1..] {
                if p.body != q.body && point_contact(p.position, p.radius, q.position, q.radius, true).is_some() {
                    pairs.push((*id_p.min(id_q), *id_p.max(id_q)));
                }
            }
        }
        pairs.sort_unstable();
        pairs
    }
}

/// The responses of a range of snapshot points: see [`SoftContacts::for_each_response`].
struct Responses<'a, F> {
    contacts: &'a SoftContacts,
    points: std::ops::Range<usize>,
    visit: F,
}

crate::lane_kernel!(Responses<'_, F> where [F: FnMut(usize, SoftContactResponse)] => (), |kernel| sum_responses_in_lanes::<W, F>(kernel));

/// Each contact of the points, a row of lanes at a time, as [`SoftContacts::sum_responses`]
/// computes it one at a time (the same operations, in [`soft_contact_response_in`]); then each
/// point's sum in the order of its list.
#[inline(always)]
fn sum_responses_in_lanes<W: Real, F: FnMut(usize, SoftContactResponse)>(responses: Responses<'_, F>) {
    let Responses {
        contacts,
        points,
        mut visit,
    } = responses;
    let (starts, entries) = (&contacts.contact_start, &contacts.contacts);
    let (snapshot, counts) = (&contacts.points, &contacts.contact_counts);
    let lanes = W::LANES;
    let (mut e, end) = (starts[points.start] as usize, starts[points.end] as usize);
    // The point whose contacts are being summed, and their sum so far.
    let (mut owner, mut sum) = (points.start, SoftContactResponse::default());
    let mut mine = [0usize; 16];
    // Per lane: the contact (normal, depth), then each point's velocity, inverse mass,
    // friction and contact count (an `f32`, exact), the own point's first. Loaded one by one
    // from the points: gathers would need columns of their own, which cost what they save.
    let mut columns = [[0.0f32; 16]; 16];
    while e < end {
        let taken = (end - e).min(lanes);
        let mut i = owner;
        for lane in 0..lanes {
            // Lanes past the end repeat the last contact; their results are not used.
            let at = e + lane.min(taken - 1);
            while starts[i + 1] as usize <= at {
                i += 1;
            }
            let (j, contact) = entries[at];
            let (p, q) = (&snapshot[i], &snapshot[j as usize]);
            mine[lane] = i;
            let values = [
                contact.normal.x,
                contact.normal.y,
                contact.normal.z,
                contact.depth,
                p.velocity.x,
                p.velocity.y,
                p.velocity.z,
                p.inverse_mass,
                p.friction,
                counts[i] as f32,
                q.velocity.x,
                q.velocity.y,
                q.velocity.z,
                q.inverse_mass,
                q.friction,
                counts[j as usize] as f32,
            ];
            for (column, value) in columns.iter_mut().zip(values) {
                column[lane] = value;
            }
        }
        // (No closures: they would not inherit the vector target features.)
        let [
            nx,
            ny,
            nz,
            depth,
            vix,
            viy,
            viz,
            inverse_mass_i,
            friction_i,
            count_i,
            vjx,
            vjy,
            vjz,
            inverse_mass_j,
            friction_j,
            count_j,
        ] = &columns;
        let (vel_i, vel_j) = (
            V3::new(W::load(vix, 0), W::load(viy, 0), W::load(viz, 0)),
            V3::new(W::load(vjx, 0), W::load(vjy, 0), W::load(vjz, 0)),
        );
        let (count_i, count_j) = (W::load(count_i, 0), W::load(count_j, 0));
        let (friction_i, friction_j) = (W::load(friction_i, 0), W::load(friction_j, 0));
        let (inverse_mass_i, inverse_mass_j) = (W::load(inverse_mass_i, 0), W::load(inverse_mass_j, 0));
        let (share, friction) = (
            contact_share(count_i, count_j),
            combine_friction_in(friction_i, friction_j),
        );
        let (dv, dp) = soft_contact_response_in::<W>(
            V3::new(W::load(nx, 0), W::load(ny, 0), W::load(nz, 0)),
            W::load(depth, 0),
            vel_i,
            inverse_mass_i,
            vel_j,
            inverse_mass_j,
            friction,
            share,
        );
        let mut changes = [[0.0f32; 16]; 6];
        let [dvx, dvy, dvz, dpx, dpy, dpz] = &mut changes;
        for (change, out) in [
            (dv.x, dvx),
            (dv.y, dvy),
            (dv.z, dvz),
            (dp.x, dpx),
            (dp.y, dpy),
            (dp.z, dpz),
        ] {
            change.store(out, 0);
        }
        for lane in 0..taken {
            let i = mine[lane];
            if i != owner {
                if sum.contacts > 0 {
                    visit(owner, sum);
                }
                (owner, sum) = (i, SoftContactResponse::default());
            }
            let [dvx, dvy, dvz, dpx, dpy, dpz] = &changes;
            sum.velocity_change += Vec3::new(dvx[lane], dvy[lane], dvz[lane]);
            sum.position_change += Vec3::new(dpx[lane], dpy[lane], dpz[lane]);
            sum.contacts += 1;
        }
        e += taken;
    }
    if sum.contacts > 0 {
        visit(owner, sum);
    }
}

/// The touching pairs found from a range of slots of the grid's cell order: for each point
/// there, the points after it in the rows of cells within its reach, a row of lanes at a time.
struct PairSearch<'a> {
    contacts: &'a SoftContacts,
    slots: std::ops::Range<usize>,
    found: &'a mut Vec<(u32, u32, PointContact)>,
}

crate::lane_kernel!(PairSearch<'_> => (), |kernel| find_pairs::<W>(kernel));

/// Appends every touching pair `(i, j, contact)` (snapshot indices, the contact as `i` sees it)
/// found from the points in the search's slots. A pair touches when the bodies differ and
/// [`point_contact`]'s overlap test holds, computed here in lanes with the same operations (so
/// with the same answer, which is also the same both ways round).
#[inline(always)]
fn find_pairs<W: Real>(search: PairSearch) {
    let PairSearch {
        contacts,
        slots,
        found: out,
    } = search;
    // Appended to a list of its own, handed back at the end: the parts' lists lie side by
    // side, and a length written at every pair would bounce between the threads.
    let mut own = std::mem::take(out);
    let found = &mut own;
    let grid = &contacts.grid;
    let ([xs, ys, zs], points) = (grid.sorted_positions(), grid.sorted_points());
    let (radii, bodies) = (&contacts.radii_in_cell_order, &contacts.bodies_in_cell_order);
    let lanes = W::LANES;
    // Rows of lanes may run past a run's end by up to `lanes - 1`, into the slack.
    assert!(
        lanes <= PointGrid::ROW_SLACK
            && [xs, ys, zs, radii, bodies]
                .iter()
                .all(|a| a.len() >= points.len() + lanes),
        "the cell-ordered columns keep a row of lanes of slack"
    );
    let (zero, bodies_fit_lanes) = (W::splat(0.0), contacts.bodies_fit_lanes);
    // Every point of a cell is within half a cell of its centre (a little more for the rounding)
    // and reaches at most twice the largest radius from there.
    let half = 0.5 * grid.cell_size() * (1.0 + 1e-4) + 2.0 * contacts.max_radius;
    // Cells wider than the contact reach, with room for the rounding of the binning (a few ulps
    // of a coordinate of up to `dims` cells), as the snapshots' are (`CELL_OVER_REACH`): every
    // point a cell's points can touch is in the cells next to it, found without dividing.
    let dims = grid.dims();
    let widest = dims.iter().copied().max().unwrap_or(1) as f32;
    let next_cells_suffice =
        2.0 * contacts.max_radius * (1.0 + 1e-3) + grid.cell_size() * widest * 8.0 * f32::EPSILON < grid.cell_size();
    // The rows of cells a cell's points search, found once per cell: the own row first.
    let mut rows = Vec::with_capacity(9);
    let mut slot = slots.start;
    while slot < slots.end {
        let own = grid.cell_of(Vec3::new(xs[slot], ys[slot], zs[slot]));
        // (At least one slot: were a point's bin not its cell, the search would still end.)
        let cell_end = grid.cell_slots(own).end.clamp(slot + 1, slots.end);
        let (lo, hi) = if next_cells_suffice {
            (
                own.map(|c| (c - 1).max(0)),
                std::array::from_fn(|a| (own[a] + 1).min(dims[a] - 1)),
            )
        } else {
            grid.cells_within(grid.cell_centre(own), half)
        };
        // Rows before the cell's own (in z, then y) hold only earlier slots; in its own row,
        // each point searches only the slots after its own.
        rows.clear();
        for z in own[2]..=hi[2] {
            let first_y = if z == own[2] { own[1] } else { lo[1] };
            for y in first_y..=hi[1] {
                rows.push(grid.row_slots(lo[0], hi[0], y, z));
            }
        }
        for slot in slot..cell_end {
            let (p, radius, body) = (Vec3::new(xs[slot], ys[slot], zs[slot]), radii[slot], bodies[slot]);
            let (px, py, pz, pr, pb) = (
                W::splat(p.x),
                W::splat(p.y),
                W::splat(p.z),
                W::splat(radius),
                W::splat(body),
            );
            let own_index = points[slot];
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
                    let (qx, qy, qz, qr, qb) = unsafe {
                        (
                            W::load_unchecked(xs, start),
                            W::load_unchecked(ys, start),
                            W::load_unchecked(zs, start),
                            W::load_unchecked(radii, start),
                            W::load_unchecked(bodies, start),
                        )
                    };
                    // `point_contact(p, radius, q, q_radius)`'s test: 0 < reach - |q - p| on
                    // every axis.
                    let reach = pr + qr;
                    let overlaps = W::and(
                        W::and(zero.lt(reach - (qx - px).abs()), zero.lt(reach - (qy - py).abs())),
                        zero.lt(reach - (qz - pz).abs()),
                    );
                    let taken = (run.end - start).min(lanes);
                    let mut touching = W::bits(overlaps) & lanes::first_lanes::<W>(taken);
                    if bodies_fit_lanes {
                        touching &= !W::bits(W::and(qb.le(pb), qb.ge(pb)));
                    }
                    while touching != 0 {
                        let lane = touching.trailing_zeros() as usize;
                        touching &= touching - 1;
                        let (other, slot) = (points[start + lane], start + lane);
                        if !bodies_fit_lanes
                            && contacts.points[other as usize].body == contacts.points[own_index as usize].body
                        {
                            continue;
                        }
                        // From the columns just loaded (copies of the point's own position and
                        // radius), not the point itself, which lies elsewhere in memory.
                        let q = Vec3::new(xs[slot], ys[slot], zs[slot]);
                        // Some: the lanes ran the same test.
                        if let Some(contact) = point_contact(p, radius, q, radii[slot], own_index < other) {
                            found.push((own_index, other, contact));
                        }
                    }
                    start += lanes;
                }
            }
        }
        slot = cell_end;
    }
    *out = own;
}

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
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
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
        const CELLS_PER_PART: usize = 16384;
        // Small parts in tests, so that their grids are split too.
        #[cfg(test)]
        const CELLS_PER_PART: usize = 40;
        let [nx, ny, nz] = dims;
        let len = self.lowest.len();
        self.next_lowest.resize(len, T::ZERO);
        self.next_highest.resize(len, T::ZERO);
        // Along x, then y, then z: the stride between neighbours along each axis. Each pass
        // writes the next values beside the current ones, which then trade places.
        for (stride, along) in [(1, nx), (nx, ny), (nx * ny, nz)] {
            if along > 1 {
                let (lowest, highest) = (&self.lowest, &self.highest);
                let mut parts: Vec<_> = self
                    .next_lowest
                    .chunks_mut(CELLS_PER_PART)
                    .zip(self.next_highest.chunks_mut(CELLS_PER_PART))
                    .collect();
                for_each_item(workers, &mut parts, |part, (next_lowest, next_highest)| {
                    let first = part * CELLS_PER_PART;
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
        // A margin over the reach for the rounding of the cell arithmetic.
        let mut cell = (reach * 1.01).max(extent.max_element() / 1024.0).max(1e-6);
        let dims = |cell: f32| extent.to_array().map(|e| (e / cell).floor() as usize + 1);
        while dims(cell).iter().product::<usize>() > Self::MAX_CELLS_PER_POINT * points + 64 {
            cell *= 1.25;
        }
        (self.origin, self.cell, self.dims) = (lo, cell, dims(cell));
        self.narrow.reset(self.cell_count());
        self.is_wide = false;
    }

    fn cell_count(&self) -> usize {
        self.dims.iter().product()
    }

    fn cell_of(&self, p: Vec3) -> [usize; 3] {
        // Truncation is the floor for the non-negative values kept (`floor` is a library call).
        let c = (p - self.origin) / self.cell;
        std::array::from_fn(|a| (c[a].max(0.0) as usize).min(self.dims[a] - 1))
    }

    fn index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Marks a point of `body` at `position`; returns its cell.
    #[inline]
    pub fn add(&mut self, body: u32, position: Vec3) -> u32 {
        let cell = self.cell_index_of(position);
        self.mark(body, cell);
        cell
    }

    /// Whether [`Self::cell_in_lanes`] gives every cell exactly (below 2^24 cells).
    pub(crate) fn cells_in_lanes_are_exact(&self) -> bool {
        self.cell_count() < 1 << 24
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
        // Cell indices are computed in `f32`, exact below 2^24.
        if self.cells_in_lanes_are_exact() {
            run_in_widest_lanes(CellsOf {
                cells: self,
                positions,
                indices,
                out,
            });
        } else {
            let [x, y, z] = positions;
            for (out, &i) in out.iter_mut().zip(indices) {
                let i = i as usize;
                *out = self.cell_index_of(Vec3::new(x[i], y[i], z[i]));
            }
        }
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
    /// The cells are cut into parts that `workers` share (the result does not depend on them).
    pub fn finish(&mut self, workers: &dyn Workers) {
        if self.is_wide {
            self.wide.finish(self.dims, workers);
        } else {
            self.narrow.finish(self.dims, workers);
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
    let mut found = [0.0f32; 16];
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
        cells.cell_in_lanes(p).store(&mut found, 0);
        for (out, &c) in out[k..k + lanes].iter_mut().zip(&found) {
            *out = c as u32;
        }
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
        *out = cells.cell_in_lanes(p) as u32;
    }
}

impl SharedCells {
    /// `index(cell_of(p))` in lanes, as an `f32` (exact below 2^24 cells).
    #[inline(always)]
    pub(crate) fn cell_in_lanes<R: Real>(&self, p: V3<R>) -> R {
        let [nx, ny, nz] = self.dims;
        let cx = cell_coordinate(p.x, self.origin.x, self.cell, nx);
        let cy = cell_coordinate(p.y, self.origin.y, self.cell, ny);
        let cz = cell_coordinate(p.z, self.origin.z, self.cell, nz);
        cx + R::splat(nx as f32) * (cy + R::splat(ny as f32) * cz)
    }
}

/// `((value - origin) / cell).max(0) as usize).min(cells - 1)` in lanes, as an `f32`: the same
/// division, NaN and values below the grid to the first cell, past it to the last, and the floor
/// taken exactly by rounding through 2^23 (exact for the at most 1,025 cells an axis has).
#[inline(always)]
fn cell_coordinate<R: Real>(value: R, origin: f32, cell: f32, cells: usize) -> R {
    let last = (cells - 1) as f32;
    let c = (value - R::splat(origin)) / R::splat(cell);
    let c = R::select(c.ge(R::splat(0.0)), c, R::splat(0.0));
    let c = R::select(c.lt(R::splat(last + 1.0)), c, R::splat(last + 1.0));
    let big = R::splat(8_388_608.0);
    let rounded = (c + big) - big;
    let floor = R::select(c.lt(rounded), rounded - R::splat(1.0), rounded);
    R::select(floor.lt(R::splat(last)), floor, R::splat(last))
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

/// The box of a point: its centre less and plus its radius.
#[inline]
pub fn point_box(position: Vec3, radius: f32) -> (Vec3, Vec3) {
    (position - Vec3::splat(radius), position + Vec3::splat(radius))
}

/// Whether a point's box overlaps (closed) the bounds of a body other than its own: the
/// body-level broad phase of the soft-soft stage.
#[inline]
pub fn near_another_body(bounds: &[Option<(Vec3, Vec3)>], body: u32, position: Vec3, radius: f32) -> bool {
    let (lo, hi) = point_box(position, radius);
    bounds.iter().enumerate().any(|(other, b)| {
        other != body as usize && b.is_some_and(|(blo, bhi)| boxes_overlap::<f32>(lo.into(), hi.into(), blo, bhi))
    })
}

/// Whether the box `lo..=hi` (one per lane) overlaps the closed box `blo..=bhi`.
#[inline(always)]
pub(crate) fn boxes_overlap<R: Real>(lo: V3<R>, hi: V3<R>, blo: Vec3, bhi: Vec3) -> R::Mask {
    let (blo, bhi) = (V3::<R>::splat(blo), V3::<R>::splat(bhi));
    let below = R::and(R::and(lo.x.le(bhi.x), lo.y.le(bhi.y)), lo.z.le(bhi.z));
    let above = R::and(R::and(hi.x.ge(blo.x), hi.y.ge(blo.y)), hi.z.ge(blo.z));
    R::and(below, above)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn broad_phase_finds_exactly_the_all_pairs_contacts(
            raw in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0.01f32..0.15, 0u32..4), 0..250),
            shift in 0.0f32..3.0,
        ) {
            let points: Vec<(u32, ContactPoint)> = raw.iter().enumerate().map(|(i, &(x, y, z, radius, body))| (i as u32, ContactPoint {
                // Body 3 is moved aside, sometimes out of reach of the others.
                position: Vec3::new(x + if body == 3 { shift } else { 0.0 }, y, z),
                velocity: Vec3::ZERO,
                radius,
                inverse_mass: 1.0,
                friction: 0.5,
                body,
            })).collect();
            let mut contacts = SoftContacts::default();
            contacts.rebuild(points.iter().copied());
            prop_assert_eq!(contacts.pairs(), SoftContacts::pairs_brute_force(&points));
            // The contacts the responses use (each pair found once, from one side) are every
            // point's own, in ascending order of the other point, on one thread or two.
            contacts.count_all_contacts(if shift < 1.5 { &crate::parallel::OneThread } else { &crate::parallel::TwoThreads });
            for i in 0..contacts.len() {
                let mut own = Vec::new();
                contacts.for_each_contact(i, |j, contact| own.push((j as u32, contact)));
                own.sort_unstable_by_key(|&(j, _)| j);
                let range = contacts.contact_start[i] as usize..contacts.contact_start[i + 1] as usize;
                prop_assert_eq!(&contacts.contacts[range], &own[..]);
                prop_assert_eq!(contacts.contact_counts[i] as usize, own.len());
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// A point is near exactly when one of the 27 cells around its own holds a point of
        /// another body (brute force over every pair of points), and every point with a contact
        /// is near. Body indices from 65,534 on cross the 16 bits the cells start with, some
        /// after cells have been marked.
        #[test]
        fn shared_cells_mark_exactly_the_points_with_another_body_around(
            raw in prop::collection::vec((0.0f32..0.5, 0.0f32..0.3, 0.0f32..0.4, 0u32..4), 1..300),
            reach in 0.02f32..0.2,
            first_body in prop::sample::select(vec![0u32, 65_534]),
        ) {
            let positions: Vec<(u32, Vec3)> = raw.iter().map(|&(x, y, z, body)| (first_body + body, Vec3::new(x, y, z))).collect();
            let (lo, hi) = positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), (_, p)| (lo.min(*p), hi.max(*p)));
            let mut cells = SharedCells::default();
            cells.reset(lo, hi, reach, positions.len());
            let added: Vec<u32> = positions.iter().map(|&(body, p)| cells.add(body, p)).collect();
            cells.finish(if reach < 0.1 { &crate::parallel::OneThread } else { &crate::parallel::TwoThreads });
            for (&(body, p), &cell) in positions.iter().zip(&added) {
                let c = cells.cell_of(p);
                let around = positions.iter().any(|&(other, q)| {
                    let d = cells.cell_of(q);
                    other != body && (0..3).all(|a| c[a].abs_diff(d[a]) <= 1)
                });
                prop_assert_eq!(cells.is_near_in(body, cell), around, "point {} of body {}", p, body);
                let touches = positions.iter().any(|&(other, q)| other != body && ((q - p).abs().max_element() < reach));
                prop_assert!(!touches || cells.is_near_in(body, cell));
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The cells found in lanes are the cells `add` marks, for points inside the grid, outside
        /// it on any side, on cell boundaries and NaN.
        #[test]
        fn cells_in_lanes_are_the_cells_points_are_added_to(
            raw in prop::collection::vec((-0.5f32..1.5, -0.5f32..1.5, -0.5f32..1.5, 0u32..8), 0..200),
            reach in 0.01f32..0.3,
        ) {
            let mut points: Vec<Vec3> = raw.iter().map(|&(x, y, z, kind)| match kind {
                // Exactly on a cell boundary, where the floor matters.
                0 => Vec3::new((x * 10.0).round() * reach * 1.01, y, z),
                1 => Vec3::new(x, f32::NAN, z),
                _ => Vec3::new(x, y, z),
            }).collect();
            points.push(Vec3::new(f32::INFINITY, f32::NEG_INFINITY, 1e30));
            let mut cells = SharedCells::default();
            cells.reset(Vec3::ZERO, Vec3::ONE, reach, points.len());
            let columns: [Vec<f32>; 3] = std::array::from_fn(|a| points.iter().map(|p| p[a]).collect());
            let indices: Vec<u32> = (0..points.len() as u32).rev().collect();
            let mut in_lanes = Vec::new();
            cells.cells_of([&columns[0], &columns[1], &columns[2]], &indices, &mut in_lanes);
            let added: Vec<u32> = indices.iter().map(|&i| cells.add(0, points[i as usize])).collect();
            prop_assert_eq!(in_lanes, added);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// A snapshot of the points `SharedCells` keeps, binned in its cells (the packed
        /// architecture's path), has the contacts of a snapshot of every point: the same pairs,
        /// and each point's list, as seen by that point.
        #[test]
        fn snapshot_in_shared_cells_has_every_contact(
            raw in prop::collection::vec((0.0f32..0.6, 0.0f32..0.4, 0.0f32..0.5, any::<bool>()), 3..250),
            radius in 0.01f32..0.08,
        ) {
            let reach = 2.0 * radius;
            // Some points exactly on the cells' boundaries, where binning twice could disagree.
            let on_boundary = |v: f32| (v / (reach * 1.01)).round() * reach * 1.01;
            // Three bodies, ids body after body.
            let mut all: Vec<(u32, ContactPoint)> = Vec::new();
            let mut firsts = Vec::new();
            for body in 0..3u32 {
                firsts.push(all.len() as u32);
                for &(x, y, z, snap) in raw.iter().skip(body as usize).step_by(3) {
                    let position = if snap { Vec3::new(on_boundary(x), y, on_boundary(z)) } else { Vec3::new(x, y, z) };
                    let point = ContactPoint { position, velocity: Vec3::ZERO, radius, inverse_mass: 1.0, friction: 0.5, body };
                    all.push((all.len() as u32, point));
                }
            }
            firsts.push(all.len() as u32);
            let mut every = SoftContacts::default();
            every.rebuild(all.iter().copied());
            every.count_all_contacts(&crate::parallel::OneThread);
            let (lo, hi) = all.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), (_, p)| (lo.min(p.position), hi.max(p.position)));
            let mut cells = SharedCells::default();
            cells.reset(lo, hi, reach, all.len());
            let mut kept: Vec<(Vec<u32>, Vec<u32>)> = Vec::new();
            for body in 0..3 {
                let own = &all[firsts[body] as usize..firsts[body + 1] as usize];
                let columns: [Vec<f32>; 3] = std::array::from_fn(|a| own.iter().map(|(_, p)| p.position[a]).collect());
                let indices: Vec<u32> = (0..own.len() as u32).collect();
                let mut in_cell = Vec::new();
                cells.cells_of([&columns[0], &columns[1], &columns[2]], &indices, &mut in_cell);
                for &k in &in_cell {
                    cells.mark(body as u32, k);
                }
                kept.push((indices, in_cell));
            }
            cells.finish(&crate::parallel::TwoThreads);
            for (body, (indices, in_cell)) in kept.iter_mut().enumerate() {
                let near: Vec<bool> = in_cell.iter().map(|&k| cells.is_near_in(body as u32, k)).collect();
                let mut flags = near.iter();
                indices.retain(|_| *flags.next().unwrap());
                let mut flags = near.iter();
                in_cell.retain(|_| *flags.next().unwrap());
            }
            let mut in_cells = SoftContacts::default();
            let all = &all;
            in_cells.rebuild_from_near_in_cells(Vec::new(), &cells, kept.iter().zip(&firsts).map(|((indices, in_cell), &first)| NearBody {
                first_id: first,
                points: indices,
                cells: in_cell,
                point: move |i: u32| all[(first + i) as usize].1,
            }), &crate::parallel::TwoThreads);
            in_cells.count_all_contacts(&crate::parallel::TwoThreads);
            prop_assert_eq!(in_cells.pairs(), every.pairs());
            let list_of = |contacts: &SoftContacts, k: usize| -> Vec<(u32, PointContact)> {
                let range = contacts.contact_start[k] as usize..contacts.contact_start[k + 1] as usize;
                contacts.contacts[range].iter().map(|&(j, c)| (contacts.ids[j as usize], c)).collect()
            };
            for (k, &id) in in_cells.ids().iter().enumerate() {
                // A point the bounds filter left out touches nothing.
                let expected = every.index_of_global(id).map_or(Vec::new(), |e| list_of(&every, e));
                prop_assert_eq!(list_of(&in_cells, k), expected);
            }
        }
    }

    proptest! {
        #[test]
        fn responses_in_lanes_are_the_responses_one_at_a_time(
            raw in prop::collection::vec(
                (0.0f32..0.5, 0.0f32..0.3, 0.0f32..0.4, -2.0f32..2.0, -2.0f32..2.0, 0u8..4, 0.0f32..1.0),
                2..200,
            ),
            radius in 0.02f32..0.08,
            cut in 0.0f64..1.0,
        ) {
            // Three bodies; velocities in x and y; some points pinned, frictions of every kind.
            let points: Vec<(u32, ContactPoint)> = raw
                .iter()
                .enumerate()
                .map(|(k, &(x, y, z, vx, vy, mass, friction))| {
                    let inverse_mass = if mass == 0 { 0.0 } else { 1.0 / mass as f32 };
                    let point = ContactPoint {
                        position: Vec3::new(x, y, z),
                        velocity: Vec3::new(vx, vy, 0.0),
                        radius,
                        inverse_mass,
                        friction,
                        body: k as u32 % 3,
                    };
                    (k as u32, point)
                })
                .collect();
            let mut contacts = SoftContacts::default();
            contacts.rebuild(points);
            contacts.count_all_contacts(&crate::parallel::TwoThreads);
            let bits = |r: SoftContactResponse| {
                let [a, b] = [r.velocity_change, r.position_change];
                ([a.x, a.y, a.z, b.x, b.y, b.z].map(f32::to_bits), r.contacts)
            };
            // The whole snapshot, and two ranges cut at a point that may have contacts.
            let len = contacts.len();
            let middle = (cut * len as f64) as usize;
            for range in [0..len, 0..middle, middle..len] {
                let mut seen = Vec::new();
                contacts.for_each_response(range.clone(), |i, response| seen.push((i, bits(response))));
                let expected: Vec<_> = range
                    .map(|i| (i, contacts.response(i)))
                    .filter(|(_, response)| response.contacts > 0)
                    .map(|(i, response)| (i, bits(response)))
                    .collect();
                prop_assert_eq!(seen, expected);
            }
        }
    }

    #[test]
    fn responses_conserve_momentum() {
        let mut contacts = SoftContacts::default();
        let pts: Vec<ContactPoint> = (0..60)
            .map(|i| ContactPoint {
                position: Vec3::new(
                    (i % 10) as f32 * 0.05,
                    (i / 10 % 2) as f32 * 0.05,
                    (i / 20) as f32 * 0.04,
                ),
                velocity: Vec3::new(if i / 20 == 0 { 1.0 } else { -0.5 }, 0.1 * i as f32, 0.0),
                radius: 0.03,
                inverse_mass: 1.0 / (1.0 + (i % 3) as f32),
                friction: 0.4,
                body: (i / 20) as u32,
            })
            .collect();
        contacts.rebuild(pts.iter().copied().enumerate().map(|(i, p)| (i as u32, p)));
        contacts.count_all_contacts(&crate::parallel::OneThread);
        let mut total = Vec3::ZERO;
        let mut touched = 0;
        for (id, p) in pts.iter().enumerate() {
            let Some(i) = contacts.index_of_global(id as u32) else {
                continue;
            };
            let r = contacts.response(i);
            total += r.velocity_change / p.inverse_mass;
            touched += r.contacts;
        }
        assert!(touched > 0);
        assert!(total.length() < 1e-5, "{total}");
    }
}

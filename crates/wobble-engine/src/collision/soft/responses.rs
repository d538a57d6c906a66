//! Each point's response to its contacts, summed in ascending order of the other point (so that
//! the sum's bits depend only on the contacts, not on which other points the snapshot holds or
//! how its grid is laid out): one point at a time, or a row of lanes of contacts at a time.

use std::ops::Range;

use glam::Vec3;

use super::{SoftContactResponse, SoftContacts};
use crate::collision::response::{
    PointContact, combine_friction, combine_friction_in, contact_share, soft_contact_response, soft_contact_response_in,
};
use crate::lanes::{Real, V3, run_in_widest_lanes};

impl SoftContacts {
    /// The response of point `i` to all its contacts.
    pub fn response(&self, i: usize) -> SoftContactResponse {
        let starts = &self.contacts.starts;
        let range = starts[i] as usize..starts[i + 1] as usize;
        self.sum_responses(i, &self.contacts.lists[range])
    }

    /// Calls `visit(i, response)` for every point `i` of `points` that touches another, in
    /// ascending order, with the response [`Self::response`] gives it (the same bits), the
    /// contacts computed a row of lanes at a time.
    pub fn for_each_response(&self, points: Range<usize>, visit: impl FnMut(usize, SoftContactResponse)) {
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
        let (points, counts) = (&self.snapshot.points, &self.contacts.counts);
        let p = points[i];
        let mut out = SoftContactResponse::default();
        for &(j, contact) in contacts {
            let j = j as usize;
            let q = &points[j];
            let share = contact_share(counts[i] as f32, counts[j] as f32);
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
}

/// The responses of a range of snapshot points: see [`SoftContacts::for_each_response`].
struct Responses<'a, F> {
    contacts: &'a SoftContacts,
    points: Range<usize>,
    visit: F,
}

crate::lane_kernel!(Responses<'_, F> where [F: FnMut(usize, SoftContactResponse)] => (), |responses| sum_responses_in_lanes::<W, F>(responses));

/// One row of contacts, lane by lane: what the response formula reads.
struct ContactRow {
    /// The point each lane's contact belongs to.
    owners: [usize; 16],
    /// Per quantity, its value in each lane: the contact (normal, depth), then each point's
    /// velocity, inverse mass, friction and contact count (an `f32`, exact), the own point's
    /// first.
    columns: [[f32; 16]; 16],
}

/// Each contact of the points, a row of lanes at a time, as [`SoftContacts::sum_responses`]
/// computes it one at a time (the same operations, in [`soft_contact_response_in`]): the row's
/// values gathered, the formula, then each lane's change added to its point's sum in the order
/// of its list.
#[inline(always)]
fn sum_responses_in_lanes<W: Real, F: FnMut(usize, SoftContactResponse)>(responses: Responses<'_, F>) {
    let Responses {
        contacts,
        points,
        mut visit,
    } = responses;
    let starts = &contacts.contacts.starts;
    let (mut e, end) = (starts[points.start] as usize, starts[points.end] as usize);
    // The point whose contacts are being summed, and their sum so far.
    let (mut owner, mut sum) = (points.start, SoftContactResponse::default());
    let mut row = ContactRow {
        owners: [0; 16],
        columns: [[0.0; 16]; 16],
    };
    let mut changes = [[0.0f32; 16]; 6];
    while e < end {
        let taken = (end - e).min(W::LANES);
        gather_row::<W>(contacts, e, taken, owner, &mut row);
        respond_in_lanes::<W>(&row.columns, &mut changes);
        let [dvx, dvy, dvz, dpx, dpy, dpz] = &changes;
        for lane in 0..taken {
            let i = row.owners[lane];
            if i != owner {
                if sum.contacts > 0 {
                    visit(owner, sum);
                }
                (owner, sum) = (i, SoftContactResponse::default());
            }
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

/// Loads contacts `first..first + taken` into `row`, the lanes past them repeating the last
/// (their results are not used). Loaded one by one from the points: gathers would need columns
/// of their own, which cost what they save.
#[inline(always)]
fn gather_row<W: Real>(contacts: &SoftContacts, first: usize, taken: usize, owner: usize, row: &mut ContactRow) {
    let (starts, lists, counts) = (
        &contacts.contacts.starts,
        &contacts.contacts.lists,
        &contacts.contacts.counts,
    );
    let points = &contacts.snapshot.points;
    let mut i = owner;
    for lane in 0..W::LANES {
        let at = first + lane.min(taken - 1);
        while starts[i + 1] as usize <= at {
            i += 1;
        }
        let (j, contact) = lists[at];
        let (p, q) = (&points[i], &points[j as usize]);
        row.owners[lane] = i;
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
        for (column, value) in row.columns.iter_mut().zip(values) {
            column[lane] = value;
        }
    }
}

/// The response formula on a row of contacts: per lane, the velocity and position change of
/// the own point (x, y, z of each), into `changes`.
#[inline(always)]
fn respond_in_lanes<W: Real>(columns: &[[f32; 16]; 16], changes: &mut [[f32; 16]; 6]) {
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
    ] = columns;
    let (vel_i, vel_j) = (
        V3::new(W::load(vix, 0), W::load(viy, 0), W::load(viz, 0)),
        V3::new(W::load(vjx, 0), W::load(vjy, 0), W::load(vjz, 0)),
    );
    let share = contact_share(W::load(count_i, 0), W::load(count_j, 0));
    let friction = combine_friction_in(W::load(friction_i, 0), W::load(friction_j, 0));
    let (dv, dp) = soft_contact_response_in::<W>(
        V3::new(W::load(nx, 0), W::load(ny, 0), W::load(nz, 0)),
        W::load(depth, 0),
        vel_i,
        W::load(inverse_mass_i, 0),
        vel_j,
        W::load(inverse_mass_j, 0),
        friction,
        share,
    );
    for (change, out) in [dv.x, dv.y, dv.z, dp.x, dp.y, dp.z].into_iter().zip(changes) {
        change.store(out, 0);
    }
}

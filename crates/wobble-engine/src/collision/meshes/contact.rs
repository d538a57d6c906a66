//! How a point, or a row of lanes, meets a mesh collider: each triangle near its path in the
//! stored order, with the contact formula every shape shares.

use glam::Vec3;

use super::{MOST_LANES, MeshMeeting, TriangleMesh, facing};
use crate::collision::shapes::{ShapeCollider, path_in_frame, path_meets_box, path_within, respond_to_surface};
use crate::lanes::{self, Real, V3};

/// How many times at most a point goes through a mesh's triangles in one step: a point that one
/// triangle moves after another has may have been moved back into that one, so it goes through
/// them again.
const PASSES: u32 = 3;

/// Metres added to a point's reach for rounding, so that the cull before the contact formula
/// leaves out only triangles that are clearly too far away.
const REACH_SLACK: f32 = 1e-5;

/// The walk's box is wider than the paths it holds by this fraction of the largest radius, so
/// that the small push of a resting contact keeps a point within it (a point pushed out of it
/// walks the mesh again on its own).
const WALK_MARGIN: f32 = 0.1;

/// How many times the size of its largest path (the sum of its box's sides) a row's box may be
/// and still be walked as one.
const SPREAD: f32 = 4.0;

/// The fewest lanes walked through a mesh as one row; fewer go one at a time.
const FEWEST_IN_A_ROW: u32 = 3;

/// The most triangles a walk lists for the passes after the first; a walk that meets more
/// walks the mesh again in every pass.
pub(super) const MOST_LISTED: usize = 512;

/// Collides the `near` lanes with `mesh`, the shape of `collider`, and returns the lanes that
/// touch it. Lanes spread far apart are split into groups of lanes close together (see
/// [`Lanes::groups`]); the mesh is walked once for the box that holds a group's paths, and a
/// lane that a triangle moves out of that box goes on alone through the triangles after it.
/// Groups of fewer than [`FEWEST_IN_A_ROW`] lanes go through it one lane at a time. Lanes
/// that two or more triangles move go through the mesh again, up to [`PASSES`] times. Every
/// lane gets the bits it gets alone, whatever its group.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn collide_with_mesh_of<R: Real>(
    position: &mut V3<R>,
    velocity: &mut V3<R>,
    radius: R,
    friction: f32,
    collider: &ShapeCollider,
    mesh: &TriangleMesh,
    near: R::Mask,
    dt: f32,
) -> R::Mask {
    let lanes = Lanes {
        radius,
        friction,
        collider,
        mesh,
        dt,
    };
    let start = Resume {
        first: 0,
        moved: lanes::no_lane::<R>(),
        again: lanes::no_lane::<R>(),
        pass: 0,
    };
    let one_group = |bits: u32| {
        let mut groups = [0u32; MOST_LANES];
        groups[0] = bits;
        (groups, 1)
    };
    let (groups, count) = if R::LANES == 1 {
        one_group(R::bits(near))
    } else {
        let path = path_in_frame(*position, *velocity, collider, dt);
        if lanes.spread(path, near) {
            lanes.groups(path, R::bits(near))
        } else {
            one_group(R::bits(near))
        }
    };
    let (mut alone, mut touched) = (0u32, lanes::no_lane::<R>());
    let mut listing = Listing::new();
    // One loop with one walk, not a closure: a closure would not take the kernel's target
    // features, and a second walk would double the kernel's code.
    for &group in &groups[..count] {
        if R::LANES > 1 && group.count_ones() < FEWEST_IN_A_ROW {
            alone |= group;
            continue;
        }
        let group = lanes::mask_of_bits::<R>(group);
        touched = R::or(
            touched,
            lanes.through_mesh(position, velocity, group, start, &mut listing),
        );
    }
    if alone != 0 {
        let fresh = |_| Resume {
            first: 0,
            moved: false,
            again: false,
            pass: 0,
        };
        let touched_alone = lanes.lanes_alone(position, velocity, alone, fresh);
        touched = R::or(touched, R::and(near, lanes::mask_of_bits::<R>(touched_alone)));
    }
    touched
}

/// What stays the same while a row goes through a mesh.
struct Lanes<'a, R: Real> {
    radius: R,
    friction: f32,
    collider: &'a ShapeCollider,
    mesh: &'a TriangleMesh,
    dt: f32,
}

/// Where a walk through the triangles starts: at triangle `first` of pass `pass`, the lanes
/// `moved` already moved by a triangle in this pass, and of those the lanes `again` moved by
/// two or more.
#[derive(Clone, Copy)]
struct Resume<M> {
    first: u32,
    moved: M,
    again: M,
    pass: u32,
}

/// Where the lanes start and end a step, in the collider's frame.
type Path<R> = (V3<R>, V3<R>);

/// What a walk did: the lanes it touched, and those to go through the mesh again.
struct Walked<M> {
    touched: M,
    again: M,
}

impl<R: Real> Lanes<'_, R> {
    /// Whether a row's `near` lanes are better split into groups (see [`Self::groups`]) than
    /// walked as one: fewer than [`FEWEST_IN_A_ROW`] of them, or
    /// paths spread over a box [`SPREAD`] times the size of the largest path's, so that most
    /// triangles a walk for the whole row finds are near none of them (a row of a lattice
    /// lying on a fine mesh). A point alone gets the same bits as in a row. `path` is the
    /// lanes' path in the collider's frame.
    #[inline(always)]
    fn spread(&self, path: Path<R>, near: R::Mask) -> bool {
        if R::bits(near).count_ones() < FEWEST_IN_A_ROW {
            return true;
        }
        let (lo, hi) = paths_box(path.0, path.1, self.radius, near);
        let largest = R::select(near, self.path_size(path), R::splat(0.0)).max_lane();
        let row = (hi - lo).element_sum();
        row.is_nan() || row > SPREAD * largest
    }

    /// Splits the lanes set in `lanes` into groups (bits, the first `.1` of `.0`) that are not
    /// spread (see [`Self::spread`]), lowest lanes first: a group starts at the lowest lane left
    /// and takes each lane after it whose path keeps the group's box within [`SPREAD`] times the
    /// size of its largest path. A lane whose path is not finite is a group of its own.
    #[inline(always)]
    fn groups(&self, path: Path<R>, lanes: u32) -> ([u32; MOST_LANES], usize) {
        let (start, end) = path;
        let size = self.path_size(path);
        let radius = V3::new(self.radius, self.radius, self.radius);
        let (lo, hi) = (start.min(end) - radius, start.max(end) + radius);
        let columns = columns_of([lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, size]);
        let lane_box = |lane: usize| {
            let corner = |k: usize| Vec3::new(columns[k][lane], columns[k + 1][lane], columns[k + 2][lane]);
            (corner(0), corner(3))
        };
        let finite = |(lo, hi): (Vec3, Vec3)| lo.is_finite() && hi.is_finite();
        let (mut groups, mut count) = ([0u32; MOST_LANES], 0);
        let mut left = lanes;
        while left != 0 {
            let first = left.trailing_zeros() as usize;
            let (mut lo, mut hi) = lane_box(first);
            let mut largest = columns[6][first];
            let mut members = 1u32 << first;
            let mut rest = if finite((lo, hi)) { left & !members } else { 0 };
            while rest != 0 {
                let lane = rest.trailing_zeros() as usize;
                rest &= rest - 1;
                let (lane_lo, lane_hi) = lane_box(lane);
                if !finite((lane_lo, lane_hi)) {
                    continue;
                }
                let (joined_lo, joined_hi) = (lo.min(lane_lo), hi.max(lane_hi));
                let joined_largest = largest.max(columns[6][lane]);
                if (joined_hi - joined_lo).element_sum() <= SPREAD * joined_largest {
                    (lo, hi, largest) = (joined_lo, joined_hi, joined_largest);
                    members |= 1 << lane;
                }
            }
            left &= !members;
            groups[count] = members;
            count += 1;
        }
        (groups, count)
    }

    /// The size of each lane's path by which [`Self::spread`] and [`Self::groups`] judge a
    /// box: its travel along the three axes and six radii.
    #[inline(always)]
    fn path_size(&self, (start, end): Path<R>) -> R {
        let travel = end - start;
        travel.x.abs() + travel.y.abs() + travel.z.abs() + self.radius * R::splat(6.0)
    }

    /// The `active` lanes through the mesh from `resume` on, pass after pass; returns the lanes
    /// that touch it. The triangles the walk finds for the first pass that starts at the first
    /// triangle are listed in `listing` (whatever it held before) for the passes after it.
    #[inline(always)]
    fn through_mesh(
        &self,
        position: &mut V3<R>,
        velocity: &mut V3<R>,
        active: R::Mask,
        resume: Resume<R::Mask>,
        listing: &mut Listing,
    ) -> R::Mask {
        let (mut active, mut resume) = (active, resume);
        listing.forget();
        let mut touched = lanes::no_lane::<R>();
        loop {
            let walked = self.walk(position, velocity, active, resume, listing);
            touched = R::or(touched, walked.touched);
            if R::bits(walked.again) == 0 || resume.pass + 1 >= PASSES {
                return touched;
            }
            active = walked.again;
            resume = Resume {
                first: 0,
                moved: lanes::no_lane::<R>(),
                again: lanes::no_lane::<R>(),
                pass: resume.pass + 1,
            };
        }
    }

    /// One pass of the `active` lanes through the triangles near their paths, in order, from
    /// `resume` on: those `listing` holds when it is complete, else those the walk finds for the
    /// box that holds the paths (a little wider, see [`WALK_MARGIN`]), which the
    /// walk lists when it starts at the first triangle.
    #[inline(always)]
    fn walk(
        &self,
        position: &mut V3<R>,
        velocity: &mut V3<R>,
        active: R::Mask,
        resume: Resume<R::Mask>,
        listing: &mut Listing,
    ) -> Walked<R::Mask> {
        if R::bits(active) == 0 {
            return Walked {
                touched: active,
                again: active,
            };
        }
        let path = path_in_frame(*position, *velocity, self.collider, self.dt);
        let (walk, triangles) = if listing.complete {
            (listing.walk, Triangles::Listed { next: 0 })
        } else {
            let (start, end) = path;
            let margin = (WALK_MARGIN * R::select(active, self.radius, R::splat(0.0)).max_lane()).max(0.0);
            let walk = widened(paths_box(start, end, self.radius, active), margin);
            let meeting = self.mesh.meeting(walk.0, walk.1, resume.first);
            if resume.first == 0 {
                listing.start(walk);
                (walk, Triangles::Listing(meeting))
            } else {
                (walk, Triangles::Walk(meeting))
            }
        };
        self.walk_through(position, velocity, (active, resume, path), walk, triangles, listing)
    }

    /// The pass of [`Self::walk`] through `triangles` (ascending) for the box `walk`, of the
    /// `active` lanes on their paths `path` (in the collider's frame) from `resume` on. Lanes
    /// that leave the walk's box finish their passes alone.
    #[inline(always)]
    fn walk_through(
        &self,
        position: &mut V3<R>,
        velocity: &mut V3<R>,
        (active, resume, path): (R::Mask, Resume<R::Mask>, Path<R>),
        walk: (Vec3, Vec3),
        mut triangles: Triangles,
        listing: &mut Listing,
    ) -> Walked<R::Mask> {
        let Self {
            radius,
            friction,
            collider,
            mesh,
            dt,
        } = *self;
        let (mut start, mut end) = path;
        let half_thickness = mesh.sides().half_thickness();
        let mut reach = reach_of(radius, start, end, half_thickness);
        let (mut active, mut moved) = (active, resume.moved);
        let (mut touched, mut again) = (lanes::no_lane::<R>(), resume.again);
        let mut resume_at = [0u32; MOST_LANES];
        let (mut escaped, mut again_at) = (0u32, 0u32);
        let mut ran_out = false;
        loop {
            let Some(t) = triangles.next(listing) else {
                ran_out = true;
                break;
            };
            let meets = R::and(
                active,
                path_meets_box(start, end, radius, mesh.triangle_box(t as usize)),
            );
            if R::bits(meets) == 0 {
                continue;
            }
            let triangle = &mesh.triangles()[t as usize];
            let meets = R::and(meets, triangle.may_lie_within(start, reach));
            let meets = R::and(meets, facing(mesh.sides(), triangle, start));
            if R::bits(meets) == 0 {
                continue;
            }
            let surface = mesh.triangle_surface(triangle, start);
            let hit = respond_to_surface(position, velocity, radius, friction, collider, meets, surface, dt);
            if R::bits(hit) == 0 {
                continue;
            }
            touched = R::or(touched, hit);
            again = R::or(again, R::and(hit, moved));
            moved = R::or(moved, hit);
            (start, end) = path_in_frame(*position, *velocity, collider, dt);
            reach = reach_of(radius, start, end, half_thickness);
            // Lanes whose new path leaves the walk's box may meet triangles the walk skips.
            let left = R::and_not(hit, path_within(start, end, radius, walk));
            again_at |= R::bits(R::and(again, left));
            let mut bits = R::bits(left);
            escaped |= bits;
            while bits != 0 {
                resume_at[bits.trailing_zeros() as usize] = t + 1;
                bits &= bits - 1;
            }
            active = R::and_not(active, left);
            again = R::and_not(again, left);
            if !R::any(active) {
                // The walk stops short: a listing misses the triangles after this one.
                break;
            }
        }
        if ran_out && matches!(triangles, Triangles::Listing(_)) {
            listing.finish();
        }
        let alone = Escaped {
            lanes: escaped,
            resume_at,
            again: again_at,
            pass: resume.pass,
        };
        self.finish_alone(position, velocity, alone);
        Walked { touched, again }
    }

    /// Each lane that left a walk's box through the rest of its passes on its own.
    #[inline(always)]
    fn finish_alone(&self, position: &mut V3<R>, velocity: &mut V3<R>, escaped: Escaped) {
        if escaped.lanes == 0 {
            return;
        }
        self.lanes_alone(position, velocity, escaped.lanes, |lane| Resume {
            first: escaped.resume_at[lane],
            moved: true,
            again: escaped.again >> lane & 1 == 1,
            pass: escaped.pass,
        });
    }

    /// The lanes set in `lanes` through the mesh one at a time, each from where `resume` says;
    /// returns those that touch it (bits). The row is stored as columns here, in the kernel's
    /// lanes, and walked lane by lane in [`Alone::through_mesh`], one function whatever the row's
    /// lane type.
    #[inline(always)]
    fn lanes_alone(
        &self,
        position: &mut V3<R>,
        velocity: &mut V3<R>,
        lanes: u32,
        resume: impl Fn(usize) -> Resume<bool>,
    ) -> u32 {
        let mut columns = columns_of([
            position.x,
            position.y,
            position.z,
            velocity.x,
            velocity.y,
            velocity.z,
            self.radius,
        ]);
        let alone = Alone {
            friction: self.friction,
            collider: self.collider,
            mesh: self.mesh,
            dt: self.dt,
        };
        let touched = alone.through_mesh(&mut columns, lanes, &resume);
        // Loaded without a closure, which would not take the kernel's target features.
        let [x, y, z, vx, vy, vz, _] = &columns;
        *position = V3::new(R::load(x, 0), R::load(y, 0), R::load(z, 0));
        *velocity = V3::new(R::load(vx, 0), R::load(vy, 0), R::load(vz, 0));
        touched
    }
}

/// What stays the same while the lanes of a row go through a mesh one at a time.
struct Alone<'a> {
    friction: f32,
    collider: &'a ShapeCollider,
    mesh: &'a TriangleMesh,
    dt: f32,
}

impl Alone<'_> {
    /// The lanes set in `lanes` of a row stored as `columns` (position, velocity, radius)
    /// through the mesh one at a time, each from where `resume` says; returns those that touch
    /// it (bits).
    fn through_mesh(
        &self,
        columns: &mut [[f32; MOST_LANES]; 7],
        lanes: u32,
        resume: &dyn Fn(usize) -> Resume<bool>,
    ) -> u32 {
        let (mut left, mut touched) = (lanes, 0u32);
        let mut listing = Listing::new();
        while left != 0 {
            let lane = left.trailing_zeros() as usize;
            left &= left - 1;
            let column = |k: usize| V3::new(columns[k][lane], columns[k + 1][lane], columns[k + 2][lane]);
            let (mut p, mut v) = (column(0), column(3));
            let alone = Lanes::<f32> {
                radius: columns[6][lane],
                friction: self.friction,
                collider: self.collider,
                mesh: self.mesh,
                dt: self.dt,
            };
            if alone.through_mesh(&mut p, &mut v, true, resume(lane), &mut listing) {
                touched |= 1 << lane;
            }
            for (k, value) in [p.x, p.y, p.z, v.x, v.y, v.z].into_iter().enumerate() {
                columns[k][lane] = value;
            }
        }
        touched
    }
}

/// Where a pass takes its triangles from, in ascending order.
enum Triangles<'a> {
    /// The listing of an earlier pass, from entry `next` on.
    Listed { next: usize },
    /// The mesh's walk (its tree's or its cells').
    Walk(MeshMeeting<'a>),
    /// The mesh's walk, each triangle added to the listing.
    Listing(MeshMeeting<'a>),
}

impl Triangles<'_> {
    /// The next triangle, if any.
    #[inline(always)]
    fn next(&mut self, listing: &mut Listing) -> Option<u32> {
        match self {
            Triangles::Listed { next } => {
                let t = listing.triangles[..listing.len].get(*next).copied();
                *next += 1;
                t
            }
            Triangles::Walk(meeting) => meeting.next(),
            Triangles::Listing(meeting) => {
                let t = meeting.next();
                if let Some(t) = t {
                    listing.push(t);
                }
                t
            }
        }
    }
}

/// The triangles, in order, that the walk found for a pass's box (a pass that started at the
/// first triangle), for the later passes of the same lanes. One listing serves lane after lane
/// of a row that goes through the mesh one point at a time.
struct Listing {
    triangles: [u32; MOST_LISTED],
    len: usize,
    /// Whether `triangles[..len]` holds every triangle the walk found for `walk` (the walk
    /// started at the first triangle, went to the end and had room for them all).
    complete: bool,
    /// More than `MOST_LISTED` were found.
    overflowed: bool,
    walk: (Vec3, Vec3),
}

impl Listing {
    fn new() -> Self {
        Self {
            triangles: [0; MOST_LISTED],
            len: 0,
            complete: false,
            overflowed: false,
            walk: (Vec3::ZERO, Vec3::ZERO),
        }
    }

    /// Makes no walk take its triangles from this listing, so that the next lane's first pass
    /// walks the mesh (it holds nothing afterwards).
    fn forget(&mut self) {
        (self.len, self.complete, self.overflowed) = (0, false, false);
    }

    /// Starts listing the triangles of a walk through `walk`.
    fn start(&mut self, walk: (Vec3, Vec3)) {
        self.forget();
        self.walk = walk;
    }

    #[inline(always)]
    fn push(&mut self, t: u32) {
        match self.triangles.get_mut(self.len) {
            Some(slot) => {
                *slot = t;
                self.len += 1;
            }
            None => self.overflowed = true,
        }
    }

    /// The pass went through every triangle its walk found.
    fn finish(&mut self) {
        self.complete = !self.overflowed;
    }
}

/// The lanes that left a walk's box (bits), each with the triangle to resume at and whether it
/// is to go through the mesh again, in pass `pass`.
struct Escaped {
    lanes: u32,
    resume_at: [u32; MOST_LANES],
    again: u32,
    pass: u32,
}

/// The box that holds the `active` lanes' paths from `start` to `end` widened by `radius`;
/// everything where a path is not finite.
#[inline(always)]
fn paths_box<R: Real>(start: V3<R>, end: V3<R>, radius: R, active: R::Mask) -> (Vec3, Vec3) {
    let lo = Vec3::new(
        lowest(start.x, end.x, radius, active),
        lowest(start.y, end.y, radius, active),
        lowest(start.z, end.z, radius, active),
    );
    let hi = Vec3::new(
        highest(start.x, end.x, radius, active),
        highest(start.y, end.y, radius, active),
        highest(start.z, end.z, radius, active),
    );
    if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (Vec3::NEG_INFINITY, Vec3::INFINITY)
    }
}

/// How far a point may be from a triangle and still touch it this step: its radius, its
/// travel relative to the mesh and the mesh's half thickness, and a little more for rounding
/// (the cull must never leave out a triangle the contact formula would touch).
#[inline(always)]
fn reach_of<R: Real>(radius: R, start: V3<R>, end: V3<R>, half_thickness: f32) -> R {
    radius + length(end - start) + R::splat(half_thickness + REACH_SLACK)
}

/// Each of seven rows of lanes stored as a column, for reading lane by lane.
#[inline(always)]
fn columns_of<R: Real>(rows: [R; 7]) -> [[f32; MOST_LANES]; 7] {
    let mut columns = [[0.0f32; MOST_LANES]; 7];
    for (column, row) in columns.iter_mut().zip(rows) {
        row.store(column, 0);
    }
    columns
}

/// `(lo, hi)` widened by `margin` on every side.
#[inline(always)]
fn widened((lo, hi): (Vec3, Vec3), margin: f32) -> (Vec3, Vec3) {
    (lo - Vec3::splat(margin), hi + Vec3::splat(margin))
}

/// `|v|`.
#[inline(always)]
fn length<R: Real>(v: V3<R>) -> R {
    v.dot(v).sqrt()
}

/// The lowest of `a` and `b` less `radius` over the `active` lanes (infinity for none).
#[inline(always)]
fn lowest<R: Real>(a: R, b: R, radius: R, active: R::Mask) -> f32 {
    R::select(active, lanes::min(a, b) - radius, R::splat(f32::INFINITY)).min_lane()
}

/// The highest of `a` and `b` plus `radius` over the `active` lanes (minus infinity for none).
#[inline(always)]
fn highest<R: Real>(a: R, b: R, radius: R, active: R::Mask) -> f32 {
    R::select(active, lanes::max(a, b) + radius, R::splat(f32::NEG_INFINITY)).max_lane()
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use glam::Quat;

    use super::*;
    use crate::collision::{MeshSides, Shape};

    /// Eight lanes: two clusters a metre apart taken by turns, a lane far from both and a lane
    /// whose path is not finite. The clusters are two groups, each of every other lane; the
    /// other two are a group each.
    #[test]
    fn lanes_far_apart_are_split_into_groups_of_lanes_close_together() {
        type Row = crate::lanes::Lanes<8>;
        let mesh = Arc::new(TriangleMesh::heightfield(&[0.0; 4], 2, (1.0, 1.0), MeshSides::Front).unwrap());
        let collider = ShapeCollider::at_rest(Shape::Mesh(mesh.clone()), Vec3::ZERO, Quat::IDENTITY, 0.4);
        let x = [0.0, 1.0, 0.05, 1.05, 0.1, 1.1, 5.0, f32::NAN];
        let position = V3::new(Row::load(&x, 0), Row::splat(0.1), Row::splat(0.0));
        let velocity = V3::new(Row::splat(0.0), Row::splat(-0.5), Row::splat(0.0));
        let lanes = Lanes {
            radius: Row::splat(0.02),
            friction: 0.3,
            collider: &collider,
            mesh: &mesh,
            dt: 1.0 / 240.0,
        };
        let path = path_in_frame(position, velocity, &collider, lanes.dt);
        assert!(lanes.spread(path, lanes::every_lane::<Row>()));
        let (groups, count) = lanes.groups(path, 0xff);
        assert_eq!(&groups[..count], &[0b0001_0101, 0b0010_1010, 0b0100_0000, 0b1000_0000]);
        // Without the far lanes, one cluster is not spread: one walk for its lanes.
        let cluster = lanes::mask_of_bits::<Row>(0b0001_0101);
        assert!(!lanes.spread(path, cluster));
    }
}

//! How a point, or a row of lanes, meets a mesh collider: each triangle near its path in the
//! tree's order, with the contact formula every shape shares.

use glam::Vec3;

use super::{Triangle, TriangleMesh, facing};
use crate::collision::shapes::{ShapeCollider, path_in_frame, path_meets_box, path_within, respond_to_surface};
use crate::lanes::{self, Real, V3};

/// The most lanes a row has.
const MOST_LANES: usize = 32;

/// How many times at most a point goes through a mesh's triangles in one step: a point that one
/// triangle moves after another has may have been moved back into that one, so it goes through
/// them again.
const PASSES: u32 = 3;

/// Collides the `near` lanes with `mesh`, the shape of `collider`, and returns the lanes that
/// touch it. The tree is walked once for the box that holds the row's paths; a lane that a
/// triangle moves out of that box goes on alone through the triangles after it. Lanes that two
/// or more triangles move go through the mesh again, up to [`PASSES`] times.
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
    lanes.through_mesh(position, velocity, near, start)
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

/// What a walk did: the lanes it touched, and those to go through the mesh again.
struct Walked<M> {
    touched: M,
    again: M,
}

impl<R: Real> Lanes<'_, R> {
    /// The `active` lanes through the mesh from `resume` on, pass after pass; returns the lanes
    /// that touch it.
    #[inline(always)]
    fn through_mesh(
        &self,
        position: &mut V3<R>,
        velocity: &mut V3<R>,
        active: R::Mask,
        resume: Resume<R::Mask>,
    ) -> R::Mask {
        let (mut active, mut resume) = (active, resume);
        let mut touched = lanes::no_lane::<R>();
        loop {
            let walked = self.walk(position, velocity, active, resume);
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
    /// `resume` on. Lanes that leave the walk's box finish their passes alone.
    #[inline(always)]
    fn walk(
        &self,
        position: &mut V3<R>,
        velocity: &mut V3<R>,
        active: R::Mask,
        resume: Resume<R::Mask>,
    ) -> Walked<R::Mask> {
        let Self {
            radius,
            friction,
            collider,
            mesh,
            dt,
        } = *self;
        if R::bits(active) == 0 {
            return Walked {
                touched: active,
                again: active,
            };
        }
        let (mut start, mut end) = path_in_frame(*position, *velocity, collider, dt);
        let walk = paths_box(start, end, radius, active);
        let half_thickness = mesh.sides().half_thickness();
        let half = Vec3::splat(half_thickness);
        let mut reach = radius + length(end - start) + R::splat(half_thickness);
        let (mut active, mut moved) = (active, resume.moved);
        let (mut touched, mut again) = (lanes::no_lane::<R>(), resume.again);
        let mut resume_at = [0u32; MOST_LANES];
        let (mut escaped, mut again_at) = (0u32, 0u32);
        for t in mesh.tree().meeting(walk.0, walk.1, resume.first) {
            let triangle = &mesh.triangles()[t as usize];
            let (lo, hi) = triangle.bounds();
            let meets = R::and(active, path_meets_box(start, end, radius, (lo - half, hi + half)));
            if R::bits(meets) == 0 {
                continue;
            }
            let meets = R::and(meets, within_reach(triangle, start, reach));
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
            reach = radius + length(end - start) + R::splat(half_thickness);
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
                break;
            }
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
    fn finish_alone(&self, position: &mut V3<R>, velocity: &mut V3<R>, escaped: Escaped) {
        let mut lanes = escaped.lanes;
        while lanes != 0 {
            let lane = lanes.trailing_zeros() as usize;
            lanes &= lanes - 1;
            let (mut p, mut v) = (lane_of(*position, lane), lane_of(*velocity, lane));
            let alone = Lanes::<f32> {
                radius: lane_value(self.radius, lane),
                friction: self.friction,
                collider: self.collider,
                mesh: self.mesh,
                dt: self.dt,
            };
            let resume = Resume {
                first: escaped.resume_at[lane],
                moved: true,
                again: escaped.again >> lane & 1 == 1,
                pass: escaped.pass,
            };
            alone.through_mesh(&mut p, &mut v, true, resume);
            *position = with_lane(*position, lane, p);
            *velocity = with_lane(*velocity, lane, v);
        }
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

/// The lanes at `p` whose `reach` (radius, travel and the mesh's half thickness) may meet
/// `triangle`: a point farther than that from the triangle's bounding ball cannot reach it
/// this step.
#[inline(always)]
fn within_reach<R: Real>(triangle: &Triangle, p: V3<R>, reach: R) -> R::Mask {
    let from_centre = p - V3::splat(triangle.centre);
    let most = reach + R::splat(triangle.extent);
    from_centre.dot(from_centre).le(most * most)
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

/// Lane `lane` of `v`.
#[inline(always)]
fn lane_value<R: Real>(v: R, lane: usize) -> f32 {
    let mut values = [0.0f32; MOST_LANES];
    v.store(&mut values, 0);
    values[lane]
}

/// Lane `lane` of a vector of lanes.
#[inline(always)]
fn lane_of<R: Real>(v: V3<R>, lane: usize) -> V3<f32> {
    V3::new(lane_value(v.x, lane), lane_value(v.y, lane), lane_value(v.z, lane))
}

/// `v` with lane `lane` set to `value`.
#[inline(always)]
fn with_lane<R: Real>(v: V3<R>, lane: usize, value: V3<f32>) -> V3<R> {
    V3::new(
        with_lane_value(v.x, lane, value.x),
        with_lane_value(v.y, lane, value.y),
        with_lane_value(v.z, lane, value.z),
    )
}

/// `v` with lane `lane` set to `value`.
#[inline(always)]
fn with_lane_value<R: Real>(v: R, lane: usize, value: f32) -> R {
    let mut values = [0.0f32; MOST_LANES];
    v.store(&mut values, 0);
    values[lane] = value;
    R::load(&values, 0)
}

//! Collider shapes beyond axis-aligned boxes: planes, spheres, capsules, boxes at any
//! orientation, convex hulls and triangle meshes, posed and moving (turning too), and the one
//! contact formula every one of them shares.
//!
//! Each shape is described in its own frame (its centre at the origin, its axes the frame's) by
//! a signed distance and an outward normal ([`Shape::surface_of`]). A point meets a shape as a
//! sphere of its radius meets it (the shape rounded by the radius). The contact is speculative,
//! as the box formula's: the normal velocity relative to the surface is limited so that the step
//! ends on the surface, so a point that starts outside never ends inside, however thin the shape
//! or fast the point (the closest feature at the start of the step is the one it would cross).
//! A turning collider's step is solved in its frame where the step ends (the normal turned with
//! it, the point's velocity relative to the material where it is), so the guarantee holds for a
//! spinning paddle as for a resting plate.

use std::sync::Arc;

use glam::{Mat3, Quat, Vec3};

use super::colliders::Pose;
use super::hulls::ConvexHull;
use super::meshes::{TriangleMesh, collide_with_mesh_of};
use super::reports::{ColliderKind, ContactRecorder};
use super::response::{cancel_normal_with_friction, combine_friction};
use crate::lanes::{self, Real, V3};

/// The normal speed (m/s) below which a surface does not bounce a point back, whatever its
/// restitution: slower contacts come to rest instead of jittering.
pub const BOUNCE_THRESHOLD: f32 = 0.5;

/// A collider's shape in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// The half-space below the frame's x-z plane: its surface is `y = 0`, its outward normal +y.
    Plane,
    /// A ball of `radius` about the centre.
    Sphere {
        /// Metres.
        radius: f32,
    },
    /// The points within `radius` of the segment from `-half_length` to `+half_length` along the
    /// frame's y axis.
    Capsule {
        /// Half the length of the segment, metres.
        half_length: f32,
        /// Metres.
        radius: f32,
    },
    /// A box of `half_extents` along the frame's axes.
    Cuboid {
        /// Metres.
        half_extents: Vec3,
    },
    /// A convex hull, shared by every collider that uses it.
    Hull(Arc<ConvexHull>),
    /// A triangle mesh (which may be a heightfield's), shared by every collider that uses it.
    Mesh(Arc<TriangleMesh>),
}

impl Shape {
    /// The signed distance from the shape's surface to `p` (negative inside) and the outward
    /// unit normal of the surface nearest `p`, both in the shape's frame, for one point or a row
    /// of lanes. Where the nearest surface is not unique (a sphere's centre, a point on a
    /// capsule's axis, a box's diagonal inside) the normal is one of the nearest, the same in
    /// every lane type.
    #[inline(always)]
    pub fn surface_of<R: Real>(&self, p: V3<R>) -> (R, V3<R>) {
        match *self {
            Shape::Plane => (p.y, V3::splat(Vec3::Y)),
            Shape::Mesh(ref mesh) => mesh.surface_of(p),
            Shape::Hull(ref hull) => hull.surface_of(p),
            Shape::Sphere { radius } => {
                let (length, normal) = length_and_direction(p, Vec3::Y);
                (length - R::splat(radius), normal)
            }
            Shape::Capsule { half_length, radius } => {
                let h = R::splat(half_length);
                let on_axis = V3::new(R::splat(0.0), lanes::min(lanes::max(p.y, -h), h), R::splat(0.0));
                let (length, normal) = length_and_direction(p - on_axis, Vec3::X);
                (length - R::splat(radius), normal)
            }
            Shape::Cuboid { half_extents } => cuboid_surface(p, half_extents),
        }
    }
}

impl Shape {
    /// The lowest and highest corner of the box that holds the shape, in its frame; `None` for
    /// a plane, which has no bounds.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let half = match *self {
            Shape::Plane => return None,
            Shape::Mesh(ref mesh) => return Some(mesh.bounds()),
            Shape::Hull(ref hull) => return Some(hull.bounds()),
            Shape::Sphere { radius } => Vec3::splat(radius),
            Shape::Capsule { half_length, radius } => Vec3::new(radius, half_length + radius, radius),
            Shape::Cuboid { half_extents } => half_extents,
        };
        Some((-half, half))
    }
}

/// `|v|` and `v / |v|`, or `fallback` where `v` is zero.
#[inline(always)]
fn length_and_direction<R: Real>(v: V3<R>, fallback: Vec3) -> (R, V3<R>) {
    let length = v.dot(v).sqrt();
    let zero = length.le(R::splat(0.0));
    let safe = R::select(zero, R::splat(1.0), length);
    (
        length,
        V3::select(zero, V3::splat(fallback), v.scale(R::splat(1.0) / safe)),
    )
}

/// 1 where `c >= 0`, else -1 (a function, not a closure: a closure would not inherit a lane
/// kernel's target features).
#[inline(always)]
fn sign_of<R: Real>(c: R) -> R {
    R::select(c.ge(R::splat(0.0)), R::splat(1.0), R::splat(-1.0))
}

/// A box's signed distance and normal: outside, the distance to the nearest point of the box;
/// on or inside it, minus the distance to the nearest face, whose normal it takes (ties to the
/// lower axis).
#[inline(always)]
fn cuboid_surface<R: Real>(p: V3<R>, half_extents: Vec3) -> (R, V3<R>) {
    let zero = R::splat(0.0);
    let magnitude = V3::new(p.x.abs(), p.y.abs(), p.z.abs());
    let beyond = magnitude - V3::splat(half_extents);
    let signs = V3::new(sign_of(p.x), sign_of(p.y), sign_of(p.z));
    // Outside: the part of `p` past the box on each axis, with the signs of `p`.
    let outside = beyond.max(V3::new(zero, zero, zero));
    let (distance_out, direction) = length_and_direction(
        V3::new(outside.x * signs.x, outside.y * signs.y, outside.z * signs.z),
        Vec3::Y,
    );
    // Inside: the face nearest, the axis whose `beyond` is largest (closest to zero).
    let y_over_x = beyond.x.lt(beyond.y);
    let largest_xy = R::select(y_over_x, beyond.y, beyond.x);
    let z_largest = largest_xy.lt(beyond.z);
    let on_y = R::and_not(y_over_x, z_largest);
    let on_x = R::and_not(R::and_not(lanes::every_lane::<R>(), y_over_x), z_largest);
    let face = V3::new(
        R::select(on_x, signs.x, zero),
        R::select(on_y, signs.y, zero),
        R::select(z_largest, signs.z, zero),
    );
    let distance_in = R::select(z_largest, beyond.z, largest_xy);
    let within = distance_in.le(zero);
    (
        R::select(within, distance_in, distance_out),
        V3::select(within, face, direction),
    )
}

/// A shaped collider over one step: what the contact formula needs.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeCollider {
    /// The shape, in the collider's frame.
    pub shape: Shape,
    /// Where the frame's origin is at the start of the step, metres.
    pub position: Vec3,
    /// The frame's axes in the world at the start of the step, as columns (orthonormal,
    /// right-handed).
    pub axes: Mat3,
    /// The frame's axes at the end of the step: the contact is solved in the frame where the
    /// step ends, so a turning surface does not sweep into a point (equal to `axes` when the
    /// collider does not turn).
    pub end_axes: Mat3,
    /// Velocity of the frame's origin over the step (the chord of its path), m/s.
    pub velocity: Vec3,
    /// The velocity the turn gives the material at an arm `r` from the origin, as a map of `r`:
    /// the chord `(R − I) / dt` of the step's rotation `R`, so that a point held by friction on
    /// a turning collider stays at its radius (the tangent `ω × r` would let it drift outwards
    /// by `ω² dt² / 2` of its radius every step). Zero when the collider does not turn.
    pub turn: Mat3,
    /// Friction coefficient of the surface.
    pub friction: f32,
    /// Coefficient of restitution of the surface (0: no bounce, 1: an elastic one); a point
    /// that meets it faster than [`BOUNCE_THRESHOLD`] leaves at this fraction of its normal
    /// speed.
    pub restitution: f32,
    /// World bounds (lowest and highest corner) that hold the shape at every instant of the
    /// step, widened for rounding; for a plane, everything, or the side of it along the world
    /// axis its normal lies on. A point whose box swept along the step
    /// misses them is left alone, so the broad phase may leave the collider out for it.
    pub reach: (Vec3, Vec3),
}

impl ShapeCollider {
    /// A collider of `shape` at `position`, turned by `rotation`, at rest.
    pub fn at_rest(shape: Shape, position: Vec3, rotation: Quat, friction: f32) -> Self {
        Self::posed(shape, position, rotation, friction).with_reach(0.0)
    }

    /// The collider with this coefficient of restitution.
    pub fn with_restitution(self, restitution: f32) -> Self {
        Self { restitution, ..self }
    }

    /// A collider at rest whose reach is still to be set.
    fn posed(shape: Shape, position: Vec3, rotation: Quat, friction: f32) -> Self {
        let axes = Mat3::from_quat(rotation.normalize());
        Self {
            shape,
            position,
            axes,
            end_axes: axes,
            velocity: Vec3::ZERO,
            turn: Mat3::ZERO,
            friction,
            restitution: 0.0,
            reach: (Vec3::ZERO, Vec3::ZERO),
        }
    }

    /// A collider of `shape` whose frame goes from `start` to `end` over a step of `dt` seconds.
    pub fn between(shape: Shape, friction: f32, start: Pose, end: Pose, dt: f32) -> Self {
        let at_start = Self::posed(shape, start.position, start.rotation, friction);
        let velocity = (end.position - start.position) / dt;
        if start.rotation == end.rotation {
            return Self { velocity, ..at_start }.with_reach(dt);
        }
        at_start.turned_to(Mat3::from_quat(end.rotation.normalize()), velocity, dt)
    }

    /// The collider moving at `velocity` and turning at `angular_velocity` (world axes) over a
    /// step of `dt` seconds.
    pub fn moving(self, velocity: Vec3, angular_velocity: Vec3, dt: f32) -> Self {
        let end_axes = Mat3::from_quat(Quat::from_scaled_axis(angular_velocity * dt)) * self.axes;
        self.turned_to(end_axes, velocity, dt)
    }

    /// The collider with its axes at the end of the step `end_axes` and the turn that takes
    /// them there.
    fn turned_to(self, end_axes: Mat3, velocity: Vec3, dt: f32) -> Self {
        let turn = (end_axes * self.axes.transpose() - Mat3::IDENTITY) * (1.0 / dt);
        Self {
            end_axes,
            velocity,
            turn,
            ..self
        }
        .with_reach(dt)
    }

    /// The collider with [`Self::reach`] set for a step of `dt` seconds: its bounds where the
    /// step starts and where it ends; for a turning collider, the ball about its origin that
    /// holds it in every orientation, at both ends.
    fn with_reach(self, dt: f32) -> Self {
        let end = self.position + self.velocity * dt;
        let Some((low, high)) = self.shape.bounds() else {
            return Self {
                reach: self.half_space_reach(end),
                ..self
            };
        };
        let (centre, half) = ((low + high) * 0.5, (high - low) * 0.5);
        let (offset, half) = if self.end_axes == self.axes {
            let a = &self.axes;
            (
                *a * centre,
                a.x_axis.abs() * half.x + a.y_axis.abs() * half.y + a.z_axis.abs() * half.z,
            )
        } else {
            (Vec3::ZERO, Vec3::splat(low.abs().max(high.abs()).length()))
        };
        let (start, end) = (self.position + offset, end + offset);
        let (lo, hi) = (start.min(end) - half, start.max(end) + half);
        let margin = 1e-4 * (1.0 + lo.abs().max(hi.abs()).max_element());
        Self {
            reach: (lo - Vec3::splat(margin), hi + Vec3::splat(margin)),
            ..self
        }
    }

    /// The reach of a plane whose origin goes to `end` over the step: bounded on the one side
    /// along a world axis where its normal lies along that axis and it does not turn (a
    /// ground, a wall), everything otherwise.
    fn half_space_reach(&self, end: Vec3) -> (Vec3, Vec3) {
        let (mut lo, mut hi) = (Vec3::NEG_INFINITY, Vec3::INFINITY);
        let normal = self.axes.y_axis;
        let axis = (0..3).find(|&k| normal[(k + 1) % 3] == 0.0 && normal[(k + 2) % 3] == 0.0);
        if let Some(k) = axis.filter(|_| self.end_axes == self.axes) {
            let margin = 1e-4 * (1.0 + self.position.abs().max(end.abs()).max_element());
            if normal[k] > 0.0 {
                hi[k] = self.position[k].max(end[k]) + margin;
            } else {
                lo[k] = self.position[k].min(end[k]) - margin;
            }
        }
        (lo, hi)
    }

    /// The signed distance from the surface to the world point `p` and the surface's outward
    /// normal there, in world axes (at the start of the step).
    #[inline(always)]
    pub fn surface_at<R: Real>(&self, p: V3<R>) -> (R, V3<R>) {
        let (distance, normal, _) = self.surface_over_step(p);
        (distance, normal)
    }

    /// [`Self::surface_at`], with the same normal as the frame has turned it by the end of the
    /// step.
    #[inline(always)]
    pub fn surface_over_step<R: Real>(&self, p: V3<R>) -> (R, V3<R>, V3<R>) {
        let local = to_frame(&self.axes, p - V3::splat(self.position));
        let (distance, normal) = self.shape.surface_of(local);
        (
            distance,
            from_frame(&self.axes, normal),
            from_frame(&self.end_axes, normal),
        )
    }

    /// The velocity that carries the world point `p` where the collider's material at `p` goes
    /// over the step: `v` plus [`Self::turn`] of the arm from the origin.
    #[inline(always)]
    pub fn material_velocity_at<R: Real>(&self, p: V3<R>) -> V3<R> {
        V3::splat(self.velocity) + from_frame(&self.turn, p - V3::splat(self.position))
    }
}

/// The lanes whose point (a ball of `radius` about `position`) swept along `velocity · dt`
/// has bounds that meet `reach` (lowest and highest corner).
#[inline(always)]
fn swept_box_meets<R: Real>(position: V3<R>, velocity: V3<R>, radius: R, reach: (Vec3, Vec3), dt: f32) -> R::Mask {
    path_meets_box(position, position + velocity.scale(R::splat(dt)), radius, reach)
}

/// The lanes whose path from `start` to `end` (in the shape's frame), widened by `radius`, has
/// bounds that meet the shape's own bounds (a plane's: the side below it).
#[inline(always)]
fn path_meets_shape<R: Real>(start: V3<R>, end: V3<R>, radius: R, shape: &Shape) -> R::Mask {
    let bounds = match shape.bounds() {
        Some(bounds) => bounds,
        None => (Vec3::NEG_INFINITY, Vec3::new(f32::INFINITY, 0.0, f32::INFINITY)),
    };
    path_meets_box(start, end, radius, bounds)
}

/// The lanes whose path from `start` to `end`, widened by `radius`, has bounds that meet
/// `lo..=hi` on every axis.
#[inline(always)]
pub(super) fn path_meets_box<R: Real>(start: V3<R>, end: V3<R>, radius: R, (lo, hi): (Vec3, Vec3)) -> R::Mask {
    R::and(
        R::and(
            axis_meets(start.x, end.x, radius, lo.x, hi.x),
            axis_meets(start.y, end.y, radius, lo.y, hi.y),
        ),
        axis_meets(start.z, end.z, radius, lo.z, hi.z),
    )
}

/// The lanes whose path widened by `radius` lies within `bounds` (NaN lanes do not).
#[inline(always)]
pub(crate) fn path_within<R: Real>(start: V3<R>, end: V3<R>, radius: R, (lo, hi): (Vec3, Vec3)) -> R::Mask {
    R::and(
        R::and(
            axis_within(start.x, end.x, radius, lo.x, hi.x),
            axis_within(start.y, end.y, radius, lo.y, hi.y),
        ),
        axis_within(start.z, end.z, radius, lo.z, hi.z),
    )
}

/// Whether `a..b` widened by `radius` lies within `lo..=hi`.
#[inline(always)]
fn axis_within<R: Real>(a: R, b: R, radius: R, lo: f32, hi: f32) -> R::Mask {
    R::and(
        (lanes::min(a, b) - radius).ge(R::splat(lo)),
        (lanes::max(a, b) + radius).le(R::splat(hi)),
    )
}

/// Whether `start..end` widened by `radius` meets `lo..=hi` on one axis (a function, not a
/// closure, to inherit the lane kernel's target features).
#[inline(always)]
fn axis_meets<R: Real>(start: R, end: R, radius: R, lo: f32, hi: f32) -> R::Mask {
    R::and(
        (lanes::min(start, end) - radius).le(R::splat(hi)),
        (lanes::max(start, end) + radius).ge(R::splat(lo)),
    )
}

/// `v` (world axes) in the frame of `axes`: its dot product with each axis.
#[inline(always)]
fn to_frame<R: Real>(axes: &Mat3, v: V3<R>) -> V3<R> {
    V3::new(
        V3::splat(axes.x_axis).dot(v),
        V3::splat(axes.y_axis).dot(v),
        V3::splat(axes.z_axis).dot(v),
    )
}

/// `v` (in the frame of `axes`) in world axes: the axes weighted by its components.
#[inline(always)]
fn from_frame<R: Real>(axes: &Mat3, v: V3<R>) -> V3<R> {
    V3::splat(axes.x_axis).scale(v.x) + V3::splat(axes.y_axis).scale(v.y) + V3::splat(axes.z_axis).scale(v.z)
}

/// Collides one mass point (a sphere of `radius` about `position`) with a shaped collider, for a
/// step of `dt` seconds. Edits the point in place and returns whether they touch.
///
/// The response works on the velocity relative to the collider's material where the point is
/// (so a turning collider carries the point round, see [`ShapeCollider::material_velocity_at`]),
/// against the normal as the collider has turned it by the end of the step:
/// 1. a point inside is pushed out along the normal to the surface, and may not approach it;
/// 2. otherwise the normal relative velocity is limited so that the step ends on the surface at
///    the latest (a speculative contact);
/// 3. friction removes tangential relative velocity in proportion to the normal velocity removed
///    (Coulomb).
#[inline]
pub fn collide_point_with_shape(
    position: &mut Vec3,
    velocity: &mut Vec3,
    radius: f32,
    friction: f32,
    collider: &ShapeCollider,
    dt: f32,
) -> bool {
    let (mut p, mut v) = (V3::from(*position), V3::from(*velocity));
    let touched = collide_point_with_shape_of(&mut p, &mut v, radius, friction, collider, dt);
    (*position, *velocity) = (p.into(), v.into());
    touched
}

/// Collides one mass point with every shaped collider in turn (in scene order) and returns how
/// many it touches.
#[inline]
pub fn collide_point_with_shapes(
    position: &mut Vec3,
    velocity: &mut Vec3,
    radius: f32,
    friction: f32,
    shapes: &[ShapeCollider],
    dt: f32,
) -> u32 {
    collide_point_with_shapes_recorded(position, velocity, radius, friction, (shapes, 0), dt, &mut ())
}

/// [`collide_point_with_shapes`] through `shapes`, the first of them shape `first` of the
/// stage's list, telling `recorder` of each contact.
#[inline]
pub fn collide_point_with_shapes_recorded<R: ContactRecorder>(
    position: &mut Vec3,
    velocity: &mut Vec3,
    radius: f32,
    friction: f32,
    (shapes, first): (&[ShapeCollider], usize),
    dt: f32,
    recorder: &mut R,
) -> u32 {
    let mut touched = 0;
    for (k, collider) in shapes.iter().enumerate() {
        let before = *velocity;
        if collide_point_with_shape(position, velocity, radius, friction, collider, dt) {
            touched += 1;
            if R::RECORDS {
                recorder.contact(ColliderKind::Shape, first + k, *velocity - before);
            }
        }
    }
    touched
}

/// [`collide_point_with_shape`] on one point or on a row of lanes (one point per lane): the one
/// formula, with selects, so that every lane keeps its own branch. Lanes that do not touch the
/// collider are left exactly as they were.
#[inline(always)]
pub fn collide_point_with_shape_of<R: Real>(
    position: &mut V3<R>,
    velocity: &mut V3<R>,
    radius: R,
    friction: f32,
    collider: &ShapeCollider,
    dt: f32,
) -> R::Mask {
    let near = swept_box_meets(*position, *velocity, radius, collider.reach, dt);
    if R::bits(near) == 0 {
        return near;
    }
    if let Shape::Mesh(mesh) = &collider.shape {
        return collide_with_mesh_of(position, velocity, radius, friction, collider, mesh, near, dt);
    }
    // A path whose box misses the shape's own bounds leaves the point alone.
    let (local, local_end) = path_in_frame(*position, *velocity, collider, dt);
    let near = R::and(near, path_meets_shape(local, local_end, radius, &collider.shape));
    if R::bits(near) == 0 {
        return near;
    }
    let surface = collider.shape.surface_of(local);
    respond_to_surface(position, velocity, radius, friction, collider, near, surface, dt)
}

/// The point's path over the step relative to the collider, in the collider's frame: from
/// where it is (in the frame where the step starts) to where its velocity takes it (in the frame
/// where the step ends).
#[inline(always)]
pub(super) fn path_in_frame<R: Real>(
    position: V3<R>,
    velocity: V3<R>,
    collider: &ShapeCollider,
    dt: f32,
) -> (V3<R>, V3<R>) {
    let arm = position - V3::splat(collider.position);
    let travel = (velocity - V3::splat(collider.velocity)).scale(R::splat(dt));
    (
        to_frame(&collider.axes, arm),
        to_frame(&collider.end_axes, arm + travel),
    )
}

/// The contact of the `near` lanes with one surface of the collider, given the signed distance
/// from it and its outward normal where the point is, in the collider's frame at the start of
/// the step: the push out, the speculative limit and the friction of
/// [`collide_point_with_shape`]. Returns the lanes that touch.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn respond_to_surface<R: Real>(
    position: &mut V3<R>,
    velocity: &mut V3<R>,
    radius: R,
    friction: f32,
    collider: &ShapeCollider,
    near: R::Mask,
    (distance, local_normal): (R, V3<R>),
    dt: f32,
) -> R::Mask {
    let zero = R::splat(0.0);
    // A collider that does not turn: the normal stays, and its material all moves with its
    // origin (the same bits as turning by nothing).
    let turns = collider.end_axes != collider.axes;
    let normal = from_frame(&collider.axes, local_normal);
    let end_normal = if turns {
        from_frame(&collider.end_axes, local_normal)
    } else {
        normal
    };
    let gap = distance - radius;
    let inside = R::and(near, gap.lt(zero));
    *position = V3::select(inside, *position - normal.scale(gap), *position);
    // The step is solved in the collider's frame where it ends: the point's velocity relative
    // to the material where it is, against the normal as the frame has turned it.
    let surface_velocity = if turns {
        collider.material_velocity_at(*position)
    } else {
        V3::splat(collider.velocity)
    };
    let relative = *velocity - surface_velocity;
    let vn = relative.dot(end_normal);
    // Fastest approach that still ends the step on the surface (none from inside).
    let allowed = R::select(inside, zero, -gap / R::splat(dt));
    let limits = R::and(near, vn.lt(allowed));
    let touched = R::or(inside, limits);
    if R::bits(limits) == 0 {
        return touched;
    }
    // A bouncy surface sends a fast point back at a fraction of its approach speed instead.
    let target = if collider.restitution > 0.0 {
        let bounces = vn.lt(R::splat(-BOUNCE_THRESHOLD));
        R::select(bounces, vn * R::splat(-collider.restitution), allowed)
    } else {
        allowed
    };
    let rel = cancel_normal_with_friction(
        relative,
        end_normal,
        target - vn,
        R::splat(combine_friction(friction, collider.friction)),
    );
    *velocity = V3::select(limits, surface_velocity + rel, *velocity);
    touched
}

#[cfg(test)]
mod tests;

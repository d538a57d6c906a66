//! A ray cast against the soft bodies: the nearest body a ray meets, and where.
//!
//! A body with a skin (its surface triangles, or its triangles when it has no surface) is met on
//! the skin, from either side, at the bodies' current positions. Every point is also a sphere of
//! its collision radius: a body without a skin (a ball of points, a point set) is met only on
//! those, and a body with one on those where the ray misses its skin but grazes a point. Each
//! body is tested against its box first (padded by its largest radius), so a ray through empty
//! parts of the scene costs one slab test per body.

use std::cmp::Ordering;

use glam::Vec3;
use thiserror::Error;

use crate::diagnostics::SceneState;
use crate::model::{BodyModel, SceneModel};

/// The smallest `|det|` of Möller–Trumbore, relative to the product of the two edge lengths,
/// for which a ray still crosses a triangle's plane at one point: below it the ray runs along the
/// plane (or the triangle has no area), and it meets the triangle nowhere.
const PARALLEL: f32 = 1e-6;

/// A half line from an origin along a unit direction, as far as a greatest distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    origin: Vec3,
    direction: Vec3,
    max_distance: f32,
}

/// What is wrong with a ray's origin, direction or greatest distance.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum RayError {
    /// The origin is not a finite point.
    #[error("the ray's origin {origin} is not a finite point")]
    BadOrigin {
        /// The origin given.
        origin: Vec3,
    },
    /// The direction has no length or is not finite.
    #[error("the ray's direction {direction} must be a finite vector that is not zero")]
    BadDirection {
        /// The direction given.
        direction: Vec3,
    },
    /// The greatest distance is negative or not a number.
    #[error("the ray's greatest distance {max_distance} must be zero or more (infinity for no limit)")]
    BadMaxDistance {
        /// The distance given.
        max_distance: f32,
    },
}

impl Ray {
    /// The ray from `origin` along `direction` (any finite length but zero; it is normalised) as
    /// far as `max_distance` metres (zero or more; [`f32::INFINITY`] for no limit).
    pub fn new(origin: Vec3, direction: Vec3, max_distance: f32) -> Result<Self, RayError> {
        if !origin.is_finite() {
            return Err(RayError::BadOrigin { origin });
        }
        // Scaled to its largest component first, so a long but finite vector does not overflow.
        let largest = direction.abs().max_element();
        if !(largest.is_finite() && largest > 0.0) {
            return Err(RayError::BadDirection { direction });
        }
        let Some(unit) = (direction / largest).try_normalize() else {
            return Err(RayError::BadDirection { direction });
        };
        if max_distance.is_nan() || max_distance < 0.0 {
            return Err(RayError::BadMaxDistance { max_distance });
        }
        Ok(Self {
            origin,
            direction: unit,
            max_distance,
        })
    }

    /// The ray from `origin` along `direction` with no greatest distance.
    pub fn unbounded(origin: Vec3, direction: Vec3) -> Result<Self, RayError> {
        Self::new(origin, direction, f32::INFINITY)
    }

    /// Where the ray starts.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// The unit direction.
    pub fn direction(&self) -> Vec3 {
        self.direction
    }

    /// How far the ray reaches, metres.
    pub fn max_distance(&self) -> f32 {
        self.max_distance
    }

    /// The point `distance` metres along the ray.
    pub fn at(&self, distance: f32) -> Vec3 {
        self.origin + self.direction * distance
    }

    /// `distance` if it lies on the ray (from zero to the greatest distance).
    fn within(&self, distance: f32) -> Option<f32> {
        (distance >= 0.0 && distance <= self.max_distance).then_some(distance)
    }

    /// How far along the ray it meets the triangle `a`, `b`, `c` from either side
    /// (Möller–Trumbore); `None` if it misses it, runs along its plane, or meets it beyond the
    /// greatest distance.
    pub fn triangle_distance(&self, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
        let (ab, ac) = (b - a, c - a);
        let p = self.direction.cross(ac);
        let det = ab.dot(p);
        // Also `None` for a corner that is not a number.
        if det.abs().partial_cmp(&(PARALLEL * ab.length() * ac.length())) != Some(Ordering::Greater) {
            return None;
        }
        let inverse = 1.0 / det;
        let s = self.origin - a;
        let u = s.dot(p) * inverse;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(ab);
        let v = self.direction.dot(q) * inverse;
        if !(v >= 0.0 && u + v <= 1.0) {
            return None;
        }
        self.within(ac.dot(q) * inverse)
    }

    /// How far along the ray it enters the ball of `radius` about `centre` (zero when it starts
    /// inside); `None` if it misses it or enters beyond the greatest distance.
    pub fn sphere_distance(&self, centre: Vec3, radius: f32) -> Option<f32> {
        let offset = self.origin - centre;
        // The origin's power with respect to the sphere: negative inside.
        let outside = offset.length_squared() - radius * radius;
        if outside <= 0.0 {
            return self.within(0.0);
        }
        let along = offset.dot(self.direction);
        let discriminant = along * along - outside;
        if !(along < 0.0 && discriminant >= 0.0) {
            return None;
        }
        // The nearer root as `outside / farther root`, free of the cancellation in
        // `-along - √discriminant` when the ray passes far from the centre.
        self.within(outside / (discriminant.sqrt() - along))
    }

    /// How far along the ray it enters the box from `min` to `max` (zero when it starts inside:
    /// the slab test); `None` if it misses it or enters beyond the greatest distance.
    pub fn box_distance(&self, min: Vec3, max: Vec3) -> Option<f32> {
        let (mut near, mut far) = (0.0f32, self.max_distance);
        for axis in 0..3 {
            let (o, d) = (self.origin[axis], self.direction[axis]);
            let (lo, hi) = (min[axis], max[axis]);
            if d == 0.0 {
                if !(lo <= o && o <= hi) {
                    return None;
                }
                continue;
            }
            let (t1, t2) = ((lo - o) / d, (hi - o) / d);
            // `max` and `min` pass over a NaN, so `near` and `far` stay numbers.
            near = near.max(t1.min(t2));
            far = far.min(t1.max(t2));
            if near > far {
                return None;
            }
        }
        Some(near)
    }
}

/// Where a ray meets a body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// The body's index in the scene.
    pub body: usize,
    /// The mass point hit: the point whose sphere the ray meets, or on a skin triangle the
    /// corner nearest the hit (the first of the triangle's corners on a tie).
    pub point: usize,
    /// The skin triangle hit, an index into the body's surface (or its triangles, for a body
    /// without a surface); `None` for a hit on a point's sphere.
    pub triangle: Option<usize>,
    /// How far along the ray, metres.
    pub distance: f32,
    /// Where, metres.
    pub position: Vec3,
}

/// The nearest hit of `ray` on the bodies of `model` at their positions in `state`, or `None`
/// when it meets none within its greatest distance.
///
/// A body with a skin is met on its skin first; only where the ray misses the skin does it meet
/// the body's points, each a sphere of its collision radius (all a body without a skin has).
/// Equal distances go to the lowest body, then the lowest triangle or point. Bodies, points and
/// triangles that `state` or `model` lacks (a state of another scene) are left out, never a
/// panic.
pub fn ray_cast(model: &SceneModel, state: &SceneState, ray: &Ray) -> Option<RayHit> {
    let mut best: Option<RayHit> = None;
    for (b, (body, now)) in model.bodies.iter().zip(&state.bodies).enumerate() {
        let Some((min, max)) = padded_bounds(body, &now.positions) else {
            continue;
        };
        let Some(entry) = ray.box_distance(min, max) else {
            continue;
        };
        if best.is_some_and(|h| entry > h.distance) {
            continue;
        }
        let hit = skin_hit(b, skin_of(body), &now.positions, ray).or_else(|| point_hit(b, body, &now.positions, ray));
        if let Some(hit) = hit
            && best.is_none_or(|h| hit.distance < h.distance)
        {
            best = Some(hit);
        }
    }
    best
}

/// The triangles a body is met on: its surface, or its triangles when it has no surface.
pub(crate) fn skin_of(body: &BodyModel) -> &[[u32; 3]] {
    if body.surface.is_empty() {
        &body.triangles
    } else {
        &body.surface
    }
}

/// The box that holds every finite point of a body with its largest collision radius, padded a
/// little more for rounding in the slab test; `None` for a body with no finite point.
fn padded_bounds(body: &BodyModel, positions: &[[f32; 3]]) -> Option<(Vec3, Vec3)> {
    let mut finite = positions.iter().map(|&p| Vec3::from_array(p)).filter(|p| p.is_finite());
    let first = finite.next()?;
    let (min, max) = finite.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)));
    let radius = body
        .radii
        .iter()
        .copied()
        .filter(|r| r.is_finite())
        .fold(0.0f32, f32::max);
    let rounding = 1e-5 * (1.0 + min.abs().max(max.abs()).max_element());
    let pad = Vec3::splat(radius + rounding);
    Some((min - pad, max + pad))
}

/// The nearest hit of `ray` on the triangles `skin` over `positions`, body `body`'s skin.
pub(crate) fn skin_hit(body: usize, skin: &[[u32; 3]], positions: &[[f32; 3]], ray: &Ray) -> Option<RayHit> {
    let corner = |i: u32| positions.get(i as usize).map(|&p| Vec3::from_array(p));
    let mut best: Option<(f32, usize)> = None;
    for (k, t) in skin.iter().enumerate() {
        let (Some(a), Some(b), Some(c)) = (corner(t[0]), corner(t[1]), corner(t[2])) else {
            continue;
        };
        if let Some(d) = ray.triangle_distance(a, b, c)
            && best.is_none_or(|(nearest, _)| d < nearest)
        {
            best = Some((d, k));
        }
    }
    let (distance, k) = best?;
    let position = ray.at(distance);
    let gap = |i: &u32| corner(*i).map_or(f32::INFINITY, |p| p.distance_squared(position));
    let point = skin[k].iter().min_by(|i, j| gap(i).total_cmp(&gap(j)))?;
    Some(RayHit {
        body,
        point: *point as usize,
        triangle: Some(k),
        distance,
        position,
    })
}

/// The nearest hit of `ray` on the points of `body` at `positions`, each a sphere of its
/// collision radius.
pub(crate) fn point_hit(b: usize, body: &BodyModel, positions: &[[f32; 3]], ray: &Ray) -> Option<RayHit> {
    let mut best: Option<(f32, usize)> = None;
    for (i, (&p, &radius)) in positions.iter().zip(&body.radii).enumerate() {
        if let Some(d) = ray.sphere_distance(Vec3::from_array(p), radius)
            && best.is_none_or(|(nearest, _)| d < nearest)
        {
            best = Some((d, i));
        }
    }
    let (distance, point) = best?;
    Some(RayHit {
        body: b,
        point,
        triangle: None,
        distance,
        position: ray.at(distance),
    })
}

//! Pushes from outside the scene (a game's explosion, a robot's poke): an impulse at once, or a
//! force over the next frame, on a point, on the points in a region, or on a whole body.
//!
//! A push is shared by the points it acts on in proportion to their mass, so that each of them
//! gains the same velocity and the body's momentum changes by exactly the impulse; pinned
//! points take no part.

use glam::Vec3;

use super::NoSuchPoint;

/// The points a push acts on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PointSet {
    /// One point of a body.
    Point {
        /// The body's index in the scene.
        body: usize,
        /// The point's index in the body.
        point: usize,
    },
    /// Every point of a body.
    Body(usize),
    /// The points of a body inside a box of world space (lowest and highest corner) when the
    /// push acts.
    Region {
        /// The body's index in the scene.
        body: usize,
        /// Lowest corner, metres.
        min: Vec3,
        /// Highest corner, metres.
        max: Vec3,
    },
}

impl PointSet {
    /// The body the set belongs to.
    pub fn body(&self) -> usize {
        match *self {
            PointSet::Point { body, .. } | PointSet::Body(body) | PointSet::Region { body, .. } => body,
        }
    }

    /// The points of the body (of `body_size` points) to visit: one, or all of them.
    pub fn candidates(&self, body_size: usize) -> std::ops::Range<usize> {
        match *self {
            PointSet::Point { point, .. } => point..point + 1,
            PointSet::Body(_) | PointSet::Region { .. } => 0..body_size,
        }
    }

    /// Whether a point of the body at `position` (one of [`Self::candidates`]) is in the set.
    pub fn holds(&self, position: Vec3) -> bool {
        match *self {
            PointSet::Region { min, max, .. } => position.cmpge(min).all() && position.cmple(max).all(),
            PointSet::Point { .. } | PointSet::Body(_) => true,
        }
    }
}

/// What a push does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PushKind {
    /// An impulse, N·s, at the next step.
    Impulse(Vec3),
    /// A force, N, through every step of the next frame.
    Force(Vec3),
}

/// A push on a set of points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    /// The points it acts on.
    pub points: PointSet,
    /// The impulse or force, shared by the points in proportion to their mass.
    pub kind: PushKind,
}

/// A push that cannot be applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PushError {
    /// The body or point does not exist (point 0 stands for a whole body or a region).
    #[error(transparent)]
    NoSuchPoint(#[from] NoSuchPoint),
    /// The impulse, the force or the region's corners are not finite.
    #[error("a push needs a finite impulse or force and a finite region, got {0:?}")]
    NotFinite(Push),
}

impl Push {
    /// Checks the push against the scene's body sizes (points per body, in scene order).
    pub fn validate(&self, body_sizes: &[usize]) -> Result<(), PushError> {
        let (PushKind::Impulse(amount) | PushKind::Force(amount)) = self.kind;
        let region_ok = match self.points {
            PointSet::Region { min, max, .. } => min.is_finite() && max.is_finite(),
            _ => true,
        };
        if !amount.is_finite() || !region_ok {
            return Err(PushError::NotFinite(*self));
        }
        let point = match self.points {
            PointSet::Point { point, .. } => point,
            _ => 0,
        };
        NoSuchPoint::check(body_sizes, self.points.body(), point)?;
        Ok(())
    }

    /// The velocity each point of the set gains in a step of `dt` (the first step of the frame
    /// for an impulse, every step for a force), given the set's unpinned mass; nothing when
    /// the set has none.
    pub fn velocity_change(&self, mass: f32, dt: f32, first_step: bool) -> Option<Vec3> {
        let momentum = match self.kind {
            PushKind::Impulse(impulse) if first_step => impulse,
            PushKind::Impulse(_) => return None,
            PushKind::Force(force) => force * dt,
        };
        (mass > 0.0).then(|| momentum / mass)
    }
}

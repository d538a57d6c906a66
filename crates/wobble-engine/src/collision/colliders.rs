//! Scene colliders: axis-aligned boxes, and shaped colliders that may also turn, static or
//! moving on a scripted path.

use glam::{Mat3, Quat, Vec3};

use super::shapes::{Shape, ShapeCollider};

/// How a scene collider moves. Kinematic colliders follow their path exactly: contacts never
/// push them back.
#[derive(Clone, Debug, PartialEq)]
pub enum ColliderMotion {
    /// Never moves.
    Static,
    /// Moves at a constant `velocity` (m/s) between `start` and `stop` seconds of simulated time,
    /// resting before and after. `stop = None` means it never stops.
    Linear {
        velocity: Vec3,
        start: f32,
        stop: Option<f32>,
    },
    /// Moves through `(time, offset)` waypoints, linearly between them, holding the last offset
    /// afterwards (or starting over, if `repeat`). Offsets are added to the collider's centre.
    Waypoints { points: Vec<(f32, Vec3)>, repeat: bool },
    /// Swings as `amplitude · sin(2π t / period)` about its centre.
    Oscillate { amplitude: Vec3, period: f32 },
}

impl ColliderMotion {
    /// Offset from the initial centre and velocity at simulated time `t`.
    pub fn offset_and_velocity(&self, t: f32) -> (Vec3, Vec3) {
        match self {
            ColliderMotion::Static => (Vec3::ZERO, Vec3::ZERO),
            ColliderMotion::Linear { velocity, start, stop } => {
                let end = stop.unwrap_or(f32::INFINITY);
                let moving = (t.min(end) - start).max(0.0);
                let v = if t >= *start && t < end { *velocity } else { Vec3::ZERO };
                (*velocity * moving, v)
            }
            ColliderMotion::Waypoints { points, repeat } => waypoint_offset(points, *repeat, t),
            ColliderMotion::Oscillate { amplitude, period } => {
                let w = std::f32::consts::TAU / period;
                (*amplitude * (w * t).sin(), *amplitude * (w * (w * t).cos()))
            }
        }
    }
}

fn waypoint_offset(points: &[(f32, Vec3)], repeat: bool, t: f32) -> (Vec3, Vec3) {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return (Vec3::ZERO, Vec3::ZERO);
    };
    let span = last.0 - first.0;
    let t = if repeat && span > 0.0 && t > last.0 {
        first.0 + (t - first.0).rem_euclid(span)
    } else {
        t
    };
    if t <= first.0 {
        return (first.1, Vec3::ZERO);
    }
    for w in points.windows(2) {
        let ((t0, p0), (t1, p1)) = (w[0], w[1]);
        if t < t1 {
            let dt = t1 - t0;
            if dt <= 0.0 {
                return (p1, Vec3::ZERO);
            }
            let v = (p1 - p0) / dt;
            return (p0 + v * (t - t0), v);
        }
    }
    (last.1, Vec3::ZERO)
}

/// A scene collider's box at one instant: what the collision formula needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxCollider {
    /// Centre, metres.
    pub center: Vec3,
    /// Half the box's size along each axis, metres.
    pub half_extents: Vec3,
    /// Velocity of the box, m/s (zero for static boxes).
    pub velocity: Vec3,
    /// Friction coefficient of the box's surface.
    pub friction: f32,
}

/// A collider of the scene: its shape, where it started and how it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneCollider {
    /// Name, for messages and tools.
    pub name: String,
    /// Centre at time zero.
    pub center: Vec3,
    /// Half extents.
    pub half_extents: Vec3,
    /// Surface friction coefficient.
    pub friction: f32,
    /// Scripted motion.
    pub motion: ColliderMotion,
}

impl SceneCollider {
    /// The collider's box at simulated time `t`.
    pub fn at_time(&self, t: f32) -> BoxCollider {
        let (offset, velocity) = self.motion.offset_and_velocity(t);
        BoxCollider {
            center: self.center + offset,
            half_extents: self.half_extents,
            velocity,
            friction: self.friction,
        }
    }
}

/// A shaped collider of the scene: its shape, its pose at time zero, how it moves and turns.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneShapeCollider {
    /// Name, for messages and tools.
    pub name: String,
    /// The shape, in the collider's own frame.
    pub shape: Shape,
    /// Where the frame's origin is at time zero.
    pub position: Vec3,
    /// The frame's orientation at time zero (a unit quaternion).
    pub rotation: Quat,
    /// Constant angular velocity about the frame's origin, rad/s (world axes).
    pub spin: Vec3,
    /// Surface friction coefficient.
    pub friction: f32,
    /// Scripted motion of the origin.
    pub motion: ColliderMotion,
}

impl SceneShapeCollider {
    /// A static collider of `shape` at `position`, turned by `rotation`.
    pub fn fixed(name: &str, shape: Shape, position: Vec3, rotation: Quat, friction: f32) -> Self {
        Self {
            name: name.to_owned(),
            shape,
            position,
            rotation,
            spin: Vec3::ZERO,
            friction,
            motion: ColliderMotion::Static,
        }
    }

    /// The collider at simulated time `t`: moved by its motion, turned by `spin · t`, its turn
    /// over the next step the tangent `spin × r` until [`ShapeCollider::for_step`] sets the step.
    pub fn at_time(&self, t: f32) -> ShapeCollider {
        let (offset, velocity) = self.motion.offset_and_velocity(t);
        let turned = Quat::from_scaled_axis(self.spin * t) * self.rotation;
        ShapeCollider {
            shape: self.shape,
            position: self.position + offset,
            axes: Mat3::from_quat(turned.normalize()),
            velocity,
            angular_velocity: self.spin,
            turn: tangent_of(self.spin),
            friction: self.friction,
        }
    }
}

/// The map `r -> ω × r`.
fn tangent_of(w: Vec3) -> Mat3 {
    Mat3::from_cols(
        Vec3::new(0.0, w.z, -w.y),
        Vec3::new(-w.z, 0.0, w.x),
        Vec3::new(w.y, -w.x, 0.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_motion_starts_and_stops() {
        let m = ColliderMotion::Linear {
            velocity: Vec3::X,
            start: 1.0,
            stop: Some(3.0),
        };
        assert_eq!(m.offset_and_velocity(0.5), (Vec3::ZERO, Vec3::ZERO));
        assert_eq!(m.offset_and_velocity(2.0), (Vec3::X, Vec3::X));
        assert_eq!(m.offset_and_velocity(5.0), (Vec3::X * 2.0, Vec3::ZERO));
    }

    #[test]
    fn waypoints_interpolate_and_repeat() {
        let m = ColliderMotion::Waypoints {
            points: vec![(0.0, Vec3::ZERO), (2.0, Vec3::Y * 4.0)],
            repeat: true,
        };
        assert_eq!(m.offset_and_velocity(1.0), (Vec3::Y * 2.0, Vec3::Y * 2.0));
        assert_eq!(m.offset_and_velocity(3.0), (Vec3::Y * 2.0, Vec3::Y * 2.0));
    }
}

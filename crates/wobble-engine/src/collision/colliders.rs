//! Scene colliders: axis-aligned boxes, and shaped colliders that may also turn, static or
//! moving on a scripted path.

use glam::{Quat, Vec3};

use super::filter::CollisionLayers;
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

/// Where `t` falls on a list of `(time, value)` waypoints.
enum Along {
    /// At or before the first waypoint.
    Before,
    /// In the span from waypoint `index` to the next, `into` seconds past it, the span `span`
    /// seconds long (zero for two waypoints at one time).
    Between { index: usize, into: f32, span: f32 },
    /// Past the last waypoint.
    After,
}

/// Where `t` falls on `points` (by their times, which do not decrease); with `repeat`, the path
/// starts over after the last waypoint.
fn along<T>(points: &[(f32, T)], repeat: bool, t: f32) -> Along {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return Along::Before;
    };
    let span = last.0 - first.0;
    let t = if repeat && span > 0.0 && t > last.0 {
        first.0 + (t - first.0).rem_euclid(span)
    } else {
        t
    };
    if t <= first.0 {
        return Along::Before;
    }
    match points.windows(2).position(|w| t < w[1].0) {
        Some(index) => Along::Between {
            index,
            into: t - points[index].0,
            span: points[index + 1].0 - points[index].0,
        },
        None => Along::After,
    }
}

fn waypoint_offset(points: &[(f32, Vec3)], repeat: bool, t: f32) -> (Vec3, Vec3) {
    match along(points, repeat, t) {
        Along::Before => (points.first().map_or(Vec3::ZERO, |p| p.1), Vec3::ZERO),
        Along::Between { index, into, span } => {
            let (p0, p1) = (points[index].1, points[index + 1].1);
            if span <= 0.0 {
                return (p1, Vec3::ZERO);
            }
            let v = (p1 - p0) / span;
            (p0 + v * into, v)
        }
        Along::After => (points.last().map_or(Vec3::ZERO, |p| p.1), Vec3::ZERO),
    }
}

/// How a shaped collider's frame turns about its origin, on top of its rotation at time zero.
/// Kinematic, as [`ColliderMotion`]: contacts never turn it back.
#[derive(Clone, Debug, PartialEq)]
pub enum ColliderTurning {
    /// Never turns.
    Fixed,
    /// Turns at `angular_velocity` (rad/s, world axes) from `start` seconds on, reaching it from
    /// rest at a constant angular acceleration over the first `ramp` seconds (zero: at once).
    Spin {
        angular_velocity: Vec3,
        start: f32,
        ramp: f32,
    },
    /// Through `(time, rotation)` waypoints, by slerp between them (a constant angular velocity
    /// along each span), holding the last rotation afterwards (or starting over, if `repeat`).
    Waypoints { points: Vec<(f32, Quat)>, repeat: bool },
    /// Swings by `amplitude · sin(2π t / period)` radians about the unit `axis` (world axes):
    /// a see-saw, a paddle.
    Swing { axis: Vec3, amplitude: f32, period: f32 },
}

impl ColliderTurning {
    /// The turn at simulated time `t`, applied (in world axes) after the rotation at time zero.
    pub fn rotation_at(&self, t: f32) -> Quat {
        match self {
            ColliderTurning::Fixed => Quat::IDENTITY,
            ColliderTurning::Spin {
                angular_velocity,
                start,
                ramp,
            } => {
                let running = t - start;
                // Seconds at full speed that turn the frame as far.
                let seconds = if running <= 0.0 {
                    0.0
                } else if running < *ramp {
                    running * running / (2.0 * ramp)
                } else {
                    running - ramp / 2.0
                };
                Quat::from_scaled_axis(*angular_velocity * seconds)
            }
            ColliderTurning::Waypoints { points, repeat } => match along(points, *repeat, t) {
                Along::Before => points.first().map_or(Quat::IDENTITY, |p| p.1),
                Along::Between { index, into, span } => {
                    let (q0, q1) = (points[index].1, points[index + 1].1);
                    if span <= 0.0 { q1 } else { q0.slerp(q1, into / span) }
                }
                Along::After => points.last().map_or(Quat::IDENTITY, |p| p.1),
            },
            ColliderTurning::Swing {
                axis,
                amplitude,
                period,
            } => {
                let phase = std::f32::consts::TAU * t / period;
                Quat::from_axis_angle(*axis, amplitude * phase.sin())
            }
        }
    }
}

/// Where a frame is and how it is turned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The frame's origin, metres.
    pub position: Vec3,
    /// The frame's orientation (a unit quaternion).
    pub rotation: Quat,
}

impl Pose {
    /// The world frame itself.
    pub const IDENTITY: Self = Self {
        position: Vec3::ZERO,
        rotation: Quat::IDENTITY,
    };

    /// A frame at `position` turned by `rotation`.
    pub fn new(position: Vec3, rotation: Quat) -> Self {
        Self { position, rotation }
    }

    /// The pose of a frame given as `inner` in this one.
    pub fn then(self, inner: Pose) -> Pose {
        Pose {
            position: self.position + self.rotation * inner.position,
            rotation: self.rotation * inner.rotation,
        }
    }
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
    /// The collision layers it is in and collides with.
    pub layers: CollisionLayers,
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
    /// The shape, in its own frame.
    pub shape: Shape,
    /// Where the shape's own frame lies in the collider's (a plane's, set by its normal and
    /// offset; the identity for the other shapes).
    pub shape_frame: Pose,
    /// Where the collider's frame origin is at time zero.
    pub position: Vec3,
    /// The collider frame's orientation at time zero (a unit quaternion).
    pub rotation: Quat,
    /// Surface friction coefficient.
    pub friction: f32,
    /// Coefficient of restitution, 0 to 1.
    pub restitution: f32,
    /// Scripted motion of the frame's origin.
    pub motion: ColliderMotion,
    /// Scripted turning of the frame about its origin.
    pub turning: ColliderTurning,
    /// The collision layers it is in and collides with.
    pub layers: CollisionLayers,
}

impl SceneShapeCollider {
    /// A static collider of `shape` at `position`, turned by `rotation`.
    pub fn fixed(name: &str, shape: Shape, position: Vec3, rotation: Quat, friction: f32) -> Self {
        Self {
            name: name.to_owned(),
            shape,
            shape_frame: Pose::IDENTITY,
            position,
            rotation,
            friction,
            restitution: 0.0,
            motion: ColliderMotion::Static,
            turning: ColliderTurning::Fixed,
            layers: CollisionLayers::ALL,
        }
    }

    /// The collider frame's pose at simulated time `t`: moved by its motion, turned by its
    /// turning.
    pub fn pose_at(&self, t: f32) -> Pose {
        let (offset, _) = self.motion.offset_and_velocity(t);
        Pose::new(self.position + offset, self.turning.rotation_at(t) * self.rotation)
    }

    /// The shape's own frame at simulated time `t` (where it is drawn and met).
    pub fn shape_pose_at(&self, t: f32) -> Pose {
        self.pose_at(t).then(self.shape_frame)
    }

    /// Whether the collider neither moves nor turns, so that it is over every step as over the
    /// first.
    pub fn stays_put(&self) -> bool {
        matches!(self.motion, ColliderMotion::Static) && matches!(self.turning, ColliderTurning::Fixed)
    }

    /// The collider over the step from `t` to `t + dt`: what the contact formula needs.
    pub fn over_step(&self, t: f32, dt: f32) -> ShapeCollider {
        ShapeCollider::between(
            self.shape.clone(),
            self.friction,
            self.shape_pose_at(t),
            self.shape_pose_at(t + dt),
            dt,
        )
        .with_restitution(self.restitution)
    }

    /// Drives the collider's frame from where it is at `now` to `target` over the next
    /// `duration` seconds (moving linearly, turning by slerp) and holds it there afterwards: a
    /// pose set from outside, such as a game object's, every frame. Replaces the scripted
    /// motion and turning.
    pub fn drive_to(&mut self, target: Pose, now: f32, duration: f32) {
        let from = self.pose_at(now);
        let to_rotation_offset = |q: Quat| (q * self.rotation.inverse()).normalize();
        let end = now + duration.max(0.0);
        self.motion = ColliderMotion::Waypoints {
            points: vec![
                (now, from.position - self.position),
                (end, target.position - self.position),
            ],
            repeat: false,
        };
        self.turning = ColliderTurning::Waypoints {
            points: vec![
                (now, to_rotation_offset(from.rotation)),
                (end, to_rotation_offset(target.rotation.normalize())),
            ],
            repeat: false,
        };
    }
}

/// One of the scene's colliders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColliderId {
    /// A box, by its index among the scene's boxes.
    Box(usize),
    /// A shaped collider, by its index among the scene's shaped colliders.
    Shape(usize),
}

/// A point that moves and turns with a collider, held at `offset` in the collider's frame (a
/// box's frame is its centre, unturned).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attachment {
    /// The body's index in the scene.
    pub body: usize,
    /// The point's index in the body.
    pub point: usize,
    /// The collider it moves with.
    pub collider: ColliderId,
    /// Where it is in the collider's frame.
    pub offset: Vec3,
    /// How it holds to that place.
    pub hold: AttachmentHold,
}

/// How an attached point holds to its place on the collider.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum AttachmentHold {
    /// Exactly: a pinned point, given at every step the velocity that takes it to its place.
    #[default]
    Rigid,
    /// Through a spring of zero rest length to its place (the grab's implicit spring,
    /// [`crate::forces::Pull`]): a point with mass that the collider drags along, one-way.
    Spring {
        /// N/m.
        stiffness: f32,
        /// N·s/m, on the point's velocity.
        damping: f32,
    },
}

impl Attachment {
    /// The attachment of the point at `position` (world) to `collider`, from where the collider
    /// is at time zero.
    pub fn at_start(
        (body, point): (usize, usize),
        position: Vec3,
        collider: ColliderId,
        boxes: &[SceneCollider],
        shapes: &[SceneShapeCollider],
    ) -> Option<Self> {
        let frame = Self::frame_of(collider, boxes, shapes, 0.0)?;
        Some(Self {
            body,
            point,
            collider,
            offset: frame.rotation.inverse() * (position - frame.position),
            hold: AttachmentHold::Rigid,
        })
    }

    /// Where the point is at simulated time `t`, as its collider has moved (`None` if the scene
    /// has no such collider).
    pub fn position_at(&self, boxes: &[SceneCollider], shapes: &[SceneShapeCollider], t: f32) -> Option<Vec3> {
        let frame = Self::frame_of(self.collider, boxes, shapes, t)?;
        Some(frame.position + frame.rotation * self.offset)
    }

    fn frame_of(collider: ColliderId, boxes: &[SceneCollider], shapes: &[SceneShapeCollider], t: f32) -> Option<Pose> {
        match collider {
            ColliderId::Box(i) => boxes.get(i).map(|b| Pose::new(b.at_time(t).center, Quat::IDENTITY)),
            ColliderId::Shape(i) => shapes.get(i).map(|s| s.pose_at(t)),
        }
    }
}

/// A pose for a shaped collider that cannot be applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DriveError {
    /// No shaped collider has that index.
    #[error("there is no shaped collider {index}: the scene has {count}")]
    NoSuchCollider {
        /// Index asked for.
        index: usize,
        /// Shaped colliders in the scene.
        count: usize,
    },
    /// The position is not finite, or the rotation is not a unit quaternion.
    #[error(
        "a collider's pose needs a finite position and a rotation that is a unit quaternion (got position {position}, rotation {rotation})"
    )]
    BadPose {
        /// Position asked for.
        position: Vec3,
        /// Rotation asked for.
        rotation: Quat,
    },
}

/// Drives `colliders[index]` to `target` over the frame from `now` lasting `frame_time` seconds
/// (see [`SceneShapeCollider::drive_to`]); refuses an index past the end and a pose that is not
/// finite or whose rotation is not a unit quaternion (within 1e-3), changing nothing.
pub fn drive_collider(
    colliders: &mut [SceneShapeCollider],
    index: usize,
    target: Pose,
    now: f32,
    frame_time: f32,
) -> Result<(), DriveError> {
    let count = colliders.len();
    let collider = colliders
        .get_mut(index)
        .ok_or(DriveError::NoSuchCollider { index, count })?;
    let length = target.rotation.length();
    if !target.position.is_finite() || !target.rotation.is_finite() || (length - 1.0).abs() > 1e-3 {
        return Err(DriveError::BadPose {
            position: target.position,
            rotation: target.rotation,
        });
    }
    collider.drive_to(target, now, frame_time);
    Ok(())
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

    /// The angle of `q` about `axis`, radians (for rotations about that axis).
    fn angle_about(q: Quat, axis: Vec3) -> f32 {
        let (turn_axis, angle) = q.to_axis_angle();
        angle * turn_axis.dot(axis).signum()
    }

    #[test]
    fn a_spin_ramps_up_to_its_speed_then_keeps_it() {
        let spin = ColliderTurning::Spin {
            angular_velocity: Vec3::new(0.0, 2.0, 0.0),
            start: 1.0,
            ramp: 2.0,
        };
        let angle = |t: f32| angle_about(spin.rotation_at(t), Vec3::Y);
        assert_eq!(angle(0.5), 0.0);
        // Constant angular acceleration of 1 rad/s² over the ramp: ½ α τ².
        assert!((angle(2.0) - 0.5).abs() < 1e-5, "{}", angle(2.0));
        assert!((angle(3.0) - 2.0).abs() < 1e-5, "{}", angle(3.0));
        // Then 2 rad/s.
        assert!((angle(3.5) - 3.0).abs() < 1e-5, "{}", angle(3.5));
    }

    #[test]
    fn rotation_waypoints_slerp_and_repeat() {
        let turning = ColliderTurning::Waypoints {
            points: vec![(0.0, Quat::IDENTITY), (2.0, Quat::from_rotation_x(1.2))],
            repeat: true,
        };
        let angle = |t: f32| angle_about(turning.rotation_at(t), Vec3::X);
        // A constant angular velocity along the span.
        assert!((angle(0.5) - 0.3).abs() < 1e-5 && (angle(1.0) - 0.6).abs() < 1e-5);
        assert!((angle(3.0) - 0.6).abs() < 1e-5, "starts over: {}", angle(3.0));
        let held = ColliderTurning::Waypoints {
            points: vec![(1.0, Quat::from_rotation_z(0.4)), (2.0, Quat::from_rotation_z(0.8))],
            repeat: false,
        };
        assert!((angle_about(held.rotation_at(0.0), Vec3::Z) - 0.4).abs() < 1e-6);
        assert!((angle_about(held.rotation_at(5.0), Vec3::Z) - 0.8).abs() < 1e-6);
    }

    #[test]
    fn a_swing_reaches_its_amplitude_a_quarter_period_in() {
        let swing = ColliderTurning::Swing {
            axis: Vec3::Z,
            amplitude: 0.5,
            period: 2.0,
        };
        let angle = |t: f32| angle_about(swing.rotation_at(t), Vec3::Z);
        assert!((angle(0.5) - 0.5).abs() < 1e-6 && (angle(1.5) + 0.5).abs() < 1e-6);
        assert!(angle(1.0).abs() < 1e-6);
    }

    #[test]
    fn a_driven_collider_goes_to_its_target_over_the_frame_and_stays() {
        let mut ball = SceneShapeCollider {
            turning: ColliderTurning::Spin {
                angular_velocity: Vec3::Y,
                start: 0.0,
                ramp: 0.0,
            },
            ..SceneShapeCollider::fixed("ball", Shape::Sphere { radius: 0.2 }, Vec3::X, Quat::IDENTITY, 0.5)
        };
        let before = ball.pose_at(1.0);
        let target = Pose::new(Vec3::new(1.0, 0.5, 0.0), Quat::from_rotation_z(0.6));
        ball.drive_to(target, 1.0, 0.25);
        let at = |t: f32| ball.pose_at(t);
        assert!((at(1.0).position - before.position).length() < 1e-6);
        assert!(at(1.0).rotation.angle_between(before.rotation) < 1e-3);
        let halfway = at(1.125);
        assert!((halfway.position - Vec3::new(1.0, 0.25, 0.0)).length() < 1e-6);
        assert!(
            (halfway.rotation.angle_between(before.rotation) - halfway.rotation.angle_between(target.rotation)).abs()
                < 1e-3
        );
        for t in [1.25, 3.0] {
            assert!((at(t).position - target.position).length() < 1e-6);
            assert!(at(t).rotation.angle_between(target.rotation) < 1e-3);
        }
    }
}

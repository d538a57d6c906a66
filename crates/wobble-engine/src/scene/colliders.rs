//! Validation and construction of a scene's colliders: boxes and shaped colliders.

use std::sync::Arc;

use glam::{Quat, Vec3};

use super::SceneOrigin;
use super::build::{Checker, body_label};
use super::format::{
    AttachmentDesc, ColliderDesc, ColliderShapeDesc, MeshSidesDesc, MotionDesc, RotationDesc, SceneFile,
    ShapedColliderDesc, TurningDesc,
};
use super::layers::collider_label;
use super::shapes::obj_triangles;
use crate::collision::{
    Attachment, AttachmentHold, ColliderId, ColliderMotion, ColliderTurning, CollisionLayers, ConvexHull, HullError,
    MeshError, MeshSides, Pose, SceneCollider, SceneShapeCollider, Shape, TriangleMesh,
};
use crate::model::BodyModel;

/// How far from one a unit vector's or quaternion's length may be (a written value's rounding).
const UNIT_TOLERANCE: f32 = 1e-3;

pub(super) fn build_collider(index: usize, desc: &ColliderDesc, check: &mut Checker) -> Option<SceneCollider> {
    let label = collider_label("colliders", index, &desc.name);
    let before = check.problem_count();
    check.finite_vec(&format!("{label}.center"), desc.center);
    if check.finite_vec(&format!("{label}.half_extents"), desc.half_extents) && desc.half_extents.min_element() <= 0.0 {
        check.fail(
            format!("{label}.half_extents"),
            "every half extent must be greater than zero",
        );
    }
    check.non_negative(&format!("{label}.friction"), desc.friction);
    let motion = build_motion(&label, &desc.motion, check);
    (check.problem_count() == before).then(|| SceneCollider {
        name: desc.name.clone().unwrap_or_else(|| format!("collider{index}")),
        center: desc.center,
        half_extents: desc.half_extents,
        friction: desc.friction,
        motion,
        layers: CollisionLayers::ALL,
    })
}

/// A shaped collider, its problems noted in `check`.
pub(super) fn build_shaped_collider(
    index: usize,
    desc: &ShapedColliderDesc,
    origin: &SceneOrigin,
    check: &mut Checker,
) -> Option<SceneShapeCollider> {
    let label = collider_label("shaped_colliders", index, &desc.name);
    let before = check.problem_count();
    check.finite_vec(&format!("{label}.position"), desc.position);
    check.non_negative(&format!("{label}.friction"), desc.friction);
    if !(0.0..=1.0).contains(&desc.restitution) {
        check.fail(
            format!("{label}.restitution"),
            format!("must be between 0 and 1, got {}", desc.restitution),
        );
    }
    let rotation = build_rotation(&format!("{label}.rotation"), &desc.rotation, check);
    let (shape, frame) = build_shape(&format!("{label}.shape"), &desc.shape, origin, check);
    let motion = build_motion(&label, &desc.motion, check);
    let turning = build_turning(&format!("{label}.turning"), &desc.turning, check);
    (check.problem_count() == before).then(|| SceneShapeCollider {
        name: desc.name.clone().unwrap_or_else(|| format!("shape{index}")),
        shape,
        shape_frame: frame,
        position: desc.position,
        rotation,
        friction: desc.friction,
        restitution: desc.restitution,
        motion,
        turning,
        layers: CollisionLayers::ALL,
    })
}

/// How a shaped collider turns, its problems noted in `check`.
fn build_turning(field: &str, turning: &TurningDesc, check: &mut Checker) -> ColliderTurning {
    match turning {
        TurningDesc::None => ColliderTurning::Fixed,
        TurningDesc::Spin {
            angular_velocity,
            start,
            ramp,
        } => {
            check.finite_vec(&format!("{field}.angular_velocity"), *angular_velocity);
            check.finite(&format!("{field}.start"), *start);
            check.non_negative(&format!("{field}.ramp"), *ramp);
            ColliderTurning::Spin {
                angular_velocity: *angular_velocity,
                start: *start,
                ramp: *ramp,
            }
        }
        TurningDesc::Waypoints { points, repeat } => {
            if points.is_empty() {
                check.fail(
                    format!("{field}.points"),
                    "needs at least one (time, rotation) waypoint",
                );
            }
            let mut rotations = Vec::with_capacity(points.len());
            for (k, (t, rotation)) in points.iter().enumerate() {
                check.finite(&format!("{field}.points[{k}].0"), *t);
                rotations.push((*t, build_rotation(&format!("{field}.points[{k}].1"), rotation, check)));
                if k > 0 && *t < points[k - 1].0 {
                    check.fail(format!("{field}.points[{k}]"), "waypoint times must not decrease");
                }
            }
            ColliderTurning::Waypoints {
                points: rotations,
                repeat: *repeat,
            }
        }
        TurningDesc::Swing { axis, degrees, period } => {
            let axis = unit_axis(&format!("{field}.axis"), *axis, check);
            check.finite(&format!("{field}.degrees"), *degrees);
            check_period(&format!("{field}.period"), *period, check);
            ColliderTurning::Swing {
                axis,
                amplitude: degrees.to_radians(),
                period: *period,
            }
        }
    }
}

/// `axis` made a unit vector (`Y` where it has problems).
fn unit_axis(field: &str, axis: Vec3, check: &mut Checker) -> Vec3 {
    if !check.finite_vec(field, axis) {
        return Vec3::Y;
    }
    axis.try_normalize().unwrap_or_else(|| {
        check.fail(field.to_owned(), "must not be zero: a rotation turns about some axis");
        Vec3::Y
    })
}

/// A period of a repeated motion: positive and not vanishingly short.
fn check_period(field: &str, period: f32, check: &mut Checker) {
    if check.positive(field, period) && period < 1e-6 {
        check.fail(field.to_owned(), format!("must be at least 1e-6 s, got {period}"));
    }
}

/// The pinned points of each body with an `attached_to`, fixed to the collider of that name
/// where it is at time zero (held by a spring instead, they are pinned no more); a problem for
/// a name no collider has (or two have), and for a body with no pinned point to attach.
pub(super) fn build_attachments(
    file: &SceneFile,
    bodies: &mut [BodyModel],
    boxes: &[SceneCollider],
    shapes: &[SceneShapeCollider],
    check: &mut Checker,
) -> Vec<Attachment> {
    let mut attachments = Vec::new();
    for (index, desc) in file.bodies.iter().enumerate() {
        let Some(name) = &desc.attached_to else { continue };
        let field = format!("{}.attached_to", body_label(index, desc));
        let named = boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| &b.name == name)
            .map(|(i, _)| ColliderId::Box(i))
            .chain(
                shapes
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| &s.name == name)
                    .map(|(i, _)| ColliderId::Shape(i)),
            )
            .collect::<Vec<_>>();
        let collider = match named[..] {
            [collider] => collider,
            [] => {
                let known: Vec<&str> = boxes
                    .iter()
                    .map(|b| b.name.as_str())
                    .chain(shapes.iter().map(|s| s.name.as_str()))
                    .collect();
                check.fail(
                    field,
                    format!("no collider is named \"{name}\"; the scene's colliders are {known:?}"),
                );
                continue;
            }
            _ => {
                check.fail(
                    field,
                    format!(
                        "{} colliders are named \"{name}\"; give the one to attach to a name of its own",
                        named.len()
                    ),
                );
                continue;
            }
        };
        // Bodies that failed to build have already said so.
        if bodies.len() != file.bodies.len() {
            continue;
        }
        let body = &mut bodies[index];
        let pinned: Vec<usize> = (0..body.point_count()).filter(|&i| body.pinned[i]).collect();
        if pinned.is_empty() {
            check.fail(
                field,
                "the body has no pinned points to attach: pin some with `pinned` or `pinned_region`",
            );
        }
        let hold = match desc.attachment {
            AttachmentDesc::Rigid => AttachmentHold::Rigid,
            AttachmentDesc::Spring { stiffness, damping } => AttachmentHold::Spring { stiffness, damping },
        };
        for point in pinned {
            let attached = Attachment::at_start((index, point), body.positions[point], collider, boxes, shapes);
            attachments.extend(attached.map(|a| Attachment { hold, ..a }));
            if hold != AttachmentHold::Rigid {
                body.pinned[point] = false;
                body.velocities[point] = desc.velocity;
            }
        }
    }
    attachments
}

/// An orientation as a unit quaternion (identity where it has problems).
pub(super) fn build_rotation(field: &str, rotation: &RotationDesc, check: &mut Checker) -> Quat {
    match *rotation {
        RotationDesc::None => Quat::IDENTITY,
        RotationDesc::AxisAngle { axis, degrees } => {
            let before = check.problem_count();
            let unit = unit_axis(&format!("{field}.axis"), axis, check);
            check.finite(&format!("{field}.degrees"), degrees);
            if check.problem_count() > before {
                return Quat::IDENTITY;
            }
            Quat::from_axis_angle(unit, degrees.to_radians())
        }
        RotationDesc::Quaternion(x, y, z, w) => {
            let q = Quat::from_xyzw(x, y, z, w);
            if !q.is_finite() {
                check.fail(
                    field.to_owned(),
                    format!("every component must be a finite number, got {q}"),
                );
                return Quat::IDENTITY;
            }
            let length = q.length();
            if (length - 1.0).abs() > UNIT_TOLERANCE {
                check.fail(
                    field.to_owned(),
                    format!(
                        "is not a rotation: a rotation is a unit quaternion (x, y, z, w), this one has length {length}"
                    ),
                );
                return Quat::IDENTITY;
            }
            q.normalize()
        }
    }
}

/// The shape, and where its own frame lies in the collider's (offset and turn; a plane's frame
/// puts its surface at `y = 0` with +y along the normal).
fn build_shape(field: &str, shape: &ColliderShapeDesc, origin: &SceneOrigin, check: &mut Checker) -> (Shape, Pose) {
    let at_origin = Pose::IDENTITY;
    match *shape {
        ColliderShapeDesc::Hull {
            ref path,
            scale,
            ref points,
        } => (
            build_hull_shape(field, (path.as_deref(), scale, points), origin, check).unwrap_or(Shape::Plane),
            at_origin,
        ),
        ColliderShapeDesc::Mesh { .. } | ColliderShapeDesc::Heightfield { .. } => (
            build_mesh_shape(field, shape, origin, check).unwrap_or(Shape::Plane),
            at_origin,
        ),
        ColliderShapeDesc::Plane { normal, offset } => {
            let offset_ok = check.finite(&format!("{field}.offset"), offset);
            if !check.finite_vec(&format!("{field}.normal"), normal) || !offset_ok {
                return (Shape::Plane, at_origin);
            }
            let length = normal.length();
            if (length - 1.0).abs() > UNIT_TOLERANCE {
                check.fail(
                    format!("{field}.normal"),
                    format!("must be a unit vector (length 1), got {normal} of length {length}"),
                );
                return (Shape::Plane, at_origin);
            }
            let normal = normal / length;
            (
                Shape::Plane,
                Pose::new(normal * offset, Quat::from_rotation_arc(Vec3::Y, normal)),
            )
        }
        ColliderShapeDesc::Sphere { radius } => {
            check.positive(&format!("{field}.radius"), radius);
            (Shape::Sphere { radius }, at_origin)
        }
        ColliderShapeDesc::Capsule { half_length, radius } => {
            check.non_negative(&format!("{field}.half_length"), half_length);
            check.positive(&format!("{field}.radius"), radius);
            (Shape::Capsule { half_length, radius }, at_origin)
        }
        ColliderShapeDesc::Box { half_extents } => {
            if check.finite_vec(&format!("{field}.half_extents"), half_extents) && half_extents.min_element() <= 0.0 {
                check.fail(
                    format!("{field}.half_extents"),
                    "every half extent must be greater than zero",
                );
            }
            (Shape::Cuboid { half_extents }, at_origin)
        }
    }
}

/// A triangle mesh or heightfield shape, its problems noted in `check`.
fn build_mesh_shape(
    field: &str,
    shape: &ColliderShapeDesc,
    origin: &SceneOrigin,
    check: &mut Checker,
) -> Option<Shape> {
    match *shape {
        ColliderShapeDesc::Mesh {
            ref path,
            scale,
            ref vertices,
            ref triangles,
            ref sides,
        } => {
            let sides = build_sides(&format!("{field}.sides"), sides, check);
            let mesh = match path {
                Some(path) => obj_collider_mesh(field, path, scale, (vertices, triangles), origin, check),
                None => Some((vertices.clone(), triangles.iter().map(|&(a, b, c)| [a, b, c]).collect())),
            };
            mesh.and_then(|(vertices, triangles)| {
                mesh_or_problem(field, TriangleMesh::new(&vertices, &triangles, sides?), check)
            })
        }
        ColliderShapeDesc::Heightfield {
            ref heights,
            columns,
            spacing,
            ref sides,
        } => {
            let sides = build_sides(&format!("{field}.sides"), sides, check);
            let spacing_ok = check.positive(&format!("{field}.spacing.0"), spacing.0)
                & check.positive(&format!("{field}.spacing.1"), spacing.1);
            if let Some(k) = heights.iter().position(|h| !h.is_finite()) {
                check.fail(format!("{field}.heights[{k}]"), "is not a finite number");
            } else if let (Some(sides), true) = (sides, spacing_ok) {
                let mesh = TriangleMesh::heightfield(heights, columns as usize, spacing, sides);
                return mesh_or_problem(field, mesh, check);
            }
            None
        }
        _ => None,
    }
}

/// A convex hull shape of the `points`, or of the vertices of the OBJ file at `path` times
/// `scale`, its problems noted in `check`.
fn build_hull_shape(
    field: &str,
    (path, scale, points): (Option<&str>, f32, &[Vec3]),
    origin: &SceneOrigin,
    check: &mut Checker,
) -> Option<Shape> {
    let points = match path {
        Some(_) if !points.is_empty() => {
            check.fail(
                format!("{field}.path"),
                "give either an OBJ `path` or `points`, not both",
            );
            return None;
        }
        Some(path) => obj_collider_mesh(field, path, scale, (&[], &[]), origin, check)?.0,
        None if check.positive(&format!("{field}.scale"), scale) => points.iter().map(|p| *p * scale).collect(),
        None => return None,
    };
    match ConvexHull::new(&points) {
        Ok(hull) => Some(Shape::Hull(Arc::new(hull))),
        Err(error) => {
            let at = match (error.clone(), path) {
                (HullError::NotFinite { point }, None) => format!("{field}.points[{point}]"),
                (_, Some(_)) => format!("{field}.path"),
                (_, None) => format!("{field}.points"),
            };
            check.fail(at, error.to_string());
            None
        }
    }
}

/// Which sides of a mesh meet points, its problems noted in `check`.
fn build_sides(field: &str, sides: &MeshSidesDesc, check: &mut Checker) -> Option<MeshSides> {
    match *sides {
        MeshSidesDesc::Front => Some(MeshSides::Front),
        MeshSidesDesc::Both { thickness } => check
            .non_negative(&format!("{field}.thickness"), thickness)
            .then_some(MeshSides::Both { thickness }),
    }
}

/// A mesh's vertices and triangles from the OBJ file at `path`; giving `vertices` or
/// `triangles` as well is a problem.
fn obj_collider_mesh(
    field: &str,
    path: &str,
    scale: f32,
    (vertices, triangles): (&[Vec3], &[(u32, u32, u32)]),
    origin: &SceneOrigin,
    check: &mut Checker,
) -> Option<(Vec<Vec3>, Vec<[u32; 3]>)> {
    if !vertices.is_empty() || !triangles.is_empty() {
        check.fail(
            format!("{field}.path"),
            "give either an OBJ `path` or `vertices` and `triangles`, not both",
        );
        return None;
    }
    if !check.positive(&format!("{field}.scale"), scale) {
        return None;
    }
    let read = origin
        .read_asset(path)
        .map_err(|reason| format!("cannot read OBJ file `{path}`: {reason}"))
        .and_then(|text| obj_triangles(&text, scale).map_err(|reason| format!("`{path}`: {reason}")));
    match read {
        Ok(shape) => Some((shape.positions, shape.triangles)),
        Err(reason) => {
            check.fail(format!("{field}.path"), reason);
            None
        }
    }
}

/// The mesh as a shape, or its problem noted in `check` against `field`.
fn mesh_or_problem(field: &str, mesh: Result<TriangleMesh, MeshError>, check: &mut Checker) -> Option<Shape> {
    match mesh {
        Ok(mesh) => Some(Shape::Mesh(Arc::new(mesh))),
        Err(error) => {
            let at = match error {
                MeshError::NotFinite { vertex } => format!("{field}.vertices[{vertex}]"),
                MeshError::NoSuchVertex { triangle, .. } | MeshError::Degenerate { triangle } => {
                    format!("{field}.triangles[{triangle}]")
                }
                MeshError::BadThickness { .. } => format!("{field}.sides.thickness"),
                MeshError::NoTriangles => format!("{field}.triangles"),
                MeshError::NotWholeRows { .. } => format!("{field}.heights"),
                MeshError::BadSpacing { .. } => format!("{field}.spacing"),
            };
            check.fail(at, error.to_string());
            None
        }
    }
}

/// The scripted motion of a collider labelled `label`, its problems noted in `check`.
fn build_motion(label: &str, motion: &MotionDesc, check: &mut Checker) -> ColliderMotion {
    match motion {
        MotionDesc::Static => ColliderMotion::Static,
        MotionDesc::Linear { velocity, start, stop } => {
            check.finite_vec(&format!("{label}.motion.velocity"), *velocity);
            check.finite(&format!("{label}.motion.start"), *start);
            if let Some(stop) = stop
                && check.finite(&format!("{label}.motion.stop"), *stop)
                && stop < start
            {
                check.fail(
                    format!("{label}.motion.stop"),
                    format!("must not be before start ({start} s), got {stop} s"),
                );
            }
            ColliderMotion::Linear {
                velocity: *velocity,
                start: *start,
                stop: *stop,
            }
        }
        MotionDesc::Waypoints { points, repeat } => {
            if points.is_empty() {
                check.fail(
                    format!("{label}.motion.points"),
                    "needs at least one (time, offset) waypoint",
                );
            }
            for (k, (t, p)) in points.iter().enumerate() {
                check.finite(&format!("{label}.motion.points[{k}].0"), *t);
                check.finite_vec(&format!("{label}.motion.points[{k}].1"), *p);
                if k > 0 && *t < points[k - 1].0 {
                    check.fail(
                        format!("{label}.motion.points[{k}]"),
                        "waypoint times must not decrease",
                    );
                }
            }
            ColliderMotion::Waypoints {
                points: points.clone(),
                repeat: *repeat,
            }
        }
        MotionDesc::Oscillate { amplitude, period } => {
            check.finite_vec(&format!("{label}.motion.amplitude"), *amplitude);
            check_period(&format!("{label}.motion.period"), *period, check);
            ColliderMotion::Oscillate {
                amplitude: *amplitude,
                period: *period,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use glam::{Quat, Vec3};

    use crate::collision::Shape;
    use crate::scene::{SceneOrigin, parse_scene};

    fn origin() -> SceneOrigin {
        SceneOrigin::File(PathBuf::from("shapes.ron"))
    }

    /// A scene of one small body and `colliders`.
    fn scene(colliders: &str) -> String {
        format!(
            "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1))], shaped_colliders: [{colliders}])"
        )
    }

    /// The problems of a scene whose only shaped collider is `collider`, as one message.
    fn problems(collider: &str) -> String {
        match parse_scene(&scene(collider), &origin()) {
            Ok(_) => String::new(),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn shaped_colliders_are_read_placed_and_turned() {
        let text = scene(
            "ShapedCollider(name: \"floor\", shape: Plane(normal: (0.0, 1.0, 0.0), offset: -0.5)),
            ShapedCollider(shape: Sphere(radius: 0.25), position: (1.0, 0.5, 0.0), friction: 0.9),
            ShapedCollider(shape: Capsule(half_length: 0.4, radius: 0.1), rotation: AxisAngle(axis: (0.0, 0.0, 2.0), degrees: 90.0), turning: Spin(angular_velocity: (0.0, 3.0, 0.0), ramp: 0.5)),
            ShapedCollider(shape: Box(half_extents: (0.5, 0.1, 0.2)), rotation: Quaternion(0.0, 0.0, 0.0, 1.0), motion: Oscillate(amplitude: (0.1, 0.0, 0.0), period: 2.0))",
        );
        let model = parse_scene(&text, &origin()).unwrap().model;
        let [floor, ball, capsule, block] = &model.shaped_colliders[..] else {
            panic!("four shaped colliders, got {:?}", model.shaped_colliders);
        };
        assert_eq!((floor.name.as_str(), floor.shape.clone()), ("floor", Shape::Plane));
        // The plane's surface is at y = -0.5: a point at y = 0 is 0.5 above it.
        let (distance, normal) = floor.over_step(0.0, 0.01).surface_at::<f32>(Vec3::ZERO.into());
        assert!((distance - 0.5).abs() < 1e-6 && (Vec3::from(normal) - Vec3::Y).length() < 1e-6);
        assert_eq!(
            (ball.name.as_str(), ball.position, ball.friction),
            ("shape1", Vec3::new(1.0, 0.5, 0.0), 0.9)
        );
        // A quarter turn about z lays the capsule's axis along -x.
        assert!((capsule.rotation * Vec3::Y - Vec3::NEG_X).length() < 1e-6);
        assert_eq!(
            capsule.turning,
            crate::collision::ColliderTurning::Spin {
                angular_velocity: Vec3::new(0.0, 3.0, 0.0),
                start: 0.0,
                ramp: 0.5
            }
        );
        assert_eq!(block.rotation, Quat::IDENTITY);
        assert!(matches!(
            block.motion,
            crate::collision::ColliderMotion::Oscillate { .. }
        ));
    }

    #[test]
    fn a_turned_plane_keeps_its_normal_and_offset_in_the_collider_frame() {
        let text =
            scene("ShapedCollider(shape: Plane(normal: (0.6, 0.8, 0.0), offset: 0.2), position: (0.0, 1.0, 0.0))");
        let plane = parse_scene(&text, &origin()).unwrap().model.shaped_colliders[0].over_step(0.0, 0.01);
        // Its surface passes through position + normal · offset, facing along the normal.
        let on_surface = Vec3::new(0.0, 1.0, 0.0) + Vec3::new(0.6, 0.8, 0.0) * 0.2;
        let (distance, normal) = plane.surface_at::<f32>(on_surface.into());
        assert!(distance.abs() < 1e-6, "{distance}");
        assert!((Vec3::from(normal) - Vec3::new(0.6, 0.8, 0.0)).length() < 1e-6);
    }

    #[test]
    fn bad_shapes_are_refused_naming_the_field() {
        for (collider, field, words) in [
            (
                "ShapedCollider(shape: Plane(normal: (0.0, 0.0, 0.0), offset: 0.0))",
                "shaped_colliders[0].shape.normal",
                "unit vector",
            ),
            (
                "ShapedCollider(shape: Plane(normal: (0.0, 2.0, 0.0), offset: 0.0))",
                "shaped_colliders[0].shape.normal",
                "length 2",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 0.0))",
                "shaped_colliders[0].shape.radius",
                "greater than zero",
            ),
            (
                "ShapedCollider(shape: Capsule(half_length: -1.0, radius: 0.1))",
                "shaped_colliders[0].shape.half_length",
                "zero or more",
            ),
            (
                "ShapedCollider(name: \"slab\", shape: Box(half_extents: (1.0, 0.0, 1.0)))",
                "shaped_colliders[0] \"slab\".shape.half_extents",
                "greater than zero",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), rotation: Quaternion(0.0, 0.0, 0.0, 2.0))",
                "shaped_colliders[0].rotation",
                "not a rotation",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), rotation: AxisAngle(axis: (0.0, 0.0, 0.0), degrees: 30.0))",
                "shaped_colliders[0].rotation.axis",
                "must not be zero",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), turning: Spin(angular_velocity: (0.0, inf, 0.0)))",
                "shaped_colliders[0].turning.angular_velocity",
                "finite",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), turning: Spin(angular_velocity: (0.0, 1.0, 0.0), ramp: -1.0))",
                "shaped_colliders[0].turning.ramp",
                "zero or more",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), turning: Waypoints(points: []))",
                "shaped_colliders[0].turning.points",
                "at least one",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), turning: Waypoints(points: [(0.0, None), (1.0, Quaternion(0.0, 0.0, 0.5, 0.5))]))",
                "shaped_colliders[0].turning.points[1].1",
                "not a rotation",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), turning: Waypoints(points: [(1.0, None), (0.5, None)]))",
                "shaped_colliders[0].turning.points[1]",
                "must not decrease",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), turning: Swing(axis: (0.0, 0.0, 0.0), degrees: 20.0, period: 1.0))",
                "shaped_colliders[0].turning.axis",
                "must not be zero",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), turning: Swing(axis: (0.0, 0.0, 1.0), degrees: 20.0, period: -1.0))",
                "shaped_colliders[0].turning.period",
                "greater than zero",
            ),
            (
                "ShapedCollider(shape: Sphere(radius: 1.0), motion: Oscillate(amplitude: (1.0, 0.0, 0.0), period: 0.0))",
                "shaped_colliders[0].motion.period",
                "greater than zero",
            ),
        ] {
            let message = problems(collider);
            assert!(
                message.contains(field) && message.contains(words),
                "{collider}: {message}"
            );
        }
        assert_eq!(problems("ShapedCollider(shape: Sphere(radius: 1.0))"), "");
    }

    #[test]
    fn an_attachment_names_one_collider_and_pinned_points() {
        let scene = |body: &str| {
            format!(
                "Scene(bodies: [Body(shape: Lattice(counts: (2, 2, 2), spacing: 0.1), {body})],
                       colliders: [Collider(name: \"hook\", center: (0.0, 1.0, 0.0), half_extents: (0.1, 0.1, 0.1))],
                       shaped_colliders: [ShapedCollider(name: \"pole\", shape: Sphere(radius: 0.1)),
                                          ShapedCollider(name: \"twin\", shape: Sphere(radius: 0.1)),
                                          ShapedCollider(name: \"twin\", shape: Sphere(radius: 0.2))])"
            )
        };
        let problems = |body: &str| match parse_scene(&scene(body), &origin()) {
            Ok(_) => String::new(),
            Err(e) => e.to_string(),
        };
        let model = parse_scene(&scene("pinned: [0, 3], attached_to: \"pole\""), &origin())
            .unwrap()
            .model;
        let attached: Vec<(usize, usize)> = model.attachments.iter().map(|a| (a.body, a.point)).collect();
        assert_eq!(attached, [(0, 0), (0, 3)]);
        assert_eq!(model.attachments[0].collider, crate::collision::ColliderId::Shape(0));
        let boxed = parse_scene(&scene("pinned: [1], attached_to: \"hook\""), &origin())
            .unwrap()
            .model;
        assert_eq!(boxed.attachments[0].collider, crate::collision::ColliderId::Box(0));
        for (body, words) in [
            ("pinned: [0], attached_to: \"mast\"", "no collider is named \"mast\""),
            ("pinned: [0], attached_to: \"twin\"", "2 colliders are named \"twin\""),
            ("attached_to: \"pole\"", "no pinned points to attach"),
        ] {
            let message = problems(body);
            assert!(
                message.contains("bodies[0].attached_to") && message.contains(words),
                "{body}: {message}"
            );
        }
    }
}

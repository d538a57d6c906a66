//! Shapes against analytic and brute-force references, and their contact formula.

use glam::{Quat, Vec3};
use proptest::prelude::*;

use super::*;
use crate::collision::ConvexHull;
use crate::collision::colliders::{ColliderTurning, SceneShapeCollider};
use crate::integration::{integrate_position, integrate_velocity};
use crate::lanes::{LaneKernel, run_in_widest_lanes};

const G: f32 = 9.81;

/// The shape's signed distance at `p` and its normal, one point at a time.
fn surface(shape: &Shape, p: Vec3) -> (f32, Vec3) {
    let (d, n) = shape.surface_of::<f32>(p.into());
    (d, n.into())
}

/// The distance from `p` to the nearest of `samples` surface points, negative where `inside`.
fn nearest_sample(p: Vec3, samples: &[Vec3], inside: bool) -> f32 {
    let nearest = samples.iter().map(|&s| (p - s).length()).fold(f32::INFINITY, f32::min);
    if inside { -nearest } else { nearest }
}

/// Points spread over a box's faces, `n` by `n` per face.
fn cuboid_samples(e: Vec3, n: usize) -> Vec<Vec3> {
    let t = |k: usize| -1.0 + 2.0 * k as f32 / (n - 1) as f32;
    let mut samples = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [-1.0, 1.0] {
            for i in 0..n {
                for j in 0..n {
                    let mut p = Vec3::ZERO;
                    p[axis] = side * e[axis];
                    (p[u], p[v]) = (t(i) * e[u], t(j) * e[v]);
                    samples.push(p);
                }
            }
        }
    }
    samples
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Each shape's signed distance is the distance to the nearest of many points spread over
    /// its surface (negative inside), and its normal points to where the distance grows at the
    /// rate of one: a step along it adds the step to the distance, and a step back by the
    /// distance lands on the surface.
    #[test]
    fn signed_distances_and_normals_match_the_surface(
        p in (-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0),
        size in (0.1f32..1.0, 0.1f32..1.0, 0.1f32..1.0),
        kind in 0u8..4,
    ) {
        let p = Vec3::new(p.0, p.1, p.2);
        let (shape, reference, resolution) = match kind {
            0 => (Shape::Plane, p.y, 0.0),
            1 => (Shape::Sphere { radius: size.0 }, p.length() - size.0, 0.0),
            2 => {
                let (h, r) = (size.0, size.1);
                // The segment sampled every 1/2000 of its length.
                let along: Vec<Vec3> = (0..=2000).map(|k| Vec3::new(0.0, -h + 2.0 * h * k as f32 / 2000.0, 0.0)).collect();
                (Shape::Capsule { half_length: h, radius: r }, nearest_sample(p, &along, false) - r, h / 1000.0)
            }
            _ => {
                let e = Vec3::new(size.0, size.1, size.2);
                let inside = p.abs().cmplt(e).all();
                let n = 120;
                let reference = if inside {
                    // Inside, the nearest face is the nearest plane of the six.
                    -(e - p.abs()).min_element()
                } else {
                    nearest_sample(p, &cuboid_samples(e, n), false)
                };
                (Shape::Cuboid { half_extents: e }, reference, 2.0 * e.max_element() / (n - 1) as f32)
            }
        };
        let (d, n) = surface(&shape, p);
        prop_assert!((d - reference).abs() <= resolution + 1e-4, "{shape:?} at {p}: {d} against {reference}");
        prop_assert!((n.length() - 1.0).abs() < 1e-5, "unit normal {n}");
        let on_surface = p - n * d;
        prop_assert!(surface(&shape, on_surface).0.abs() < 1e-4, "{shape:?}: {on_surface} is {} off", surface(&shape, on_surface).0);
        if d > 1e-3 {
            let further = surface(&shape, p + n * 1e-3).0;
            prop_assert!((further - d - 1e-3).abs() < 1e-5, "{shape:?}: {further} after a step from {d}");
        }
    }
}

/// The contact formula over points in rows of lanes, the rest one at a time.
struct Collide<'a> {
    points: &'a mut [(Vec3, Vec3, f32)],
    collider: &'a ShapeCollider,
    dt: f32,
}

crate::lane_kernel!(Collide<'_> => Vec<bool>, |kernel| collide_all::<W>(kernel));

fn collide_all<W: Real>(kernel: Collide<'_>) -> Vec<bool> {
    let lanes = W::LANES;
    let mut touched = Vec::new();
    for row in kernel.points.chunks_mut(lanes) {
        if row.len() < lanes {
            for (p, v, r) in row.iter_mut() {
                touched.push(collide_point_with_shape(p, v, *r, 0.4, kernel.collider, kernel.dt));
            }
            continue;
        }
        let column = |f: &dyn Fn(&(Vec3, Vec3, f32)) -> f32| row.iter().map(f).collect::<Vec<f32>>();
        let load = |f: &dyn Fn(&(Vec3, Vec3, f32)) -> f32| W::load(&column(f), 0);
        let mut p = V3::new(load(&|q| q.0.x), load(&|q| q.0.y), load(&|q| q.0.z));
        let mut v = V3::new(load(&|q| q.1.x), load(&|q| q.1.y), load(&|q| q.1.z));
        let radius = load(&|q| q.2);
        let mask = W::bits(collide_point_with_shape_of(
            &mut p,
            &mut v,
            radius,
            0.4,
            kernel.collider,
            kernel.dt,
        ));
        let mut out = vec![0.0; lanes];
        let mut unload = |value: W| {
            value.store(&mut out, 0);
            out.clone()
        };
        let (px, py, pz, vx, vy, vz) = (
            unload(p.x),
            unload(p.y),
            unload(p.z),
            unload(v.x),
            unload(v.y),
            unload(v.z),
        );
        for (k, point) in row.iter_mut().enumerate() {
            (point.0, point.1) = (Vec3::new(px[k], py[k], pz[k]), Vec3::new(vx[k], vy[k], vz[k]));
            touched.push(mask >> k & 1 == 1);
        }
    }
    touched
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The formula in the widest lanes and in portable lanes gives the bits it gives one point at
    /// a time, for every shape, turned, moving and spinning.
    #[test]
    fn shape_contacts_in_lanes_are_the_contacts_one_at_a_time(
        raw in prop::collection::vec(((-1.5f32..1.5, -1.5f32..1.5, -1.5f32..1.5), (-5.0f32..5.0, -5.0f32..5.0, -5.0f32..5.0), 0.0f32..0.1), 0..60),
        kind in 0u8..5,
        turn in (-3.0f32..3.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
        spin in (-30.0f32..30.0, -2.0f32..2.0),
    ) {
        let shape = match kind {
            0 => Shape::Plane,
            1 => Shape::Sphere { radius: 0.6 },
            2 => Shape::Capsule { half_length: 0.5, radius: 0.3 },
            3 => Shape::Cuboid { half_extents: Vec3::new(0.7, 0.1, 0.4) },
            _ => rock(),
        };
        let axis = Vec3::new(turn.1, turn.2, turn.3).try_normalize().unwrap_or(Vec3::Y);
        let dt = 1.0 / 120.0;
        let collider = ShapeCollider::at_rest(shape, Vec3::new(0.1, -0.2, 0.05), Quat::from_axis_angle(axis, turn.0), 0.7)
            .moving(Vec3::new(spin.1, 0.0, -spin.1), axis * spin.0, dt);
        let points: Vec<(Vec3, Vec3, f32)> = raw.iter().map(|&(p, v, r)| (Vec3::new(p.0, p.1, p.2), Vec3::new(v.0, v.1, v.2), r)).collect();
        let mut one_at_a_time = points.clone();
        let expected: Vec<bool> = one_at_a_time.iter_mut().map(|(p, v, r)| collide_point_with_shape(p, v, *r, 0.4, &collider, dt)).collect();
        let bits = |points: &[(Vec3, Vec3, f32)]| points.iter().map(|(p, v, _)| [p.x, p.y, p.z, v.x, v.y, v.z].map(f32::to_bits)).collect::<Vec<_>>();
        let mut widest = points.clone();
        let touched = run_in_widest_lanes(Collide { points: &mut widest, collider: &collider, dt });
        prop_assert_eq!(&touched, &expected);
        prop_assert_eq!(bits(&widest), bits(&one_at_a_time));
        let mut portable = points.clone();
        let touched = Collide { points: &mut portable, collider: &collider, dt }.run::<crate::lanes::Lanes<8>>();
        prop_assert_eq!(&touched, &expected);
        prop_assert_eq!(bits(&portable), bits(&one_at_a_time));
    }
}

/// An irregular convex rock about 0.5 m across: the hull of points on a squashed, lumpy ball.
fn rock() -> Shape {
    let points: Vec<Vec3> = (0..24)
        .map(|k| {
            let (u, v) = ((k as f32 * 0.754).fract(), (k as f32 * 0.5698 + 0.3).fract());
            let (theta, z) = (u * std::f32::consts::TAU, 2.0 * v - 1.0);
            let r = (1.0 - z * z).sqrt();
            Vec3::new(r * theta.cos() * 0.3, z * 0.15, r * theta.sin() * 0.25) * (1.0 + 0.2 * (k as f32 * 1.7).sin())
        })
        .collect();
    Shape::Hull(Arc::new(ConvexHull::new(&points).unwrap()))
}

/// Steps one point under gravity against `collider` as the pipeline does (velocity, then the
/// contact, then position), and returns its positions after every step.
fn fall(
    mut p: Vec3,
    mut v: Vec3,
    radius: f32,
    friction: f32,
    collider: &ShapeCollider,
    dt: f32,
    steps: usize,
) -> Vec<Vec3> {
    let gravity = Vec3::new(0.0, -G, 0.0);
    (0..steps)
        .map(|_| {
            v = integrate_velocity(v, gravity, 1.0, dt);
            collide_point_with_shape(&mut p, &mut v, radius, friction, collider, dt);
            p = integrate_position(p, v, dt);
            p
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// A point falling at 20 m/s onto a 2 mm plate, two steps per 60 Hz frame, never ends a step
    /// inside it, tilted or not, landing on it or passing its edge.
    #[test]
    fn a_fast_point_never_passes_through_a_thin_plate(
        height in 0.05f32..2.0,
        offset in (-0.4f32..0.4, -0.4f32..0.4),
        tilt in -0.3f32..0.3,
        radius in 0.001f32..0.02,
        as_hull in any::<bool>(),
    ) {
        let corners: Vec<Vec3> = (0..8).map(|k| Vec3::new(
            if k & 1 == 0 { -0.5 } else { 0.5 },
            if k & 2 == 0 { -0.001 } else { 0.001 },
            if k & 4 == 0 { -0.5 } else { 0.5 },
        )).collect();
        let shape = if as_hull {
            Shape::Hull(Arc::new(ConvexHull::new(&corners).unwrap()))
        } else {
            Shape::Cuboid { half_extents: Vec3::new(0.5, 0.001, 0.5) }
        };
        let plate = ShapeCollider::at_rest(
            shape,
            Vec3::ZERO,
            Quat::from_rotation_z(tilt),
            1.0,
        );
        let start = plate.axes * Vec3::new(offset.0, height, offset.1);
        let path = fall(start, Vec3::new(0.0, -20.0, 0.0), radius, 1.0, &plate, 1.0 / 120.0, 240);
        for (step, p) in path.iter().enumerate() {
            let (d, _) = plate.surface_at::<f32>((*p).into());
            prop_assert!(d >= radius - 1e-5, "step {step}: {p} is {d} from the plate, radius {radius}");
        }
    }
}

/// A plane tilted by `angle` about z (its downhill direction -x turned by the angle).
fn slope(angle: f32, friction: f32) -> ShapeCollider {
    ShapeCollider::at_rest(Shape::Plane, Vec3::ZERO, Quat::from_rotation_z(angle), friction)
}

#[test]
fn a_point_on_a_slope_stays_or_slides_as_coulomb_says() {
    let (dt, steps) = (1.0 / 120.0, 120);
    let t = dt * steps as f32;
    for (degrees, mu) in [
        (10.0f32, 0.3f32),
        (20.0, 0.3),
        (30.0, 0.3),
        (30.0, 0.7),
        (45.0, 0.5),
        (60.0, 0.2),
    ] {
        let theta = degrees.to_radians();
        let plane = slope(theta, mu);
        let radius = 0.01;
        let start = plane.axes * Vec3::new(0.0, radius, 0.0);
        let path = fall(start, Vec3::ZERO, radius, mu, &plane, dt, steps);
        let moved = (*path.last().unwrap() - start).length();
        if theta.tan() < mu {
            assert!(moved < 1e-5, "{degrees} degrees, mu {mu}: moved {moved} m");
        } else {
            // Semi-implicit Euler: after n steps of a constant acceleration a, x = a dt² n(n+1)/2.
            let measured = 2.0 * moved / (t * t * (1.0 + 1.0 / steps as f32));
            let expected = G * (theta.sin() - mu * theta.cos());
            assert!(
                (measured / expected - 1.0).abs() < 0.02,
                "{degrees} degrees, mu {mu}: {measured} m/s² against {expected}"
            );
        }
    }
}

#[test]
fn a_point_on_a_turntable_turns_with_it_until_friction_gives_way() {
    let (dt, steps) = (1.0 / 120.0, 240);
    let (mu, r) = (0.5f32, 0.2f32);
    for omega in [2.0f32, 4.0, 4.7, 5.2, 7.0, 10.0] {
        let disc = ShapeCollider::at_rest(Shape::Plane, Vec3::ZERO, Quat::IDENTITY, mu).moving(
            Vec3::ZERO,
            Vec3::new(0.0, omega, 0.0),
            dt,
        );
        // Starts moving with the disc under it.
        let start = Vec3::new(r, 0.01, 0.0);
        let v = disc.material_velocity_at::<f32>(start.into()).into();
        let path = fall(start, v, 0.01, mu, &disc, dt, steps);
        let from_axis = |p: &Vec3| Vec3::new(p.x, 0.0, p.z).length();
        let farthest = path.iter().map(from_axis).fold(0.0, f32::max);
        // The disc can hold it while ω² r ≤ μ g (a little short of it: the step's chord).
        if omega * omega * r < 0.95 * mu * G {
            assert!((farthest - r).abs() < 0.01 * r, "ω {omega}: out to {farthest} from {r}");
        } else if omega * omega * r > 1.05 * mu * G {
            assert!(farthest > 1.5 * r, "ω {omega}: held at {farthest}");
        }
    }
}

/// Steps one point under `gravity` against a scene collider as the pipeline does, the collider
/// posed over each step (the point's friction the collider's), and returns the point's distance from the collider's surface at the end
/// of every step (where the collider then is).
fn ride(
    mut p: Vec3,
    mut v: Vec3,
    radius: f32,
    collider: &SceneShapeCollider,
    gravity: Vec3,
    dt: f32,
    steps: usize,
) -> Vec<(Vec3, f32)> {
    (0..steps)
        .map(|step| {
            let t = step as f32 * dt;
            v = integrate_velocity(v, gravity, 1.0, dt);
            collide_point_with_shape(
                &mut p,
                &mut v,
                radius,
                collider.friction,
                &collider.over_step(t, dt),
                dt,
            );
            p = integrate_position(p, v, dt);
            let (d, _) = collider.over_step(t + dt, dt).surface_at::<f32>(p.into());
            (p, d)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// A paddle 2 cm thick spinning at 30 rad/s never ends a step with a point inside it: not one
    /// it sweeps into at rest, nor one thrown at it at 20 m/s (the contact is solved in the
    /// paddle's frame at the end of each step; a straight step against the turning surface would
    /// end up to ω² r dt² / 2 inside).
    #[test]
    fn a_spinning_paddle_never_sweeps_a_point_inside(
        start in (-0.35f32..0.35, -0.35f32..0.35, -0.08f32..0.08),
        speed in 0.0f32..20.0,
        heading in (-1.0f32..1.0, -1.0f32..1.0),
        radius in 0.002f32..0.02,
        omega in prop::sample::select(vec![-30.0f32, 12.0, 30.0]),
    ) {
        let paddle = SceneShapeCollider {
            turning: ColliderTurning::Spin { angular_velocity: Vec3::new(0.0, 0.0, omega), start: 0.0, ramp: 0.0 },
            ..SceneShapeCollider::fixed(
                "paddle",
                Shape::Cuboid { half_extents: Vec3::new(0.3, 0.01, 0.1) },
                Vec3::ZERO,
                Quat::IDENTITY,
                0.5,
            )
        };
        let p = Vec3::new(start.0, start.1, start.2);
        let dt = 1.0 / 120.0;
        // Starts outside the paddle (points the paddle starts inside are pushed out, not swept).
        prop_assume!(paddle.over_step(0.0, dt).surface_at::<f32>(p.into()).0 > radius);
        let v = Vec3::new(heading.0, heading.1, 0.0).normalize_or_zero() * speed;
        for (step, (p, d)) in ride(p, v, radius, &paddle, Vec3::ZERO, dt, 240).iter().enumerate() {
            prop_assert!(d >= &(radius - 1e-5), "step {step}: {p} is {d} from the paddle, radius {radius}");
        }
    }
}

#[test]
fn a_point_on_a_swinging_see_saw_stays_where_it_rests_on_it() {
    // A plank rocking ±10° about its centre every 2 s; a point resting 0.3 m out, held by
    // friction (tan 10° = 0.18 < μ = 0.8), rides it: in the plank's frame it stays put.
    let plank = SceneShapeCollider {
        turning: ColliderTurning::Swing {
            axis: Vec3::Z,
            amplitude: 10f32.to_radians(),
            period: 2.0,
        },
        ..SceneShapeCollider::fixed(
            "see-saw",
            Shape::Cuboid {
                half_extents: Vec3::new(0.5, 0.02, 0.2),
            },
            Vec3::ZERO,
            Quat::IDENTITY,
            0.8,
        )
    };
    let (dt, radius) = (1.0 / 600.0, 0.01);
    let rest = Vec3::new(0.3, 0.02 + radius, 0.0);
    let gravity = Vec3::new(0.0, -G, 0.0);
    let path = ride(rest, Vec3::ZERO, radius, &plank, gravity, dt, 2400);
    for (step, (p, d)) in path.iter().enumerate() {
        let pose = plank.pose_at((step + 1) as f32 * dt);
        let on_plank = pose.rotation.inverse() * (*p - pose.position);
        assert!(
            (on_plank - rest).length() < 2e-3 && *d > radius - 1e-5,
            "step {step}: at {on_plank} on the plank, {d} from it"
        );
    }
    // It did turn: the point went up and down with the plank's end by ±5 cm.
    let heights = path.iter().map(|(p, _)| p.y);
    let (low, high) = heights.fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), y| (l.min(y), h.max(y)));
    assert!(high - low > 0.09, "{low}..{high}");
}

/// A point dropped on a bouncy floor rises back to `e²` of the height it fell from (within 3%
/// and 2 mm), bounce after bounce, and comes to rest once it meets the floor slower than the bounce threshold; a
/// floor without restitution stops it at once.
#[test]
fn a_ball_bounces_to_e_squared_of_its_height_and_then_rests() {
    let dt = 1.0 / 600.0;
    let g = 9.81;
    for e in [0.3f32, 0.6, 0.9] {
        let floor = ShapeCollider::at_rest(Shape::Plane, Vec3::ZERO, Quat::IDENTITY, 0.0).with_restitution(e);
        let (radius, height) = (0.01, 1.0);
        let (mut p, mut v) = (Vec3::new(0.0, radius + height, 0.0), Vec3::ZERO);
        let mut peaks = Vec::new();
        let mut rising = false;
        for _ in 0..(20.0 / dt) as usize {
            v.y -= g * dt;
            collide_point_with_shape(&mut p, &mut v, radius, 0.0, &floor, dt);
            p += v * dt;
            if rising && v.y <= 0.0 {
                peaks.push(p.y - radius);
            }
            rising = v.y > 0.0;
            assert!(p.y >= radius - 1e-5, "e = {e}: the point went into the floor, at {p}");
        }
        assert!(peaks.len() >= 2, "e = {e}: peaks {peaks:?}");
        // Bounces of 5 cm and more: below that the few millimetres a speculative contact turns
        // the point back early (its approach over one step) are more than 3% of the height.
        let mut dropped_from = height;
        for (k, &peak) in peaks.iter().take(2).enumerate() {
            let expected = e * e * dropped_from;
            dropped_from = peak;
            if expected < 0.05 {
                break;
            }
            assert!(
                (peak - expected).abs() < 0.03 * expected + 2e-3,
                "e = {e}: bounce {k} rose to {peak}, expected {expected}"
            );
        }
        // At the end it rests on the floor.
        assert!(
            v.y.abs() < 0.05 && p.y - radius < 0.02,
            "e = {e}: still bouncing at {p}, {v}"
        );
    }
    // No restitution: it stays down after the first contact.
    let floor = ShapeCollider::at_rest(Shape::Plane, Vec3::ZERO, Quat::IDENTITY, 0.0);
    let (mut p, mut v) = (Vec3::new(0.0, 0.5, 0.0), Vec3::ZERO);
    for _ in 0..1200 {
        v.y -= g * dt;
        collide_point_with_shape(&mut p, &mut v, 0.01, 0.0, &floor, dt);
        p += v * dt;
    }
    assert!(p.y < 0.0101 && v.y.abs() < 1e-3, "{p} {v}");
}

use std::sync::LazyLock;

use glam::Vec3;
use proptest::prelude::*;

use super::ray::{point_hit, skin_hit, skin_of};
use super::*;
use crate::diagnostics::{BodyState, SceneState};
use crate::ecs::Simulation;
use crate::model::{BodyModel, SceneModel};
use crate::scene::{SceneOrigin, load_scene};

fn builtin(name: &str) -> SceneModel {
    load_scene(&SceneOrigin::builtin(name).unwrap()).unwrap().model
}

/// A body at `positions` with collision radius `radius` and skin `surface`, on the settings of
/// a built-in scene's first body.
fn body(positions: &[Vec3], radius: f32, surface: &[[u32; 3]]) -> BodyModel {
    let mut body = builtin("two_bodies").bodies.swap_remove(0);
    let n = positions.len();
    body.positions = positions.to_vec();
    body.velocities = vec![Vec3::ZERO; n];
    body.masses = vec![0.01; n];
    body.radii = vec![radius; n];
    body.pinned = vec![false; n];
    body.triangles = Vec::new();
    body.surface = surface.to_vec();
    body
}

/// A scene of `bodies`, and their state at their initial positions.
fn scene(bodies: Vec<BodyModel>) -> (SceneModel, SceneState) {
    let mut model = builtin("two_bodies");
    model.bodies = bodies;
    model.attachments.clear();
    let state = state_of(&model);
    (model, state)
}

fn state_of(model: &SceneModel) -> SceneState {
    SceneState {
        frame: 0,
        time: 0.0,
        bodies: model
            .bodies
            .iter()
            .map(|b| BodyState {
                name: b.name.clone(),
                positions: b.positions.iter().map(|p| p.to_array()).collect(),
                velocities: vec![[0.0; 3]; b.point_count()],
            })
            .collect(),
    }
}

/// The unit right triangle in the plane z = `z`.
fn unit_triangle(z: f32, radius: f32) -> BodyModel {
    body(
        &[Vec3::new(0.0, 0.0, z), Vec3::new(1.0, 0.0, z), Vec3::new(0.0, 1.0, z)],
        radius,
        &[[0, 1, 2]],
    )
}

fn down_from(origin: Vec3) -> Ray {
    Ray::unbounded(origin, Vec3::NEG_Z).unwrap()
}

#[test]
fn a_ray_at_a_triangle_hits_it_at_the_exact_distance_from_either_side() {
    let (model, state) = scene(vec![unit_triangle(0.0, 1e-3)]);
    let hit = ray_cast(&model, &state, &down_from(Vec3::new(0.25, 0.25, 2.0))).unwrap();
    assert_eq!(
        hit,
        RayHit {
            body: 0,
            point: 0,
            triangle: Some(0),
            distance: 2.0,
            position: Vec3::new(0.25, 0.25, 0.0),
        }
    );
    // From below, and nearer the second corner: that corner is the point hit.
    let up = Ray::unbounded(Vec3::new(0.75, 0.125, -3.0), Vec3::Z).unwrap();
    let hit = ray_cast(&model, &state, &up).unwrap();
    assert_eq!((hit.point, hit.triangle, hit.distance), (1, Some(0), 3.0));
}

#[test]
fn a_ray_at_a_point_of_a_body_without_a_skin_hits_its_sphere_at_the_exact_distance() {
    let (model, state) = scene(vec![body(&[Vec3::new(3.0, 0.0, 0.0), Vec3::ZERO], 0.5, &[])]);
    let hit = ray_cast(&model, &state, &down_from(Vec3::new(0.0, 0.0, 5.0))).unwrap();
    assert_eq!(
        hit,
        RayHit {
            body: 0,
            point: 1,
            triangle: None,
            distance: 4.5,
            position: Vec3::new(0.0, 0.0, 0.5),
        }
    );
    // Starting inside the sphere is a hit where the ray starts.
    let inside = ray_cast(&model, &state, &down_from(Vec3::new(0.1, 0.0, 0.2))).unwrap();
    assert_eq!((inside.point, inside.distance), (1, 0.0));
}

#[test]
fn a_ray_that_misses_the_skin_but_grazes_a_point_hits_the_point() {
    let (model, state) = scene(vec![unit_triangle(0.0, 0.1)]);
    // Just past the second corner, outside the triangle but inside that corner's sphere.
    let hit = ray_cast(&model, &state, &down_from(Vec3::new(1.05, 0.0, 1.0))).unwrap();
    assert_eq!((hit.point, hit.triangle), (1, None));
    assert!(
        (hit.distance - (1.0 - (0.1f32 * 0.1 - 0.05 * 0.05).sqrt())).abs() < 1e-6,
        "{hit:?}"
    );
    // Far from every corner, the skin is hit even though spheres stick out in front of it.
    let (model, state) = scene(vec![unit_triangle(0.0, 0.2)]);
    let hit = ray_cast(&model, &state, &down_from(Vec3::new(0.1, 0.1, 1.0))).unwrap();
    assert_eq!((hit.triangle, hit.distance), (Some(0), 1.0));
}

#[test]
fn the_nearest_of_two_bodies_is_hit_whichever_comes_first_in_the_scene() {
    for (near, far) in [(0, 1), (1, 0)] {
        let mut bodies = vec![unit_triangle(0.0, 1e-3), unit_triangle(0.0, 1e-3)];
        bodies[near] = unit_triangle(1.0, 1e-3);
        let (model, state) = scene(bodies);
        let hit = ray_cast(&model, &state, &down_from(Vec3::new(0.2, 0.3, 3.0))).unwrap();
        assert_eq!((hit.body, hit.distance), (near, 2.0), "far body {far}");
    }
}

#[test]
fn equal_distances_go_to_the_lowest_body() {
    let (model, state) = scene(vec![unit_triangle(0.0, 1e-3), unit_triangle(0.0, 1e-3)]);
    let hit = ray_cast(&model, &state, &down_from(Vec3::new(0.2, 0.3, 3.0))).unwrap();
    assert_eq!((hit.body, hit.distance), (0, 3.0));
}

#[test]
fn a_ray_that_passes_every_body_or_points_away_hits_nothing() {
    let (model, state) = scene(vec![
        unit_triangle(0.0, 0.1),
        body(&[Vec3::new(5.0, 5.0, 0.0)], 0.5, &[]),
    ]);
    assert_eq!(ray_cast(&model, &state, &down_from(Vec3::new(2.0, 2.0, 1.0))), None);
    let away = Ray::unbounded(Vec3::new(0.25, 0.25, 1.0), Vec3::Z).unwrap();
    assert_eq!(ray_cast(&model, &state, &away), None);
    let along_the_plane = Ray::unbounded(Vec3::new(-1.0, 0.3, 0.0), Vec3::X).unwrap();
    assert_eq!(
        ray_cast(&model, &state, &along_the_plane),
        None,
        "a ray in the triangle's plane meets it nowhere"
    );
}

#[test]
fn the_greatest_distance_is_respected() {
    let (model, state) = scene(vec![unit_triangle(0.0, 1e-3)]);
    let origin = Vec3::new(0.25, 0.25, 2.0);
    let short = Ray::new(origin, Vec3::NEG_Z, 1.999).unwrap();
    assert_eq!(ray_cast(&model, &state, &short), None);
    let exact = Ray::new(origin, Vec3::NEG_Z, 2.0).unwrap();
    assert_eq!(ray_cast(&model, &state, &exact).map(|h| h.distance), Some(2.0));
}

#[test]
fn bad_rays_are_refused_naming_what_is_wrong() {
    let nan = Vec3::new(f32::NAN, 0.0, 0.0);
    assert!(matches!(Ray::new(nan, Vec3::X, 1.0), Err(RayError::BadOrigin { .. })));
    for direction in [Vec3::ZERO, nan, Vec3::new(f32::INFINITY, 0.0, 0.0)] {
        assert!(
            matches!(Ray::new(Vec3::ZERO, direction, 1.0), Err(RayError::BadDirection { .. })),
            "{direction}"
        );
    }
    for max_distance in [-1.0, f32::NAN, f32::NEG_INFINITY] {
        assert!(
            matches!(
                Ray::new(Vec3::ZERO, Vec3::X, max_distance),
                Err(RayError::BadMaxDistance { .. })
            ),
            "{max_distance}"
        );
    }
    let message = Ray::new(Vec3::ZERO, Vec3::ZERO, 1.0).unwrap_err().to_string();
    assert!(message.contains("direction"), "{message}");
}

#[test]
fn a_long_or_tiny_direction_is_normalised() {
    for direction in [
        Vec3::new(3e38, 3e38, 0.0),
        Vec3::new(1e-40, 0.0, 1e-40),
        Vec3::new(0.0, 2.0, 0.0),
    ] {
        let ray = Ray::unbounded(Vec3::ZERO, direction).unwrap();
        assert!(
            (ray.direction().length() - 1.0).abs() < 1e-6,
            "{direction}: {}",
            ray.direction()
        );
    }
}

#[test]
fn a_state_of_another_scene_is_no_panic() {
    let (model, mut state) = scene(vec![unit_triangle(0.0, 0.1), unit_triangle(1.0, 0.1)]);
    state.bodies[1].positions.truncate(1);
    let mut short_model = model.clone();
    short_model.bodies.truncate(1);
    let ray = down_from(Vec3::new(0.25, 0.25, 3.0));
    assert_eq!(ray_cast(&model, &state, &ray).map(|h| h.body), Some(0));
    assert_eq!(ray_cast(&short_model, &state, &ray).map(|h| h.body), Some(0));
    assert_eq!(ray_cast(&model, &SceneState::default(), &ray), None);
}

/// The nearest hit by brute force, without boxes or early exits: every body's hit on its skin
/// (or else on its points), then the least `(distance, body)`.
fn reference(model: &SceneModel, state: &SceneState, ray: &Ray) -> Option<RayHit> {
    model
        .bodies
        .iter()
        .zip(&state.bodies)
        .enumerate()
        .filter_map(|(b, (body, now))| {
            skin_hit(b, skin_of(body), &now.positions, ray).or_else(|| point_hit(b, body, &now.positions, ray))
        })
        .min_by(|x, y| x.distance.total_cmp(&y.distance).then(x.body.cmp(&y.body)))
}

/// Built-in scenes after some frames, each with the box that holds its bodies.
static STATES: LazyLock<Vec<(SceneModel, SceneState, Vec3, Vec3)>> = LazyLock::new(|| {
    ["two_bodies", "cloth", "mesh", "viscosity"]
        .iter()
        .map(|name| {
            let model = builtin(name);
            let mut sim = Simulation::new(&model);
            for _ in 0..20 {
                sim.step_frame().unwrap();
            }
            let state = sim.state();
            let points = state
                .bodies
                .iter()
                .flat_map(|b| &b.positions)
                .map(|&p| Vec3::from_array(p));
            let (lo, hi) = points.fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p), hi.max(p))
            });
            (model, state, lo, hi)
        })
        .collect()
});

/// A ray from somewhere about the scene's box towards a point inside it, as far as a random
/// distance (or without a limit).
fn ray_about(lo: Vec3, hi: Vec3, from: Vec3, to: Vec3, reach: Option<f32>) -> Option<Ray> {
    let size = hi - lo;
    let origin = lo - size + from * size * 3.0;
    let target = lo + to * size;
    let reach = reach.map_or(f32::INFINITY, |r| r * size.length() * 2.0);
    Ray::new(origin, target - origin, reach).ok()
}

fn unit_vec3() -> impl Strategy<Value = Vec3> {
    (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    /// The ray cast, with its boxes and early exits, finds exactly the hit brute force does.
    #[test]
    fn the_ray_cast_matches_brute_force_on_builtin_scenes(
        scene in 0..4usize,
        from in unit_vec3(),
        to in unit_vec3(),
        reach in proptest::option::of(0.0f32..1.0),
    ) {
        let (model, state, lo, hi) = &STATES[scene];
        let Some(ray) = ray_about(*lo, *hi, from, to, reach) else { return Ok(()) };
        let got = ray_cast(model, state, &ray);
        prop_assert_eq!(got, reference(model, state, &ray));
        if let Some(hit) = got {
            prop_assert!(hit.distance <= ray.max_distance());
            prop_assert!(hit.position.distance(ray.at(hit.distance)) < 1e-6);
        }
    }
}

#[test]
fn rays_aimed_at_each_body_of_the_builtin_scenes_from_around_it_mostly_hit() {
    for (model, state, lo, hi) in STATES.iter() {
        let reach = 4.0 * (*hi - *lo).length();
        let mut hits = 0;
        for (b, body) in state.bodies.iter().enumerate() {
            let centre =
                body.positions.iter().map(|&p| Vec3::from_array(p)).sum::<Vec3>() / body.positions.len() as f32;
            for k in 0..16 {
                let angle = k as f32 * std::f32::consts::TAU / 16.0;
                let origin = centre + Vec3::new(angle.cos(), 0.3, angle.sin()) * reach;
                let hit = ray_cast(model, state, &Ray::unbounded(origin, centre - origin).unwrap());
                hits += usize::from(hit.is_some_and(|h| h.body == b));
            }
        }
        let rays = 16 * state.bodies.len();
        assert!(
            hits * 4 >= rays * 3,
            "{}: {hits} of {rays} rays at a body hit it",
            model.name
        );
    }
}

use std::sync::Arc;

use glam::{Quat, Vec3};
use proptest::prelude::*;

use super::*;
use crate::collision::{Shape, ShapeCollider, collide_point_with_shape, collide_point_with_shape_of};

/// `mesh`'s triangles as a mesh of triangles in no known arrangement, which a tree finds (a
/// heightfield's cells find its own).
fn as_general_mesh(mesh: &TriangleMesh) -> TriangleMesh {
    let (vertices, triangles) = mesh.vertices_and_triangles();
    let general = TriangleMesh::new(&vertices, &triangles, mesh.sides()).unwrap();
    assert!(general.tree().is_some());
    general
}

/// A wavy floor of `columns × columns` vertices, 5 cm apart.
fn wavy_floor(columns: usize, sides: MeshSides) -> TriangleMesh {
    let heights: Vec<f32> = (0..columns * columns)
        .map(|i| {
            let (x, z) = ((i % columns) as f32, (i / columns) as f32);
            0.03 * (0.7 * x).sin() * (0.5 * z).cos()
        })
        .collect();
    TriangleMesh::heightfield(&heights, columns, (0.05, 0.05), sides).unwrap()
}

#[test]
fn bad_meshes_are_refused_naming_what_is_wrong() {
    let v = [Vec3::ZERO, Vec3::X, Vec3::Z, Vec3::X * 2.0];
    let both = MeshSides::Both { thickness: 0.0 };
    assert_eq!(TriangleMesh::new(&v, &[], both), Err(MeshError::NoTriangles));
    assert_eq!(
        TriangleMesh::new(&v, &[[0, 1, 3]], both),
        Err(MeshError::Degenerate { triangle: 0 })
    );
    assert_eq!(
        TriangleMesh::new(&v, &[[0, 2, 1], [0, 1, 9]], both),
        Err(MeshError::NoSuchVertex {
            triangle: 1,
            index: 9,
            vertices: 4
        })
    );
    let nan = [Vec3::ZERO, Vec3::X, Vec3::splat(f32::NAN)];
    assert_eq!(
        TriangleMesh::new(&nan, &[[0, 1, 2]], both),
        Err(MeshError::NotFinite { vertex: 2 })
    );
    assert_eq!(
        TriangleMesh::new(&v, &[[0, 2, 1]], MeshSides::Both { thickness: -1.0 }),
        Err(MeshError::BadThickness { thickness: -1.0 })
    );
    assert_eq!(
        TriangleMesh::heightfield(&[0.0, 1.0], 2, (1.0, 1.0), both),
        Err(MeshError::NotWholeRows { heights: 2, columns: 2 })
    );
    // Five heights in rows of two: the fifth would be lost.
    assert_eq!(
        TriangleMesh::heightfield(&[0.0; 5], 2, (1.0, 1.0), both),
        Err(MeshError::NotWholeRows { heights: 5, columns: 2 })
    );
    assert_eq!(
        TriangleMesh::heightfield(&[0.0; 4], 2, (-1.0, 1.0), both),
        Err(MeshError::BadSpacing { x: -1.0, z: 1.0 })
    );
    assert!(matches!(
        TriangleMesh::heightfield(&[0.0; 4], 2, (1.0, f32::NAN), both),
        Err(MeshError::BadSpacing { .. })
    ));
    assert!(
        MeshError::Degenerate { triangle: 3 }.to_string().contains("triangle 3"),
        "the message names the triangle"
    );
}

#[test]
fn a_heightfield_faces_up_and_keeps_its_heights() {
    let mesh = wavy_floor(9, MeshSides::Front);
    assert_eq!(mesh.triangles().len(), 2 * 8 * 8);
    assert!(mesh.triangles().iter().all(|t| t.normal.y > 0.5));
    // The middle vertex is at the origin's x and z, at its height.
    let middle = 0.03 * (0.7f32 * 4.0).sin() * (0.5f32 * 4.0).cos();
    let (d, _) = mesh.surface_of::<f32>(Vec3::new(0.0, middle, 0.0).into());
    assert!(d.abs() < 1e-6, "{d}");
    assert!((height_at(&mesh, 0.0, 0.0).unwrap() - middle).abs() < 1e-6);
    assert_eq!(height_at(&mesh, 0.3, 0.0), None, "outside the grid");
}

/// The height of the mesh's surface straight above or below `(x, z)`: the plane of the triangle
/// whose footprint holds it.
fn height_at(mesh: &TriangleMesh, x: f32, z: f32) -> Option<f32> {
    let flat = |v: Vec3| glam::Vec2::new(v.x, v.z);
    let q = glam::Vec2::new(x, z);
    mesh.triangles().iter().find_map(|t| {
        let (a, b, c) = (flat(t.a), flat(t.b), flat(t.c));
        let area = (b - a).perp_dot(c - a);
        let (u, v) = ((q - a).perp_dot(c - a) / area, (b - a).perp_dot(q - a) / area);
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0).then_some(t.a.y + u * (t.b.y - t.a.y) + v * (t.c.y - t.a.y))
    })
}

/// The surface through every triangle, one by one: the nearest, the first of equally near ones.
fn surface_through_every_triangle(mesh: &TriangleMesh, p: Vec3) -> (f32, Vec3) {
    let mut nearest = (f32::INFINITY, Vec3::Y);
    for triangle in mesh.triangles() {
        let (distance, normal) = mesh.triangle_surface::<f32>(triangle, p.into());
        if distance < nearest.0 {
            nearest = (distance, normal.into());
        }
    }
    nearest
}

/// A surface as bits, to compare to the bit.
fn surface_bits((distance, normal): (f32, Vec3)) -> [u32; 4] {
    [distance, normal.x, normal.y, normal.z].map(f32::to_bits)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The nearest surface found through the cells or the tree is, to the bit, what going
    /// through every triangle gives: for points on, near, under and far from heightfields and
    /// plain meshes, one- and two-sided, with and without thickness, one point or a row.
    #[test]
    fn the_nearest_surface_is_what_every_triangle_gives(
        (columns, rows) in (2usize..12, 2usize..12),
        seed in 0u32..1000,
        thickness in prop_oneof![Just(0.0f32), 0.0f32..0.3],
        one_sided in any::<bool>(),
        general in any::<bool>(),
        points in prop::collection::vec((-1.0f32..1.5, -0.5f32..0.5, -1.0f32..1.5), 8),
        far in 1.0f32..3000.0,
    ) {
        let heights: Vec<f32> = (0..columns * rows)
            .map(|i| 0.1 * ((i as f32 * 1.3 + seed as f32).sin()))
            .collect();
        let sides = if one_sided { MeshSides::Front } else { MeshSides::Both { thickness } };
        let field = TriangleMesh::heightfield(&heights, columns, (0.1, 0.07), sides).unwrap();
        let mesh = if general { as_general_mesh(&field) } else { field };
        let points: Vec<Vec3> = points.iter().map(|&p| Vec3::from(p)).collect();
        for &p in points.iter().chain(&[points[0] * far, Vec3::new(0.05, -far, 0.02)]) {
            prop_assert_eq!(
                surface_bits(mesh.nearest_surface(p)),
                surface_bits(surface_through_every_triangle(&mesh, p)),
                "at {}", p
            );
        }
        type Row = crate::lanes::Lanes<8>;
        let column = |k: usize| Row::load(&points.iter().map(|p| p[k]).collect::<Vec<_>>(), 0);
        let (distances, normals) = mesh.surface_of(V3::new(column(0), column(1), column(2)));
        let (mut distance_lanes, mut normal_lanes) = ([0.0f32; 8], [[0.0f32; 8]; 3]);
        distances.store(&mut distance_lanes, 0);
        for (lanes, row) in normal_lanes.iter_mut().zip([normals.x, normals.y, normals.z]) {
            row.store(lanes, 0);
        }
        for (lane, &p) in points.iter().enumerate() {
            let normal = Vec3::new(normal_lanes[0][lane], normal_lanes[1][lane], normal_lanes[2][lane]);
            prop_assert_eq!(
                surface_bits((distance_lanes[lane], normal)),
                surface_bits(surface_through_every_triangle(&mesh, p)),
                "lane {} at {}", lane, p
            );
        }
    }
}

/// A point that is not finite gets what every triangle gives it: no surface near it.
#[test]
fn a_point_that_is_not_finite_is_near_no_surface() {
    let mesh = wavy_floor(5, MeshSides::Both { thickness: 0.01 });
    for p in [Vec3::new(f32::NAN, 0.0, 0.0), Vec3::new(0.0, f32::INFINITY, 0.0)] {
        assert_eq!(
            surface_bits(mesh.nearest_surface(p)),
            surface_bits(surface_through_every_triangle(&mesh, p))
        );
        assert_eq!(mesh.nearest_surface(p), (f32::INFINITY, Vec3::Y));
    }
}

/// A 2 mm-thick floor of many triangles, dropped on at 20 m/s with 2 substeps of a 60 Hz frame:
/// no point ends a step below its top or passes through.
#[test]
fn a_fast_point_never_passes_a_thin_mesh_floor() {
    let mesh = Arc::new(wavy_floor(21, MeshSides::Both { thickness: 0.002 }));
    let floor = ShapeCollider::at_rest(Shape::Mesh(mesh.clone()), Vec3::ZERO, Quat::IDENTITY, 0.3);
    let dt = 1.0 / 120.0;
    for i in 0..400 {
        let radius = 0.002 + 0.001 * (i % 5) as f32;
        let mut p = Vec3::new(-0.45 + 0.00225 * i as f32, 0.2, 0.3 - 0.0015 * i as f32);
        let mut v = Vec3::new(0.3 * ((i % 7) as f32 - 3.0), -20.0, 0.5 * ((i % 3) as f32 - 1.0));
        for _ in 0..30 {
            collide_point_with_shape(&mut p, &mut v, radius, 0.3, &floor, dt);
            p += v * dt;
            v.y -= 9.81 * dt;
            let (distance, _) = mesh.surface_of::<f32>(p.into());
            assert!(distance >= radius - 1e-4, "point {i} is {distance} m from the floor");
            if let Some(height) = height_at(&mesh, p.x, p.z) {
                assert!(p.y > height, "point {i} went through, to {p} under {height}");
            }
        }
    }
}

#[test]
fn a_one_sided_mesh_stops_points_in_front_and_lets_points_behind_pass() {
    let mesh = Arc::new(wavy_floor(5, MeshSides::Front));
    let floor = ShapeCollider::at_rest(Shape::Mesh(mesh), Vec3::ZERO, Quat::IDENTITY, 0.0);
    let dt = 0.01;
    let (mut p, mut v) = (Vec3::new(0.01, 0.1, 0.0), Vec3::new(0.0, -20.0, 0.0));
    assert!(collide_point_with_shape(&mut p, &mut v, 0.005, 0.0, &floor, dt));
    assert!((p + v * dt).y > 0.0);
    let (mut p, mut v) = (Vec3::new(0.01, -0.1, 0.0), Vec3::new(0.0, 20.0, 0.0));
    assert!(!collide_point_with_shape(&mut p, &mut v, 0.005, 0.0, &floor, dt));
    assert_eq!(v, Vec3::new(0.0, 20.0, 0.0));
}

/// Checks that a row of eight lanes through `collider` gives each point the bits it gets alone,
/// and returns each point alone: position, velocity and whether it touched.
fn row_matches_points_alone(
    collider: &ShapeCollider,
    points: &[(Vec3, Vec3, f32)],
    dt: f32,
) -> Result<Vec<(Vec3, Vec3, bool)>, TestCaseError> {
    type W = crate::lanes::Lanes<8>;
    let mut alone = Vec::new();
    for &(p, v, r) in points {
        let (mut p, mut v) = (p, v);
        let hit = collide_point_with_shape(&mut p, &mut v, r, 0.3, collider, dt);
        alone.push((p, v, hit));
    }
    let column = |f: &dyn Fn(&(Vec3, Vec3, f32)) -> f32| {
        let values: Vec<f32> = points.iter().map(f).collect();
        W::load(&values, 0)
    };
    let mut p = V3::new(column(&|q| q.0.x), column(&|q| q.0.y), column(&|q| q.0.z));
    let mut v = V3::new(column(&|q| q.1.x), column(&|q| q.1.y), column(&|q| q.1.z));
    let hit = collide_point_with_shape_of::<W>(&mut p, &mut v, column(&|q| q.2), 0.3, collider, dt);
    let mut out = [[0.0f32; 8]; 6];
    for (k, value) in [p.x, p.y, p.z, v.x, v.y, v.z].into_iter().enumerate() {
        value.store(&mut out[k], 0);
    }
    for (i, &(ap, av, ahit)) in alone.iter().enumerate() {
        let row_p = Vec3::new(out[0][i], out[1][i], out[2][i]);
        let row_v = Vec3::new(out[3][i], out[4][i], out[5][i]);
        prop_assert_eq!(
            row_p.to_array().map(f32::to_bits),
            ap.to_array().map(f32::to_bits),
            "position of {}",
            i
        );
        prop_assert_eq!(
            row_v.to_array().map(f32::to_bits),
            av.to_array().map(f32::to_bits),
            "velocity of {}",
            i
        );
        prop_assert_eq!(W::bits(hit) >> i & 1 == 1, ahit, "touch of {}", i);
    }
    Ok(alone)
}

/// Checks that each point (position, velocity, radius) ends where `alone` says when it goes
/// through every triangle of `mesh` one by one, as one-triangle meshes in the stored order,
/// pass after pass while two or more triangles move it (at most three). The mesh's reach is
/// asked once, before the first pass: the pieces reach everywhere.
fn points_alone_match_every_triangle(
    mesh: &TriangleMesh,
    collider: &ShapeCollider,
    points: &[(Vec3, Vec3, f32)],
    alone: &[(Vec3, Vec3, bool)],
    dt: f32,
) -> Result<(), TestCaseError> {
    let pieces: Vec<ShapeCollider> = mesh
        .triangles()
        .iter()
        .map(|t| {
            let single = TriangleMesh::new(&[t.a, t.b, t.c], &[[0, 1, 2]], mesh.sides()).unwrap();
            let everywhere = (Vec3::NEG_INFINITY, Vec3::INFINITY);
            ShapeCollider {
                shape: Shape::Mesh(Arc::new(single)),
                reach: everywhere,
                ..collider.clone()
            }
        })
        .collect();
    for (i, &(p0, v0, r)) in points.iter().enumerate() {
        let (mut p, mut v) = (p0, v0);
        let end = p + v * dt;
        let (lo, hi) = collider.reach;
        let near = (p.min(end) - Vec3::splat(r)).cmple(hi).all() && (p.max(end) + Vec3::splat(r)).cmpge(lo).all();
        for _pass in 0..if near { 3 } else { 0 } {
            let moves = pieces
                .iter()
                .filter(|piece| collide_point_with_shape(&mut p, &mut v, r, 0.3, piece, dt))
                .count();
            if moves < 2 {
                break;
            }
        }
        prop_assert_eq!(
            p.to_array().map(f32::to_bits),
            alone[i].0.to_array().map(f32::to_bits),
            "point {} through every triangle",
            i
        );
        prop_assert_eq!(v.to_array().map(f32::to_bits), alone[i].1.to_array().map(f32::to_bits));
    }
    Ok(())
}

/// Both checks: a row of eight lanes against each point alone, and each point alone against
/// every triangle one by one.
fn check_row_against_every_triangle(
    mesh: &TriangleMesh,
    collider: &ShapeCollider,
    points: &[(Vec3, Vec3, f32)],
    dt: f32,
) -> Result<(), TestCaseError> {
    let alone = row_matches_points_alone(collider, points, dt)?;
    points_alone_match_every_triangle(mesh, collider, points, &alone, dt)
}

/// Points so fast that their paths' box meets more triangles than a walk lists (a listing
/// that overflows, so that every pass walks the mesh again) end where going through every
/// triangle leaves them: eight in a row together (one walk for the row), and two in a row
/// whose other lanes are far from the mesh (fewer than three near: one point at a time, one
/// listing for both), on a heightfield (its cells) and on the same triangles found by a tree.
#[test]
fn a_walk_that_meets_more_triangles_than_it_lists_gives_the_same_bits() {
    let floor = wavy_floor(41, MeshSides::Both { thickness: 0.004 });
    for mesh in [as_general_mesh(&floor), floor] {
        walk_that_overflows_gives_the_same_bits(Arc::new(mesh));
    }
}

/// [`a_walk_that_meets_more_triangles_than_it_lists_gives_the_same_bits`] on `mesh`.
fn walk_that_overflows_gives_the_same_bits(mesh: Arc<TriangleMesh>) {
    let dt = 1.0 / 60.0;
    let collider = ShapeCollider::at_rest(Shape::Mesh(mesh.clone()), Vec3::ZERO, Quat::IDENTITY, 0.4);
    // From `height` up: down through the floor near the end of the path (0.3 m), or grazing
    // its crests all along (0.04 m).
    let fast = |k: f32, spacing: f32, height: f32| {
        (
            Vec3::new(
                -0.5 + spacing * k,
                height - 0.002 * k,
                -0.5 + 0.75 * spacing * (k % 3.0),
            ),
            Vec3::new(60.0 - 0.5 * k, -60.0 * height - 1.0 - 0.3 * k, 60.0 + 0.4 * k),
            0.005 + 0.001 * k,
        )
    };
    let far = |k: f32| (Vec3::new(0.1 * k, 5.0, 0.0), Vec3::new(0.0, -1.0, 0.0), 0.01);
    let together: Vec<_> = (0..8).map(|i| fast(i as f32, 0.004, 0.3)).collect();
    let grazing: Vec<_> = (0..8).map(|i| fast(i as f32, 0.004, 0.04)).collect();
    let two_near: Vec<_> = (0..8)
        .map(|i| if i < 2 { fast(i as f32, 0.2, 0.3) } else { far(i as f32) })
        .collect();
    for (points, near) in [(together, 8), (grazing, 8), (two_near, 2)] {
        for &(p, v, r) in &points[..near] {
            let end = p + v * dt;
            let met = mesh
                .meeting(p.min(end) - Vec3::splat(r), p.max(end) + Vec3::splat(r), 0)
                .count();
            assert!(met > super::contact::MOST_LISTED, "the path meets only {met} triangles");
            let (mut p, mut v) = (p, v);
            assert!(
                collide_point_with_shape(&mut p, &mut v, r, 0.3, &collider, dt),
                "the point misses the floor"
            );
        }
        check_row_against_every_triangle(&mesh, &collider, &points, dt).unwrap();
    }
}

/// A row spread over a heightfield (split into groups of close lanes, see
/// `contact::Lanes::groups`): lanes resting on the floor, sinking into it and sliding along it,
/// one fast across several cells, one 8 mm deep in it, which the first triangle it meets
/// pushes out, and, in one of the two rows, one whose path is not finite: every lane gets the
/// bits it gets alone, and those of going through every triangle.
#[test]
fn lanes_of_a_spread_row_over_a_heightfield_match_points_alone() {
    let floor = Arc::new(wavy_floor(17, MeshSides::Both { thickness: 0.004 }));
    let collider = ShapeCollider::at_rest(Shape::Mesh(floor.clone()), Vec3::ZERO, Quat::IDENTITY, 0.4);
    let dt = 1.0 / 240.0;
    let radius = 0.01;
    // A point `depth` into the floor's top at (x, z), moving at `v`.
    let into_floor = |x: f32, z: f32, depth: f32, v: Vec3| {
        let above = Vec3::new(x, 1.0, z);
        let (distance, _) = floor.surface_of::<f32>(above.into());
        (Vec3::new(x, 1.0 - distance + radius - depth, z), v, radius)
    };
    let mut row = vec![
        into_floor(-0.38, -0.38, 0.001, Vec3::new(0.0, -0.2, 0.0)),
        into_floor(-0.2, -0.3, 0.0005, Vec3::new(0.1, -0.5, 0.0)),
        into_floor(-0.1, 0.1, 0.008, Vec3::new(0.0, -0.1, 0.2)),
        into_floor(0.05, 0.05, 0.0, Vec3::new(20.0, -10.0, 20.0)),
        into_floor(0.1, 0.2, 0.002, Vec3::new(-0.3, 0.0, 0.0)),
        into_floor(0.2, -0.1, -0.002, Vec3::new(0.0, -1.0, 0.0)),
        into_floor(0.3, 0.25, 0.0, Vec3::ZERO),
        into_floor(0.38, 0.38, 0.003, Vec3::new(0.2, -0.3, 0.1)),
    ];
    check_row_against_every_triangle(&floor, &collider, &row, dt).unwrap();
    row[6].0.x = f32::NAN;
    check_row_against_every_triangle(&floor, &collider, &row, dt).unwrap();
}

/// A ball wedged in a steep groove cut finely (its walls 2:1, so that a push out of one wall
/// drives it into the other) goes through the mesh again in every pass, and its walk meets
/// more triangles than a listing holds, the far wall's past the listed ones: every pass walks
/// the mesh again and ends where going through every triangle leaves it (a later pass that
/// took its triangles from an overflowed listing would miss the far wall). One ball at a time
/// and eight in a row, on the heightfield (its cells) and on the same triangles found by a
/// tree.
#[test]
fn a_wedged_ball_whose_walk_overflows_the_listing_meets_both_walls_in_every_pass() {
    let columns = 81;
    let heights: Vec<f32> = (0..columns * columns)
        .map(|i| 2.0 * 0.005 * ((i / columns) as f32 - 40.0).abs())
        .collect();
    let groove = TriangleMesh::heightfield(&heights, columns, (0.005, 0.005), MeshSides::Front).unwrap();
    let dt = 1.0 / 240.0;
    // Centres 0.2 m up: 0.089 m from each wall, inside both by about a centimetre.
    let ball = |k: f32| {
        (
            Vec3::new(0.005 * k - 0.02, 0.2, 0.0003 * k),
            Vec3::new(0.1, -0.5, 0.05),
            0.1,
        )
    };
    let far = |k: f32| (Vec3::new(0.1 * k, 5.0, 0.0), Vec3::new(0.0, -1.0, 0.0), 0.01);
    let row: Vec<_> = (0..8).map(|k| ball(k as f32)).collect();
    let alone: Vec<_> = (0..8)
        .map(|k| if k < 2 { ball(4.0 * k as f32) } else { far(k as f32) })
        .collect();
    for mesh in [as_general_mesh(&groove), groove] {
        let mesh = Arc::new(mesh);
        let collider = ShapeCollider::at_rest(Shape::Mesh(mesh.clone()), Vec3::ZERO, Quat::IDENTITY, 0.4);
        for (p, v, r) in row.iter().chain(&alone[..2]).copied() {
            let end = p + v * dt;
            let met = mesh
                .meeting(p.min(end) - Vec3::splat(r), p.max(end) + Vec3::splat(r), 0)
                .count();
            assert!(met > super::contact::MOST_LISTED, "the path meets only {met} triangles");
        }
        for points in [&row, &alone] {
            check_row_against_every_triangle(&mesh, &collider, points, dt).unwrap();
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Rows of lanes through a moving, turning mesh give every point the bits it gets alone,
    /// and the same as going through every triangle without the tree or the cells (both are
    /// tried: the floor as a heightfield and as triangles in no known arrangement), for rows spread out
    /// (the walk's box is large), clustered, and in two clusters far apart with their lanes
    /// taken by turns (two groups, each of every other lane), slow and fast (so that lanes
    /// leave the walk's box and go on alone).
    #[test]
    fn rows_through_a_mesh_are_points_through_every_triangle(
        raw in prop::collection::vec(((-0.5f32..0.5, -0.05f32..0.15, -0.5f32..0.5), (-20.0f32..20.0, -20.0f32..20.0, -20.0f32..20.0), 0.002f32..0.02), 8),
        layout in 0..3u8,
        turning in prop::bool::ANY,
        sides in prop::bool::ANY,
        tree in prop::bool::ANY,
    ) {
        let dt = 1.0 / 240.0;
        let sides = if sides { MeshSides::Front } else { MeshSides::Both { thickness: 0.004 } };
        let floor = wavy_floor(17, sides);
        let mesh = Arc::new(if tree { as_general_mesh(&floor) } else { floor });
        let at_rest = ShapeCollider::at_rest(Shape::Mesh(mesh.clone()), Vec3::new(0.0, 0.01, 0.0), Quat::from_rotation_x(0.2), 0.4);
        let collider = if turning { at_rest.moving(Vec3::new(0.3, 0.5, 0.0), Vec3::new(0.0, 3.0, 1.0), dt) } else { at_rest };
        let anchors = [Vec3::from(raw[0].0), Vec3::from(raw[1].0)];
        let points: Vec<(Vec3, Vec3, f32)> = raw
            .iter()
            .enumerate()
            .map(|(k, &(p, v, r))| {
                let p = Vec3::from(p);
                let p = match layout {
                    0 => p,
                    1 => anchors[0] + 0.03 * p,
                    _ => anchors[k % 2] + 0.03 * p,
                };
                (p, Vec3::from(v), r)
            })
            .collect();
        check_row_against_every_triangle(&mesh, &collider, &points, dt)?;
    }
}

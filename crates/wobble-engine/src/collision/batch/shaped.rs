//! The packed architecture's contacts with the shaped colliders, a row of lanes at a time, to
//! the bit as [`collide_point_with_shapes`] gives them point by point. With a grid
//! ([`ShapeGrid`]), a row meets only the shapes whose reach its swept bounds overlap: the
//! formula leaves every other shape's lanes alone, so the results are the same; a lane that a
//! shape moves out of the row's bounds goes on alone through the shapes after it.

use glam::Vec3;

use super::near_piece::NearPiece;
use super::{Points, Row, Scratch, piece_swept_bounds, swept_bounds};
use crate::collision::broad_phase::ShapeGrid;
use crate::collision::reports::{ColliderKind, ContactRecorder};
#[cfg(doc)]
use crate::collision::shapes::collide_point_with_shapes;
use crate::collision::shapes::{
    ShapeCollider, collide_point_with_shape, collide_point_with_shape_of, collide_point_with_shapes_recorded,
    path_within,
};
use crate::lanes::{self, Real, V3, run_in_widest_lanes};

/// Collides every point of a packed body (or a piece of one) with every shaped collider in turn
/// and returns the contacts; `grid`, built over `shapes`, picks the shapes near each row. Points
/// with zero inverse mass (pinned) are left alone. Each contact is told to `recorder`.
pub fn collide_points_with_shapes<R: ContactRecorder>(
    positions: [&mut [f32]; 3],
    velocities: [&mut [f32]; 3],
    radii: &[f32],
    inverse_masses: &[f32],
    (friction, shapes, grid): (f32, &[ShapeCollider], Option<&ShapeGrid>),
    dt: f32,
    recorder: &mut R,
) -> u32 {
    if shapes.is_empty() {
        return 0;
    }
    run_in_widest_lanes(ShapeContacts {
        points: Points {
            positions,
            velocities,
            radii,
            inverse_masses,
            recorder,
        },
        friction,
        shapes,
        grid,
        dt,
    })
}

/// [`collide_points_with_shapes`] as a loop over rows of lanes.
struct ShapeContacts<'a, R> {
    points: Points<'a, R>,
    friction: f32,
    shapes: &'a [ShapeCollider],
    grid: Option<&'a ShapeGrid>,
    dt: f32,
}

crate::lane_kernel!(ShapeContacts<'_, R> where [R: ContactRecorder] => u32, |contacts| {
    collide_with_shapes_in_lanes::<W, R>(contacts)
});

/// What a point of a piece goes through: its body's friction, the scene's shapes, their grid,
/// the shapes near the piece, and the step.
#[derive(Clone, Copy)]
struct ShapedPiece<'a> {
    friction: f32,
    shapes: &'a [ShapeCollider],
    grid: &'a ShapeGrid,
    piece: &'a NearPiece,
    dt: f32,
}

/// Each row of lanes through its shapes (the pinned lanes keep their state), then the points
/// short of a row one at a time. With a grid, the grid is asked once for the shapes near the
/// piece, and each row picks its own from those.
#[inline(always)]
fn collide_with_shapes_in_lanes<W: Real, R: ContactRecorder>(contacts: ShapeContacts<'_, R>) -> u32 {
    let ShapeContacts {
        mut points,
        friction,
        shapes,
        grid,
        dt,
    } = contacts;
    let len = points.radii.len();
    let mut scratch = Scratch::take();
    let Scratch {
        listed,
        relisted,
        piece,
    } = &mut scratch;
    let [px, py, pz] = &points.positions;
    let [vx, vy, vz] = &points.velocities;
    let (bounds, all_finite) = piece_swept_bounds::<W>([px, py, pz], [vx, vy, vz], points.radii, dt);
    let mut scene = None;
    if let (Some(grid), Some((lo, hi))) = (grid, bounds) {
        piece.fill(grid, lo, hi, W::LANES);
        // No shape reaches any point of the piece: nothing to do.
        if all_finite && piece.colliders.is_empty() {
            return 0;
        }
        scene = Some(ShapedPiece {
            friction,
            shapes,
            grid,
            piece,
            dt,
        });
    }
    let mut touched = 0;
    let mut k = 0;
    while k + W::LANES <= len {
        let row = points.row::<W>(k);
        let movable = W::and_not(lanes::every_lane::<W>(), points.pinned::<W>(k));
        let mut near = None;
        if let Some(scene) = &scene
            && let Some((lo, hi)) = swept_bounds(row.position, row.velocity, row.radius, dt)
        {
            shapes_near::<W>(scene, lo, hi, listed);
            near = Some((lo, hi));
        }
        touched += match (&scene, near) {
            (_, Some(_)) if listed.is_empty() => 0,
            (Some(scene), Some(bounds)) => {
                row_through_listed(&mut points, k, row, movable, scene, listed, bounds, relisted)
            }
            _ => {
                let inverse_masses = points.inverse_masses_for_recorder::<W>(k);
                let (position, velocity, row_touched) =
                    row_through_every_shape((row, inverse_masses), movable, (friction, shapes, dt), points.recorder);
                points.store_row(k, position, velocity);
                row_touched
            }
        };
        k += W::LANES;
    }
    for i in k..len {
        if points.inverse_masses[i] != 0.0 {
            let radius = points.radii[i];
            touched += points.with_point(i, |p, v, recorder| match &scene {
                Some(scene) => point_through_shapes_near(scene, (p, v, radius), 0, relisted, recorder),
                None => collide_point_with_shapes_recorded(p, v, radius, friction, (shapes, 0), dt, recorder),
            });
        }
    }
    touched
}

/// Writes into `out`, ascending, the shapes that may touch a point whose swept box lies within
/// `lo..=hi`: from the piece's when the piece holds those bounds, else from the grid.
#[inline(always)]
fn shapes_near<W: Real>(scene: &ShapedPiece, lo: Vec3, hi: Vec3, out: &mut Vec<u32>) {
    if scene.piece.holds(lo, hi) {
        scene.piece.colliders_near::<W>(lo, hi, out);
    } else {
        scene.grid.candidates(lo, hi, out);
    }
}

/// A row through every shape in scene order, each contact told to `recorder` (with the row's
/// `inverse_masses`); returns its state and contacts.
#[inline(always)]
fn row_through_every_shape<W: Real, R: ContactRecorder>(
    (row, inverse_masses): (Row<W>, W),
    movable: W::Mask,
    (friction, shapes, dt): (f32, &[ShapeCollider], f32),
    recorder: &mut R,
) -> (V3<W>, V3<W>, u32) {
    let (mut position, mut velocity) = (row.position, row.velocity);
    let mut touched = 0;
    for (s, shape) in shapes.iter().enumerate() {
        let (mut p, mut v) = (position, velocity);
        let hit = W::and(
            collide_point_with_shape_of(&mut p, &mut v, row.radius, friction, shape, dt),
            movable,
        );
        let before = velocity;
        position = V3::select(movable, p, position);
        velocity = V3::select(movable, v, velocity);
        touched += W::bits(hit).count_ones();
        recorder.lanes::<W>(ColliderKind::Shape, s, hit, (before, velocity), inverse_masses);
    }
    (position, velocity, touched)
}

/// A row through the shapes `listed` for its swept `bounds`, in scene order; a lane whose swept
/// box a shape moves out of `bounds` stops there and goes on alone through the shapes after it
/// that are near its new path. Returns the contacts.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn row_through_listed<W: Real, R: ContactRecorder>(
    points: &mut Points<R>,
    k: usize,
    row: Row<W>,
    movable: W::Mask,
    scene: &ShapedPiece,
    listed: &[u32],
    bounds: (Vec3, Vec3),
    relisted: &mut Vec<u32>,
) -> u32 {
    let ShapedPiece {
        friction, shapes, dt, ..
    } = *scene;
    let (mut position, mut velocity) = (row.position, row.velocity);
    let mut active = movable;
    let mut resume_at = [0usize; 32];
    let (mut escaped, mut touched) = (0u32, 0);
    let inverse_masses = points.inverse_masses_for_recorder::<W>(k);
    for &s in listed {
        let (mut p, mut v) = (position, velocity);
        let hit = W::and(
            collide_point_with_shape_of(&mut p, &mut v, row.radius, friction, &shapes[s as usize], dt),
            active,
        );
        if W::bits(hit) == 0 {
            continue;
        }
        let before = velocity;
        position = V3::select(active, p, position);
        velocity = V3::select(active, v, velocity);
        touched += W::bits(hit).count_ones();
        points
            .recorder
            .lanes::<W>(ColliderKind::Shape, s as usize, hit, (before, velocity), inverse_masses);
        let left = W::and_not(hit, swept_box_within(position, velocity, row.radius, bounds, dt));
        let mut left_bits = W::bits(left);
        escaped |= left_bits;
        while left_bits != 0 {
            resume_at[left_bits.trailing_zeros() as usize] = s as usize + 1;
            left_bits &= left_bits - 1;
        }
        active = W::and_not(active, left);
    }
    points.store_row(k, position, velocity);
    while escaped != 0 {
        let lane = escaped.trailing_zeros() as usize;
        escaped &= escaped - 1;
        let (i, after) = (k + lane, resume_at[lane]);
        let radius = points.radii[i];
        touched += points.with_point(i, |p, v, recorder| {
            point_through_shapes_near(scene, (p, v, radius), after, relisted, recorder)
        });
    }
    touched
}

/// One point through the shapes from index `after` on that are near its path, asking again
/// whenever a shape moves it out of the bounds they were found for (through every later shape
/// when its path has no finite bounds). Returns the contacts.
fn point_through_shapes_near<R: ContactRecorder>(
    scene: &ShapedPiece,
    (position, velocity, radius): (&mut Vec3, &mut Vec3, f32),
    mut after: usize,
    relisted: &mut Vec<u32>,
    recorder: &mut R,
) -> u32 {
    let ShapedPiece {
        friction, shapes, dt, ..
    } = *scene;
    let mut touched = 0;
    'listing: loop {
        let Some((lo, hi)) = swept_bounds::<f32>((*position).into(), (*velocity).into(), radius, dt) else {
            let rest = (&shapes[after..], after);
            return touched
                + collide_point_with_shapes_recorded(position, velocity, radius, friction, rest, dt, recorder);
        };
        shapes_near::<f32>(scene, lo, hi, relisted);
        for &s in relisted.iter().filter(|&&s| s as usize >= after) {
            let before = *velocity;
            if collide_point_with_shape(position, velocity, radius, friction, &shapes[s as usize], dt) {
                touched += 1;
                if R::RECORDS {
                    recorder.contact(ColliderKind::Shape, s as usize, *velocity - before);
                }
                let (p, v) = ((*position).into(), (*velocity).into());
                if !swept_box_within::<f32>(p, v, radius, (lo, hi), dt) {
                    after = s as usize + 1;
                    continue 'listing;
                }
            }
        }
        return touched;
    }
}

/// The lanes whose point swept along `velocity · dt` stays within `bounds`, so that every shape
/// left out for those bounds leaves it alone (its reach misses the point's swept box).
#[inline(always)]
fn swept_box_within<W: Real>(position: V3<W>, velocity: V3<W>, radius: W, bounds: (Vec3, Vec3), dt: f32) -> W::Mask {
    path_within(position, position + velocity.scale(W::splat(dt)), radius, bounds)
}

#[cfg(test)]
mod tests {
    use glam::Quat;
    use proptest::prelude::*;

    use super::*;
    use crate::collision::batch::tests::report_of;
    use crate::collision::{LocalTally, Shape, collide_point_with_shapes};

    /// `count` mixed shapes over a 3 m square: boxes turned any way, spheres, capsules; every
    /// fifth one moving or turning; a ground plane first.
    fn field(count: usize, seed: u32) -> Vec<ShapeCollider> {
        let dt = 1.0 / 600.0;
        let unit = |i: u32| (i.wrapping_mul(2_654_435_761).wrapping_add(seed) >> 8) as f32 / (1u32 << 24) as f32;
        let mut shapes = vec![ShapeCollider::at_rest(Shape::Plane, Vec3::ZERO, Quat::IDENTITY, 0.5)];
        for i in 0..count as u32 {
            let centre = Vec3::new(
                3.0 * unit(3 * i) - 1.5,
                0.4 * unit(3 * i + 1),
                3.0 * unit(3 * i + 2) - 1.5,
            );
            let shape = match i % 3 {
                0 => Shape::Cuboid {
                    half_extents: Vec3::new(0.1, 0.05, 0.08),
                },
                1 => Shape::Sphere { radius: 0.08 },
                _ => Shape::Capsule {
                    half_length: 0.1,
                    radius: 0.04,
                },
            };
            let rotation = Quat::from_axis_angle(Vec3::new(unit(i), 1.0, unit(i + 7)).normalize(), 6.0 * unit(i + 3));
            let at_rest = ShapeCollider::at_rest(shape, centre, rotation, 0.3 + 0.5 * unit(i + 11));
            shapes.push(if i % 5 == 0 {
                at_rest.moving(Vec3::new(0.5, 0.0, -0.3), Vec3::new(0.0, 8.0, 2.0), dt)
            } else {
                at_rest
            });
        }
        shapes
    }

    /// A generated point: position, velocity, radius, and a kind (0: pinned; 9 and up: fast).
    type RawPoint = ((f32, f32, f32), (f32, f32, f32), f32, u8);

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Rows through the shapes the grid lists give the bits and the contacts of every point
        /// through every shape one at a time: slow and fast points (up to 30 m/s, so that
        /// contacts throw some out of their row's bounds), pinned ones, among a field of shapes.
        #[test]
        fn rows_through_the_grid_are_every_point_through_every_shape(
            raw in prop::collection::vec(((-1.6f32..1.6, -0.05f32..0.5, -1.6f32..1.6), (-30.0f32..30.0, -30.0f32..30.0, -30.0f32..30.0), 0.005f32..0.03, 0u8..12), 1..200),
            seed in 0u32..1000,
            shapes in 16usize..80,
        ) {
            let dt = 1.0 / 600.0;
            let shapes = field(shapes, seed);
            let mut grid = ShapeGrid::default();
            grid.update(&shapes);
            prop_assert!(grid.gridded_colliders() > 0);
            let column = |f: &dyn Fn(&RawPoint) -> f32| raw.iter().map(f).collect::<Vec<f32>>();
            // Points in clusters of 8 (a few centimetres across), as a body's rows are.
            let anchor = |i: usize, axis: fn(&(f32, f32, f32)) -> f32| axis(&raw[i / 8 * 8].0) + 0.02 * axis(&raw[i].0);
            let positions = |axis: fn(&(f32, f32, f32)) -> f32| (0..raw.len()).map(|i| anchor(i, axis)).collect::<Vec<f32>>();
            let (mut px, mut py, mut pz) = (positions(|p| p.0), positions(|p| p.1), positions(|p| p.2));
            // Most points slow (in reach of a few shapes), some fast.
            let slow = |v: f32, kind: u8| if kind < 9 { v * 0.05 } else { v };
            let (mut vx, mut vy, mut vz) = (column(&|r| slow(r.1.0, r.3)), column(&|r| slow(r.1.1, r.3)), column(&|r| slow(r.1.2, r.3)));
            let radii = column(&|r| r.2);
            let inverse = column(&|r| if r.3 == 0 { 0.0 } else { 1.0 });
            let mut expected = Vec::new();
            let (mut expected_touched, mut expected_recorder) = (0, LocalTally::default());
            for i in 0..raw.len() {
                let (mut p, mut v) = (Vec3::new(px[i], py[i], pz[i]), Vec3::new(vx[i], vy[i], vz[i]));
                if inverse[i] != 0.0 {
                    expected_recorder.point(inverse[i]);
                    let every = (&shapes[..], 0);
                    expected_touched += collide_point_with_shapes_recorded(&mut p, &mut v, radii[i], 0.4, every, dt, &mut expected_recorder);
                }
                expected.push([p, v].map(|w| w.to_array().map(f32::to_bits)));
            }
            let mut recorder = LocalTally::default();
            let touched = collide_points_with_shapes(
                [&mut px, &mut py, &mut pz],
                [&mut vx, &mut vy, &mut vz],
                &radii,
                &inverse,
                (0.4, &shapes, Some(&grid)),
                dt,
                &mut recorder,
            );
            let got: Vec<_> = (0..raw.len())
                .map(|i| [Vec3::new(px[i], py[i], pz[i]), Vec3::new(vx[i], vy[i], vz[i])].map(|w| w.to_array().map(f32::to_bits)))
                .collect();
            prop_assert_eq!(touched, expected_touched);
            prop_assert_eq!(got, expected);
            // Each shape's contacts, recorded lane by lane, are those of one point at a time.
            let count = (0, shapes.len());
            prop_assert_eq!(report_of(&mut recorder, count, dt), report_of(&mut expected_recorder, count, dt));
        }
    }

    #[test]
    fn a_lane_thrown_out_of_its_row_by_one_shape_meets_the_next_one_on_its_own() {
        // A row of points falling at 30 m/s onto a plate tilted 45°, which throws them sideways
        // into a block beside it that the row's own bounds do not reach, so the grid would
        // not list it for the row.
        type W = crate::lanes::Lanes<8>;
        let dt = 1.0 / 600.0;
        let plate = ShapeCollider::at_rest(
            Shape::Cuboid {
                half_extents: Vec3::new(0.05, 0.005, 0.05),
            },
            Vec3::new(0.0, 0.05, 0.0),
            Quat::from_rotation_z(-std::f32::consts::FRAC_PI_4),
            0.0,
        );
        let block = ShapeCollider::at_rest(
            Shape::Cuboid {
                half_extents: Vec3::new(0.04, 0.1, 0.1),
            },
            Vec3::new(0.06, 0.05, 0.0),
            Quat::IDENTITY,
            0.5,
        );
        let shapes = [plate, block.clone()];
        let n = W::LANES;
        let mut px: Vec<f32> = (0..n).map(|i| -0.004 + 0.001 * i as f32).collect();
        let (mut py, mut pz) = (vec![0.075; n], vec![0.0; n]);
        let (mut vx, mut vy, mut vz) = (vec![0.0; n], vec![-30.0; n], vec![0.0; n]);
        let (radii, inverse) = (vec![0.004; n], vec![1.0; n]);
        let mut expected = Vec::new();
        let mut expected_touched = 0;
        for i in 0..n {
            let (mut p, mut v) = (Vec3::new(px[i], py[i], pz[i]), Vec3::new(vx[i], vy[i], vz[i]));
            expected_touched += collide_point_with_shapes(&mut p, &mut v, radii[i], 0.4, &shapes, dt);
            expected.push((p, v));
        }
        assert!(
            expected_touched > n as u32,
            "the block is met too: {expected_touched} contacts"
        );
        let mut points = Points {
            positions: [&mut px, &mut py, &mut pz],
            velocities: [&mut vx, &mut vy, &mut vz],
            radii: &radii,
            inverse_masses: &inverse,
            recorder: &mut (),
        };
        let row = points.row::<W>(0);
        let bounds = swept_bounds(row.position, row.velocity, row.radius, dt).unwrap();
        assert!(
            bounds.1.x < block.reach.0.x,
            "the row's bounds {bounds:?} miss the block"
        );
        let movable = lanes::every_lane::<W>();
        // The piece is the row: it keeps only the plate of the grid's candidates.
        let mut grid = ShapeGrid::default();
        grid.update(&shapes);
        let mut piece = NearPiece::default();
        piece.fill(&grid, bounds.0, bounds.1, W::LANES);
        assert_eq!(piece.colliders, [0]);
        let scene = ShapedPiece {
            friction: 0.4,
            shapes: &shapes,
            grid: &grid,
            piece: &piece,
            dt,
        };
        let touched = row_through_listed(&mut points, 0, row, movable, &scene, &[0], bounds, &mut Vec::new());
        assert_eq!(touched, expected_touched);
        for (i, (p, v)) in expected.iter().enumerate() {
            assert_eq!(Vec3::new(px[i], py[i], pz[i]), *p, "point {i}");
            assert_eq!(Vec3::new(vx[i], vy[i], vz[i]), *v, "point {i}");
        }
    }
}

//! The soft-soft phases against brute-force references, and the responses' bookkeeping.

use glam::Vec3;
use proptest::prelude::*;

use super::*;
use crate::collision::CollisionLayers;
use crate::collision::response::PointContact;
use crate::parallel::{OneThread, TwoThreads, Workers};

/// The snapshot and contacts of `points` (ascending ids), collected as the ECS gathers them.
fn rebuilt(points: &[(u32, ContactPoint)], workers: &dyn Workers) -> SoftContacts {
    rebuilt_with(points, BodyPairFilter::default(), workers)
}

/// [`rebuilt`], only the bodies `filter` allows touching.
fn rebuilt_with(points: &[(u32, ContactPoint)], filter: BodyPairFilter, workers: &dyn Workers) -> SoftContacts {
    let mut collected = CollectedBodies::default();
    collected.collect(points.iter().copied());
    let mut contacts = SoftContacts::with_filter(filter);
    contacts.rebuild(&collected.bodies(), workers);
    contacts
}

/// Point `i`'s list of contacts as the snapshot keeps it: (other point's index, contact).
fn list_of(contacts: &SoftContacts, i: usize) -> Vec<(u32, PointContact)> {
    let starts = &contacts.contacts.starts;
    contacts.contacts.lists[starts[i] as usize..starts[i + 1] as usize].to_vec()
}

/// A list with the other points named by id.
fn ids_of(contacts: &SoftContacts, list: Vec<(u32, PointContact)>) -> Vec<(u32, PointContact)> {
    list.into_iter().map(|(j, c)| (contacts.ids()[j as usize], c)).collect()
}

/// Every point's contacts found by testing every pair: (id, its list by ascending other id),
/// for the points with at least one.
fn contacts_brute_force(points: &[(u32, ContactPoint)]) -> Vec<(u32, Vec<(u32, PointContact)>)> {
    points
        .iter()
        .map(|&(id, p)| {
            let list: Vec<_> = points
                .iter()
                .filter(|(_, q)| q.body != p.body)
                .filter_map(|&(other, q)| {
                    point_contact(p.position, p.radius, q.position, q.radius, id < other).map(|c| (other, c))
                })
                .collect();
            (id, list)
        })
        .filter(|(_, list)| !list.is_empty())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn broad_phase_finds_exactly_the_all_pairs_contacts(
        raw in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0.01f32..0.15, 0u32..4), 0..250),
        shift in 0.0f32..3.0,
        layers in prop::collection::vec((1u32..4, 0u32..4), 4),
        filtered in any::<bool>(),
    ) {
        let points: Vec<(u32, ContactPoint)> = raw.iter().enumerate().map(|(i, &(x, y, z, radius, body))| (i as u32, ContactPoint {
            // Body 3 is moved aside, sometimes out of reach of the others.
            position: Vec3::new(x + if body == 3 { shift } else { 0.0 }, y, z),
            velocity: Vec3::ZERO,
            radius,
            inverse_mass: 1.0,
            friction: 0.5,
            body,
        })).collect();
        // Each body in some of two layers, colliding with some of them (or every pair meets).
        let filter = if filtered {
            let layers: Vec<CollisionLayers> = layers.iter().map(|&(m, f)| CollisionLayers::new(m, f)).collect();
            BodyPairFilter::from_layers(&layers)
        } else {
            BodyPairFilter::default()
        };
        let contacts = rebuilt_with(&points, filter.clone(), if shift < 1.5 { &OneThread } else { &TwoThreads });
        prop_assert_eq!(contacts.pairs(), SoftContacts::pairs_brute_force(&points, &filter));
        // The contacts the responses use (each pair found once, from one side) are every
        // point's own, in ascending order of the other point, on one thread or two.
        for i in 0..contacts.len() {
            let mut own = Vec::new();
            contacts.for_each_contact(i, |j, contact| own.push((j as u32, contact)));
            own.sort_unstable_by_key(|&(j, _)| j);
            prop_assert_eq!(list_of(&contacts, i), own);
            prop_assert_eq!(contacts.contacts.counts[i] as usize, list_of(&contacts, i).len());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// A point is near exactly when one of the 27 cells around its own holds a point of
    /// another body (brute force over every pair of points), and every point with a contact
    /// is near. Body indices from 65,534 on cross the 16 bits the cells start with, some
    /// after cells have been marked.
    #[test]
    fn shared_cells_mark_exactly_the_points_with_another_body_around(
        raw in prop::collection::vec((0.0f32..0.5, 0.0f32..0.3, 0.0f32..0.4, 0u32..4), 1..300),
        reach in 0.02f32..0.2,
        first_body in prop::sample::select(vec![0u32, 65_534]),
    ) {
        let positions: Vec<(u32, Vec3)> = raw.iter().map(|&(x, y, z, body)| (first_body + body, Vec3::new(x, y, z))).collect();
        let (lo, hi) = positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), (_, p)| (lo.min(*p), hi.max(*p)));
        let mut cells = SharedCells::default();
        cells.reset(lo, hi, reach, positions.len());
        let added: Vec<u32> = positions.iter().map(|&(body, p)| cells.add(body, p)).collect();
        cells.finish(if reach < 0.1 { &OneThread } else { &TwoThreads });
        for (&(body, p), &cell) in positions.iter().zip(&added) {
            let c = cells.cell_of(p);
            let around = positions.iter().any(|&(other, q)| {
                let d = cells.cell_of(q);
                other != body && (0..3).all(|a| c[a].abs_diff(d[a]) <= 1)
            });
            prop_assert_eq!(cells.is_near_in(body, cell), around, "point {} of body {}", p, body);
            let touches = positions.iter().any(|&(other, q)| other != body && ((q - p).abs().max_element() < reach));
            prop_assert!(!touches || cells.is_near_in(body, cell));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The cells found in lanes are the cells `add` marks, for points inside the grid, outside
    /// it on any side, on cell boundaries and NaN.
    #[test]
    fn cells_in_lanes_are_the_cells_points_are_added_to(
        raw in prop::collection::vec((-0.5f32..1.5, -0.5f32..1.5, -0.5f32..1.5, 0u32..8), 0..200),
        reach in 0.01f32..0.3,
    ) {
        let mut points: Vec<Vec3> = raw.iter().map(|&(x, y, z, kind)| match kind {
            // Exactly on a cell boundary, where the floor matters.
            0 => Vec3::new((x * 10.0).round() * reach * 1.01, y, z),
            1 => Vec3::new(x, f32::NAN, z),
            _ => Vec3::new(x, y, z),
        }).collect();
        points.push(Vec3::new(f32::INFINITY, f32::NEG_INFINITY, 1e30));
        let mut cells = SharedCells::default();
        cells.reset(Vec3::ZERO, Vec3::ONE, reach, points.len());
        let columns: [Vec<f32>; 3] = std::array::from_fn(|a| points.iter().map(|p| p[a]).collect());
        let indices: Vec<u32> = (0..points.len() as u32).rev().collect();
        let mut in_lanes = Vec::new();
        cells.cells_of([&columns[0], &columns[1], &columns[2]], &indices, &mut in_lanes);
        let added: Vec<u32> = indices.iter().map(|&i| cells.add(0, points[i as usize])).collect();
        prop_assert_eq!(in_lanes, added);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The snapshot of the points the filters keep, binned in the filters' cells, has every
    /// contact of every point: the same pairs as testing every pair, and each point's list, as
    /// seen by that point.
    #[test]
    fn snapshot_in_shared_cells_has_every_contact(
        raw in prop::collection::vec((0.0f32..0.6, 0.0f32..0.4, 0.0f32..0.5, any::<bool>()), 3..250),
        radius in 0.01f32..0.08,
    ) {
        let reach = 2.0 * radius;
        // Some points exactly on the cells' boundaries, where binning twice could disagree.
        let on_boundary = |v: f32| (v / (reach * 1.01)).round() * reach * 1.01;
        // Three bodies, ids body after body.
        let mut all: Vec<(u32, ContactPoint)> = Vec::new();
        for body in 0..3u32 {
            for &(x, y, z, snap) in raw.iter().skip(body as usize).step_by(3) {
                let position = if snap { Vec3::new(on_boundary(x), y, on_boundary(z)) } else { Vec3::new(x, y, z) };
                let point = ContactPoint { position, velocity: Vec3::ZERO, radius, inverse_mass: 1.0, friction: 0.5, body };
                all.push((all.len() as u32, point));
            }
        }
        let in_cells = rebuilt(&all, &TwoThreads);
        prop_assert_eq!(in_cells.pairs(), SoftContacts::pairs_brute_force(&all, &BodyPairFilter::default()));
        let every = contacts_brute_force(&all);
        for &(id, _) in &all {
            // A point the filters left out touches nothing.
            let found = in_cells.index_of_id(id).map_or(Vec::new(), |k| ids_of(&in_cells, list_of(&in_cells, k)));
            let expected = every.iter().find(|(other, _)| *other == id).map_or(Vec::new(), |(_, list)| list.clone());
            prop_assert_eq!(found, expected, "point {}", id);
        }
    }
}

proptest! {
    #[test]
    fn responses_in_lanes_are_the_responses_one_at_a_time(
        raw in prop::collection::vec(
            (0.0f32..0.5, 0.0f32..0.3, 0.0f32..0.4, -2.0f32..2.0, -2.0f32..2.0, 0u8..4, 0.0f32..1.0),
            2..200,
        ),
        radius in 0.02f32..0.08,
        cut in 0.0f64..1.0,
    ) {
        // Three bodies; velocities in x and y; some points pinned, frictions of every kind.
        let points: Vec<(u32, ContactPoint)> = raw
            .iter()
            .enumerate()
            .map(|(k, &(x, y, z, vx, vy, mass, friction))| {
                let inverse_mass = if mass == 0 { 0.0 } else { 1.0 / mass as f32 };
                let point = ContactPoint {
                    position: Vec3::new(x, y, z),
                    velocity: Vec3::new(vx, vy, 0.0),
                    radius,
                    inverse_mass,
                    friction,
                    body: k as u32 % 3,
                };
                (k as u32, point)
            })
            .collect();
        let contacts = rebuilt(&points, &TwoThreads);
        let bits = |r: SoftContactResponse| {
            let [a, b] = [r.velocity_change, r.position_change];
            ([a.x, a.y, a.z, b.x, b.y, b.z].map(f32::to_bits), r.contacts)
        };
        // The whole snapshot, and two ranges cut at a point that may have contacts.
        let len = contacts.len();
        let middle = (cut * len as f64) as usize;
        for range in [0..len, 0..middle, middle..len] {
            let mut seen = Vec::new();
            contacts.for_each_response(range.clone(), |i, response| seen.push((i, bits(response))));
            let expected: Vec<_> = range
                .map(|i| (i, contacts.response(i)))
                .filter(|(_, response)| response.contacts > 0)
                .map(|(i, response)| (i, bits(response)))
                .collect();
            prop_assert_eq!(seen, expected);
        }
    }
}

#[test]
fn responses_conserve_momentum() {
    let pts: Vec<ContactPoint> = (0..60)
        .map(|i| ContactPoint {
            position: Vec3::new(
                (i % 10) as f32 * 0.05,
                (i / 10 % 2) as f32 * 0.05,
                (i / 20) as f32 * 0.04,
            ),
            velocity: Vec3::new(if i / 20 == 0 { 1.0 } else { -0.5 }, 0.1 * i as f32, 0.0),
            radius: 0.03,
            inverse_mass: 1.0 / (1.0 + (i % 3) as f32),
            friction: 0.4,
            body: (i / 20) as u32,
        })
        .collect();
    let points: Vec<(u32, ContactPoint)> = pts.iter().copied().enumerate().map(|(i, p)| (i as u32, p)).collect();
    let contacts = rebuilt(&points, &OneThread);
    let mut total = Vec3::ZERO;
    let mut touched = 0;
    for (id, p) in pts.iter().enumerate() {
        let Some(i) = contacts.index_of_id(id as u32) else {
            continue;
        };
        let r = contacts.response(i);
        total += r.velocity_change / p.inverse_mass;
        touched += r.contacts;
    }
    assert!(touched > 0);
    assert!(total.length() < 1e-5, "{total}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// The near points are those `near_another_body` selects, and the radius returned is
    /// the largest of theirs.
    #[test]
    fn points_near_are_the_points_near_another_body(
        raw in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0.0f32..0.2), 0..80),
        others in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0.0f32..0.5), 0..4),
    ) {
        let columns: [Vec<f32>; 3] = std::array::from_fn(|a| raw.iter().map(|p| [p.0, p.1, p.2][a]).collect());
        let radii: Vec<f32> = raw.iter().map(|p| p.3).collect();
        let others: Vec<(Vec3, Vec3)> = others
            .iter()
            .map(|&(x, y, z, half)| (Vec3::new(x, y, z) - half, Vec3::new(x, y, z) + half))
            .collect();
        // Body 0's points against bodies 1.. with those bounds.
        let bounds: Vec<Option<(Vec3, Vec3)>> = std::iter::once(None).chain(others.iter().copied().map(Some)).collect();
        let mut near = Vec::new();
        let largest = points_near([&columns[0], &columns[1], &columns[2]], &radii, &others, &mut near);
        let expected: Vec<u32> = (0..raw.len() as u32)
            .filter(|&i| {
                let p = Vec3::new(columns[0][i as usize], columns[1][i as usize], columns[2][i as usize]);
                near_another_body(&bounds, 0, p, radii[i as usize])
            })
            .collect();
        prop_assert_eq!(&near, &expected);
        prop_assert_eq!(largest, expected.iter().map(|&i| radii[i as usize]).fold(0.0, f32::max));
        // With their cells: the same points, each with the cell `cells_of` gives it, in a
        // grid of cells finer than the points' spread and in one coarse enough to leave a
        // few cells.
        for reach in [0.01, 0.7] {
            let mut cells = SharedCells::default();
            cells.reset(Vec3::splat(-1.2), Vec3::splat(1.2), reach, raw.len().max(1));
            let (mut near_too, mut in_cell) = (vec![7], vec![7]);
            let largest_too = points_near_in_cells(
                [&columns[0], &columns[1], &columns[2]],
                &radii,
                &others,
                &cells,
                &mut near_too,
                &mut in_cell,
            );
            let mut expected_cells = vec![7];
            cells.cells_of([&columns[0], &columns[1], &columns[2]], &expected, &mut expected_cells);
            prop_assert_eq!(&near_too[1..], &expected[..]);
            prop_assert_eq!(&in_cell, &expected_cells);
            prop_assert_eq!(largest_too, largest);
        }
    }

    /// A body's bounds and largest radius are the union of its point boxes and the largest
    /// of its radii.
    #[test]
    fn body_bounds_are_the_union_of_the_point_boxes(
        raw in prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, 0.0f32..0.2), 0..80),
    ) {
        let columns: [Vec<f32>; 3] = std::array::from_fn(|a| raw.iter().map(|p| [p.0, p.1, p.2][a]).collect());
        let radii: Vec<f32> = raw.iter().map(|p| p.3).collect();
        let expected = raw.iter().fold(None, |found: Option<((Vec3, Vec3), f32)>, &(x, y, z, r)| {
            let (lo, hi) = point_box(Vec3::new(x, y, z), r);
            Some(found.map_or(((lo, hi), r), |((flo, fhi), largest)| ((flo.min(lo), fhi.max(hi)), largest.max(r))))
        });
        let found = body_bounds_and_largest_radius([&columns[0], &columns[1], &columns[2]], &radii);
        prop_assert_eq!(found, expected);
        prop_assert_eq!(body_bounds([&columns[0], &columns[1], &columns[2]], &radii), expected.map(|(bounds, _)| bounds));
    }
}

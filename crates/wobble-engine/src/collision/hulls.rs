//! Convex hull colliders: the smallest convex shape that holds a set of points (from a list or
//! an OBJ file's vertices), met by the one shape formula through its signed distance.
//!
//! The hull is built once by the `chull` crate's quickhull and kept two ways: the planes of its
//! faces, whose largest signed distance is the exact distance from a point inside (or on) it,
//! and its surface triangles, the nearest of which gives the exact distance from a point
//! outside (the nearest point of a convex body to a point outside it lies on its surface).

use chull::ConvexHullWrapper;
use glam::Vec3;
use thiserror::Error;

use super::meshes::Triangle;
use crate::lanes::{Real, V3};

/// What is wrong with the points a convex hull is built from.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum HullError {
    /// Fewer than four points: no hull with volume.
    #[error("a convex hull needs at least 4 points that are not all in one plane, got {count}")]
    TooFewPoints {
        /// How many were given.
        count: usize,
    },
    /// A point is not finite.
    #[error("point {point} is not a finite point")]
    NotFinite {
        /// Its index.
        point: usize,
    },
    /// The points lie in one plane, on a line or at one place: their hull has no volume.
    #[error(
        "the points lie in one plane (or on a line, or at one place): their hull is flat; give points that span a volume"
    )]
    Flat,
}

/// A face's plane: the points `p` with `normal · p = offset`, the hull on the side away from
/// `normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FacePlane {
    normal: Vec3,
    offset: f32,
}

/// A convex hull collider's shape in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexHull {
    /// The hull's corners.
    vertices: Vec<Vec3>,
    /// Its surface, counter-clockwise seen from outside, as indices into `vertices`.
    indices: Vec<[u32; 3]>,
    /// The same triangles, ready for the closest-point formula.
    triangles: Vec<Triangle>,
    /// The planes of its faces, coplanar triangles merged.
    planes: Vec<FacePlane>,
    /// The box that holds it.
    bounds: (Vec3, Vec3),
}

impl ConvexHull {
    /// The convex hull of `points` (in the collider's frame); points inside it are dropped.
    pub fn new(points: &[Vec3]) -> Result<Self, HullError> {
        if let Some(point) = points.iter().position(|p| !p.is_finite()) {
            return Err(HullError::NotFinite { point });
        }
        if points.len() < 4 {
            return Err(HullError::TooFewPoints { count: points.len() });
        }
        let given: Vec<Vec<f64>> = points.iter().map(|p| p.as_dvec3().to_array().to_vec()).collect();
        let hull = ConvexHullWrapper::try_new(&given, None).map_err(|_| HullError::Flat)?;
        let (corners, flat_indices) = hull.vertices_indices();
        let corners: Vec<Vec3> = corners
            .iter()
            .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
            .collect();
        let (vertices, seeds) = sorted_corners(&corners, &flat_indices);
        let inner = vertices.iter().sum::<Vec3>() / vertices.len() as f32;
        let size = vertices
            .iter()
            .fold(0.0f32, |m, v| m.max((*v - inner).abs().max_element()));
        let faces = canonical_faces(&vertices, &seeds, inner, 1e-5 * size);
        let indices: Vec<[u32; 3]> = faces
            .iter()
            .flat_map(|face| face.windows(2).skip(1).map(move |pair| [face[0], pair[0], pair[1]]))
            .collect();
        let corner = |i: u32| vertices[i as usize];
        let triangles: Vec<Triangle> = indices
            .iter()
            .filter_map(|&[a, b, c]| Triangle::new(corner(a), corner(b), corner(c)))
            .collect();
        let volume: f32 = triangles
            .iter()
            .map(|t| (t.a - inner).dot((t.b - inner).cross(t.c - inner)) / 6.0)
            .sum();
        if faces.len() < 4 || !volume.is_finite() || volume <= 1e-6 * size * size * size {
            return Err(HullError::Flat);
        }
        let bounds = vertices
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        Ok(Self {
            planes: faces.iter().map(|face| face_plane(&vertices, face)).collect(),
            vertices,
            indices,
            triangles,
            bounds,
        })
    }

    /// The hull's corners and its surface triangles (indices into them, counter-clockwise seen
    /// from outside).
    pub fn vertices_and_triangles(&self) -> (&[Vec3], &[[u32; 3]]) {
        (&self.vertices, &self.indices)
    }

    /// Its surface triangles, facing outwards.
    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    /// The lowest and highest corner of the box that holds the hull, in its frame.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// How many planes bound the hull (its faces, coplanar triangles counted once).
    pub fn face_count(&self) -> usize {
        self.planes.len()
    }

    /// The signed distance from the hull's surface to `p` (negative inside) and the outward
    /// normal of the surface nearest it, for one point or a row of lanes.
    #[inline(always)]
    pub fn surface_of<R: Real>(&self, p: V3<R>) -> (R, V3<R>) {
        let zero = R::splat(0.0);
        // Inside or on it: the face plane farthest out is the nearest face.
        let mut farthest = (R::splat(f32::NEG_INFINITY), V3::splat(Vec3::Y));
        for plane in &self.planes {
            let distance = V3::splat(plane.normal).dot(p) - R::splat(plane.offset);
            let farther = farthest.0.lt(distance);
            farthest = (
                R::select(farther, distance, farthest.0),
                V3::select(farther, V3::splat(plane.normal), farthest.1),
            );
        }
        let outside = zero.lt(farthest.0);
        if R::bits(outside) == 0 {
            return farthest;
        }
        // Outside: the nearest point of the surface, on one of its triangles.
        let mut nearest = (R::splat(f32::INFINITY), V3::splat(Vec3::ZERO));
        for triangle in &self.triangles {
            let offset = p - triangle.closest_point(p);
            let squared = offset.dot(offset);
            let nearer = squared.lt(nearest.0);
            nearest = (
                R::select(nearer, squared, nearest.0),
                V3::select(nearer, offset, nearest.1),
            );
        }
        let length = nearest.0.sqrt();
        // Rounding may put a point the planes call outside on the surface: the face's normal.
        let on = length.le(zero);
        let safe = R::select(on, R::splat(1.0), length);
        let normal = V3::select(on, farthest.1, nearest.1.scale(R::splat(1.0) / safe));
        (
            R::select(outside, length, farthest.0),
            V3::select(outside, normal, farthest.1),
        )
    }
}

/// The hull's corners in ascending order (x, then y, then z; repeats dropped) and its triangles
/// as indices into them. The hull crate lists both in an order that differs from run to run
/// (it walks hash sets), so what is built from them starts from this order instead.
fn sorted_corners(corners: &[Vec3], flat_indices: &[usize]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let key = |v: &Vec3| {
        (
            v.x.to_bits() ^ 0x8000_0000,
            v.y.to_bits() ^ 0x8000_0000,
            v.z.to_bits() ^ 0x8000_0000,
        )
    };
    let ascending = |a: &Vec3, b: &Vec3| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)).then(a.z.total_cmp(&b.z));
    let mut vertices = corners.to_vec();
    vertices.sort_by(ascending);
    vertices.dedup_by_key(|v| key(v));
    let index_of = |v: Vec3| vertices.binary_search_by(|w| ascending(w, &v)).unwrap_or(0) as u32;
    let seeds = flat_indices
        .chunks_exact(3)
        .map(|t| {
            [
                index_of(corners[t[0]]),
                index_of(corners[t[1]]),
                index_of(corners[t[2]]),
            ]
        })
        .collect();
    (vertices, seeds)
}

/// The hull's faces, each a convex polygon of corner indices counter-clockwise seen from
/// outside, starting at its lowest index, the faces in ascending order: the same whatever order
/// the triangles that `seeds` them come in. Each seed triangle's plane (turned away from
/// `inner`) gathers every corner within `tolerance` of it; their outline in the plane is the face,
/// corners on its edges dropped.
fn canonical_faces(vertices: &[Vec3], seeds: &[[u32; 3]], inner: Vec3, tolerance: f32) -> Vec<Vec<u32>> {
    let mut faces: Vec<Vec<u32>> = Vec::new();
    for &[a, b, c] in seeds {
        let [a, b, c] = [a, b, c].map(|i| vertices[i as usize]);
        let Some(mut normal) = (b - a).cross(c - a).try_normalize() else {
            continue;
        };
        if normal.dot(a - inner) < 0.0 {
            normal = -normal;
        }
        let offset = normal.dot(a);
        let on_plane: Vec<u32> = (0..vertices.len() as u32)
            .filter(|&k| (normal.dot(vertices[k as usize]) - offset).abs() <= tolerance)
            .collect();
        let face = outline(vertices, &on_plane, normal, tolerance);
        if face.len() >= 3 && !faces.contains(&face) {
            faces.push(face);
        }
    }
    faces.sort();
    faces
}

/// The convex outline of the `members` (corners on one plane of outward `normal`), counter-clockwise
/// seen from outside, starting at the lowest index (Andrew's monotone chain in the plane; corners
/// within `tolerance` of an edge dropped).
fn outline(vertices: &[Vec3], members: &[u32], normal: Vec3, tolerance: f32) -> Vec<u32> {
    let (u, w) = normal.any_orthonormal_pair();
    let flat = |k: u32| {
        let v = vertices[k as usize];
        (v.dot(u), v.dot(w))
    };
    let mut sorted = members.to_vec();
    sorted.sort_by(|&i, &j| {
        let ((xi, yi), (xj, yj)) = (flat(i), flat(j));
        xi.total_cmp(&xj).then(yi.total_cmp(&yj)).then(i.cmp(&j))
    });
    // Counter-clockwise in (u, w) is counter-clockwise seen from outside: u × w = normal.
    let turns_left = |o: u32, p: u32, q: u32| {
        let ((ox, oy), (px, py), (qx, qy)) = (flat(o), flat(p), flat(q));
        let cross = (px - ox) * (qy - oy) - (py - oy) * (qx - ox);
        let span = ((qx - ox).powi(2) + (qy - oy).powi(2)).sqrt();
        cross > tolerance * span
    };
    let mut chain: Vec<u32> = Vec::with_capacity(sorted.len() + 1);
    for pass in [&sorted[..], &sorted.iter().rev().copied().collect::<Vec<_>>()[..]] {
        let start = chain.len();
        for &k in pass {
            while chain.len() >= start + 2 && !turns_left(chain[chain.len() - 2], chain[chain.len() - 1], k) {
                chain.pop();
            }
            chain.push(k);
        }
        chain.pop();
    }
    let lowest = chain
        .iter()
        .enumerate()
        .min_by_key(|&(_, &k)| k)
        .map_or(0, |(at, _)| at);
    chain.rotate_left(lowest);
    chain
}

/// The plane of a face: its normal by Newell's method over the outline, through the outline's
/// mean corner (the same bits for the same outline).
fn face_plane(vertices: &[Vec3], face: &[u32]) -> FacePlane {
    let corner = |i: usize| vertices[face[i % face.len()] as usize];
    let newell: Vec3 = (0..face.len()).map(|i| corner(i).cross(corner(i + 1))).sum();
    let normal = newell.normalize_or(Vec3::Y);
    let centre = (0..face.len()).map(corner).sum::<Vec3>() / face.len() as f32;
    FacePlane {
        normal,
        offset: normal.dot(centre),
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn surface(hull: &ConvexHull, p: Vec3) -> (f32, Vec3) {
        let (d, n) = hull.surface_of::<f32>(p.into());
        (d, n.into())
    }

    fn cube_points() -> Vec<Vec3> {
        let mut points = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    points.push(Vec3::new(x, y, z) * Vec3::new(0.5, 0.3, 0.2));
                }
            }
        }
        // Points inside are dropped.
        points.push(Vec3::new(0.1, 0.0, -0.05));
        points
    }

    #[test]
    fn a_box_hull_has_the_box_s_distance_everywhere() {
        let hull = ConvexHull::new(&cube_points()).unwrap();
        assert_eq!(hull.vertices_and_triangles().0.len(), 8);
        assert_eq!(hull.face_count(), 6);
        let cuboid = super::super::Shape::Cuboid {
            half_extents: Vec3::new(0.5, 0.3, 0.2),
        };
        for k in 0..2000 {
            let t = k as f32 * 0.618;
            let p = Vec3::new(t.sin() * 1.2, (t * 1.7).cos() * 0.8, (t * 0.31).sin() * 0.7);
            let (d, n) = surface(&hull, p);
            let (dr, nr) = cuboid.surface_of::<f32>(p.into());
            let nr: Vec3 = nr.into();
            assert!((d - dr).abs() < 1e-5, "{p}: {d} vs {dr}");
            if dr.abs() > 1e-3 {
                assert!(n.dot(nr) > 0.999, "{p}: {n} vs {nr}");
            }
        }
    }

    #[test]
    fn bad_points_are_refused_naming_the_problem() {
        assert_eq!(ConvexHull::new(&[]), Err(HullError::TooFewPoints { count: 0 }));
        let flat: Vec<Vec3> = (0..9).map(|k| Vec3::new((k % 3) as f32, (k / 3) as f32, 0.0)).collect();
        assert_eq!(ConvexHull::new(&flat), Err(HullError::Flat));
        let line: Vec<Vec3> = (0..6).map(|k| Vec3::X * k as f32).collect();
        assert_eq!(ConvexHull::new(&line), Err(HullError::Flat));
        let mut bad = cube_points();
        bad[3].y = f32::NAN;
        assert_eq!(ConvexHull::new(&bad), Err(HullError::NotFinite { point: 3 }));
    }

    /// Points spread over a ball, each nudged, so that the hull has many faces of every size.
    fn ball_points(count: usize, seed: f32) -> Vec<Vec3> {
        (0..count)
            .map(|k| {
                let (u, v) = (
                    (k as f32 * 0.754 + seed).fract(),
                    (k as f32 * 0.5698 + seed * 1.3).fract(),
                );
                let (theta, z) = (u * std::f32::consts::TAU, 2.0 * v - 1.0);
                let r = (1.0 - z * z).sqrt();
                Vec3::new(r * theta.cos(), z, r * theta.sin()) * (0.3 + 0.1 * (k as f32 * 1.1).sin())
            })
            .collect()
    }

    #[test]
    fn the_hull_is_the_same_to_the_bit_whatever_the_order_and_the_run() {
        let mut points = ball_points(60, 0.37);
        points.extend(cube_points());
        let first = ConvexHull::new(&points).unwrap();
        for turn in 1..20 {
            // The hull crate walks hash sets seeded afresh each time: the result must not show it.
            points.rotate_left(turn);
            assert_eq!(
                ConvexHull::new(&points).unwrap(),
                first,
                "after turning the list by {turn}"
            );
        }
        // A box's faces are squares: one plane each, whichever diagonal splits them.
        let boxed = ConvexHull::new(&cube_points()).unwrap();
        assert_eq!(boxed.face_count(), 6);
        assert_eq!(boxed.vertices_and_triangles().1.len(), 12);
    }

    /// The largest plane distance of `p`: the reference inside, a lower bound outside.
    fn reference_distance(hull: &ConvexHull, p: Vec3) -> f32 {
        let planes = hull
            .planes
            .iter()
            .map(|q| q.normal.dot(p) - q.offset)
            .fold(f32::NEG_INFINITY, f32::max);
        if planes <= 0.0 {
            return planes;
        }
        hull.triangles
            .iter()
            .map(|t| {
                // Dense samples over the triangle: the nearest is within a fine spacing.
                let mut best = f32::INFINITY;
                for i in 0..=24 {
                    for j in 0..=(24 - i) {
                        let (u, v) = (i as f32 / 24.0, j as f32 / 24.0);
                        let q = t.a + (t.b - t.a) * u + (t.c - t.a) * v;
                        best = best.min((p - q).length());
                    }
                }
                best
            })
            .fold(f32::INFINITY, f32::min)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        /// Against a brute-force reference: the plane distance inside, the nearest of dense
        /// samples of the surface outside; the normal is where the distance grows at the rate
        /// of one, and the surface holds every given point.
        #[test]
        fn distances_and_normals_match_a_brute_force_reference(
            p in (-0.6f32..0.6, -0.6f32..0.6, -0.6f32..0.6),
            count in 4usize..40,
            seed in 0.0f32..1.0,
        ) {
            let points = ball_points(count, seed);
            let Ok(hull) = ConvexHull::new(&points) else { return Ok(()) };
            let p = Vec3::new(p.0, p.1, p.2);
            let (d, n) = surface(&hull, p);
            let reference = reference_distance(&hull, p);
            prop_assert!(d <= reference + 1e-5 && d >= reference - 0.02, "{p}: {d} vs {reference}");
            prop_assert!((n.length() - 1.0).abs() < 1e-4);
            if d.abs() > 1e-3 {
                let (further, _) = surface(&hull, p + n * 1e-3);
                prop_assert!((further - d - 1e-3).abs() < 2e-4, "{p}: {further} vs {d}");
            }
            for q in &points {
                prop_assert!(surface(&hull, *q).0 <= 1e-5);
            }
        }
    }
}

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

/// Two unit normals closer than this (one minus their dot product) are one face's.
const SAME_NORMAL: f32 = 1e-5;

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
        let vertices: Vec<Vec3> = corners
            .iter()
            .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
            .collect();
        let inner = vertices.iter().sum::<Vec3>() / vertices.len() as f32;
        let (indices, triangles) = outward_triangles(&vertices, &flat_indices, inner);
        let size = vertices
            .iter()
            .fold(Vec3::ZERO, |m, v| m.max((*v - inner).abs()))
            .max_element();
        let volume: f32 = triangles
            .iter()
            .map(|t| (t.a - inner).dot((t.b - inner).cross(t.c - inner)) / 6.0)
            .sum();
        if triangles.len() < 4 || !volume.is_finite() || volume <= 1e-6 * size * size * size {
            return Err(HullError::Flat);
        }
        let bounds = vertices
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        Ok(Self {
            planes: face_planes(&triangles, size),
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

/// The hull's triangles turned to face away from `inner` (a point inside it), as indices and
/// as triangles; triangles without area (corners on one edge) are left out, their edges
/// belonging to their neighbours.
fn outward_triangles(vertices: &[Vec3], flat_indices: &[usize], inner: Vec3) -> (Vec<[u32; 3]>, Vec<Triangle>) {
    let mut indices = Vec::with_capacity(flat_indices.len() / 3);
    let mut triangles = Vec::with_capacity(flat_indices.len() / 3);
    for corners in flat_indices.chunks_exact(3) {
        let [a, mut b, mut c] = [corners[0], corners[1], corners[2]];
        let Some(given) = Triangle::new(vertices[a], vertices[b], vertices[c]) else {
            continue;
        };
        if given.normal.dot(given.centre - inner) < 0.0 {
            std::mem::swap(&mut b, &mut c);
        }
        let Some(triangle) = Triangle::new(vertices[a], vertices[b], vertices[c]) else {
            continue;
        };
        indices.push([a as u32, b as u32, c as u32]);
        triangles.push(triangle);
    }
    (indices, triangles)
}

/// The planes of the triangles, those of one face (the same normal and offset, to rounding on
/// a hull of this `size`) kept once.
fn face_planes(triangles: &[Triangle], size: f32) -> Vec<FacePlane> {
    let mut planes: Vec<FacePlane> = Vec::new();
    for t in triangles {
        let plane = FacePlane {
            normal: t.normal,
            offset: t.normal.dot(t.centre),
        };
        let known = planes
            .iter()
            .any(|q| 1.0 - q.normal.dot(plane.normal) < SAME_NORMAL && (q.offset - plane.offset).abs() < 1e-5 * size);
        if !known {
            planes.push(plane);
        }
    }
    planes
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

//! One triangle of a mesh collider: its closest point to a point, for one point or a row of
//! lanes.

use glam::Vec3;

use crate::lanes::{self, Real, V3};

/// A triangle, corners counter-clockwise seen from the side its normal points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// First corner.
    pub a: Vec3,
    /// Second corner.
    pub b: Vec3,
    /// Third corner.
    pub c: Vec3,
    /// Unit normal, `(b − a) × (c − a)` normalised.
    pub normal: Vec3,
    /// The outward unit normals of the edges `ab`, `bc` and `ca` in the triangle's plane: the
    /// triangle is where `(p − corner) · edge_normals[k] <= 0` for every edge and its first
    /// corner (`a`, `b`, `c`).
    pub edge_normals: [Vec3; 3],
}

/// The smallest area, relative to the square of the longest edge, that a triangle may have and
/// still count as a triangle (a thinner one has no reliable normal).
const THINNEST: f32 = 1e-6;

impl Triangle {
    /// The triangle with corners `a`, `b`, `c`; `None` when it is degenerate (its corners on a
    /// line or at one place, to rounding).
    pub fn new(a: Vec3, b: Vec3, c: Vec3) -> Option<Self> {
        let cross = (b - a).cross(c - a);
        let longest = (b - a)
            .length_squared()
            .max((c - a).length_squared())
            .max((c - b).length_squared());
        let area = cross.length();
        if !(area.is_finite() && area > THINNEST * longest) {
            return None;
        }
        let normal = cross / area;
        let edge_normals = [(b - a).cross(normal), (c - b).cross(normal), (a - c).cross(normal)].map(Vec3::normalize);
        Some(Self {
            a,
            b,
            c,
            normal,
            edge_normals,
        })
    }

    /// The lowest and highest corner of the box that holds the triangle.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.a.min(self.b).min(self.c), self.a.max(self.b).max(self.c))
    }

    /// The point of the triangle nearest `p` (Ericson, *Real-Time Collision Detection*, 5.1.5):
    /// the region of `p` (a corner's, an edge's or the face's) decides which feature it is, each
    /// lane its own, with selects in the order of the book's early returns.
    #[inline(always)]
    pub fn closest_point<R: Real>(&self, p: V3<R>) -> V3<R> {
        let zero = R::splat(0.0);
        let (a, b, c) = (V3::splat(self.a), V3::splat(self.b), V3::splat(self.c));
        let (ab, ac, bc) = (
            V3::splat(self.b - self.a),
            V3::splat(self.c - self.a),
            V3::splat(self.c - self.b),
        );
        let (ap, bp, cp) = (p - a, p - b, p - c);
        let (d1, d2) = (ab.dot(ap), ac.dot(ap));
        let (d3, d4) = (ab.dot(bp), ac.dot(bp));
        let (d5, d6) = (ab.dot(cp), ac.dot(cp));
        let va = d3 * d6 - d5 * d4;
        let vb = d5 * d2 - d1 * d6;
        let vc = d1 * d4 - d3 * d2;
        // Inside the face: barycentric coordinates.
        let denominator = R::splat(1.0) / (va + vb + vc);
        let mut closest = a + ab.scale(vb * denominator) + ac.scale(vc * denominator);
        // On edge BC.
        let (along_b, along_c) = (d4 - d3, d5 - d6);
        let on_bc = R::and(va.le(zero), R::and(along_b.ge(zero), along_c.ge(zero)));
        let bc_point = b + bc.scale(along_b / (along_b + along_c));
        closest = V3::select(on_bc, bc_point, closest);
        // On edge AC.
        let on_ac = R::and(vb.le(zero), R::and(d2.ge(zero), d6.le(zero)));
        closest = V3::select(on_ac, a + ac.scale(d2 / (d2 - d6)), closest);
        // At corner C.
        closest = V3::select(R::and(d6.ge(zero), d5.le(d6)), c, closest);
        // On edge AB.
        let on_ab = R::and(vc.le(zero), R::and(d1.ge(zero), d3.le(zero)));
        closest = V3::select(on_ab, a + ab.scale(d1 / (d1 - d3)), closest);
        // At corner B.
        closest = V3::select(R::and(d3.ge(zero), d4.le(d3)), b, closest);
        // At corner A.
        V3::select(R::and(d1.le(zero), d2.le(zero)), a, closest)
    }

    /// The lanes at `p` that may lie within `reach` of the triangle: those whose squared height
    /// above its plane plus the square of how far they lie outside its farthest edge is no more
    /// than `reach²` (both are parts of the distance to the triangle, at right angles, so a
    /// point this leaves out is farther than `reach`).
    #[inline(always)]
    pub fn may_lie_within<R: Real>(&self, p: V3<R>, reach: R) -> R::Mask {
        let (ab, bc) = (self.outside_edge(p, 0), self.outside_edge(p, 1));
        let (ca, zero) = (self.outside_edge(p, 2), R::splat(0.0));
        let beyond = lanes::max(lanes::max(ab, bc), lanes::max(ca, zero));
        let height = self.height_of(p);
        (height * height + beyond * beyond).le(reach * reach)
    }

    /// How far `p` lies outside edge `k` (from corner `k` to the next), in the triangle's plane
    /// (negative inside it); measured from the edge's first corner, so that it stays accurate
    /// far from the origin.
    #[inline(always)]
    fn outside_edge<R: Real>(&self, p: V3<R>, k: usize) -> R {
        let corner = [self.a, self.b, self.c][k];
        (p - V3::splat(corner)).dot(V3::splat(self.edge_normals[k]))
    }

    /// How far `p` lies in front of the triangle's plane (negative behind it).
    #[inline(always)]
    pub fn height_of<R: Real>(&self, p: V3<R>) -> R {
        (p - V3::splat(self.a)).dot(V3::splat(self.normal))
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// The nearest point of the segment `a..b` to `p`.
    fn nearest_on_segment(p: Vec3, a: Vec3, b: Vec3) -> Vec3 {
        let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
        a + (b - a) * t
    }

    /// The nearest point of a triangle by another route: the foot of the perpendicular on its
    /// plane where that falls inside (all three edge tests agree), else the nearest of the
    /// three edges' nearest points.
    fn reference_nearest(t: &Triangle, p: Vec3) -> Vec3 {
        let foot = p - t.normal * (p - t.a).dot(t.normal);
        let inside = [(t.a, t.b), (t.b, t.c), (t.c, t.a)]
            .iter()
            .all(|&(u, v)| (v - u).cross(foot - u).dot(t.normal) >= 0.0);
        if inside {
            return foot;
        }
        [(t.a, t.b), (t.b, t.c), (t.c, t.a)]
            .iter()
            .map(|&(u, v)| nearest_on_segment(p, u, v))
            .min_by(|x, y| x.distance(p).total_cmp(&y.distance(p)))
            .unwrap()
    }

    fn vec3() -> impl Strategy<Value = Vec3> {
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    /// An offset up to a kilometre along each axis.
    fn far() -> impl Strategy<Value = Vec3> {
        (-1000.0f32..1000.0, -1000.0f32..1000.0, -1000.0f32..1000.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// The closest point is the reference's (to rounding), for points anywhere about any
        /// triangle that is not too thin.
        #[test]
        fn closest_point_matches_the_reference(a in vec3(), b in vec3(), c in vec3(), p in vec3()) {
            let Some(t) = Triangle::new(a, b, c) else { return Ok(()) };
            prop_assume!(t.normal.is_finite() && (b - a).cross(c - a).length() > 1e-3);
            let got: Vec3 = t.closest_point::<f32>(p.into()).into();
            let expected = reference_nearest(&t, p);
            prop_assert!(
                (got.distance(p) - expected.distance(p)).abs() < 1e-4,
                "got {got} ({}), reference {expected} ({})", got.distance(p), expected.distance(p)
            );
            // No point of the triangle is nearer than the closest point.
            for (u, v) in [(0.2, 0.3), (0.0, 1.0), (0.5, 0.5), (0.9, 0.05), (0.0, 0.0), (1.0, 0.0)] {
                let q = a + (b - a) * u + (c - a) * v;
                prop_assert!(got.distance(p) <= q.distance(p) + 1e-4);
            }
        }

        /// The cull before the contact formula never leaves out a point within reach of the
        /// triangle, and leaves out points well beyond it on every side.
        #[test]
        fn the_reach_cull_keeps_every_point_within_reach(a in vec3(), b in vec3(), c in vec3(), p in vec3(), reach in 0.0f32..0.5) {
            let Some(t) = Triangle::new(a, b, c) else { return Ok(()) };
            prop_assume!((b - a).cross(c - a).length() > 1e-3);
            let distance = reference_nearest(&t, p).distance(p);
            let kept = t.may_lie_within::<f32>(p.into(), reach);
            if distance <= reach * (1.0 - 1e-5) {
                prop_assert!(kept, "a point {distance} m away is left out at reach {reach}");
            }
            // Straight above or below the triangle the cull is exact: the height decides.
            let foot = p - t.normal * (p - t.a).dot(t.normal);
            if foot.distance(reference_nearest(&t, p)) < 1e-6 && distance > reach * (1.0 + 1e-4) + 1e-6 {
                prop_assert!(!kept, "a point {distance} m above the face is kept at reach {reach}");
            }
        }

        /// A kilometre from the origin, where an `f32` coordinate is good only to about 0.1 mm,
        /// the cull is as exact as near it, to a micrometre (it measures from the triangle's
        /// corners, not from the origin): it keeps a point at a reach just past its distance,
        /// and straight above the face leaves it out at a reach just short of it. The reference
        /// measures the same corners and point from corner `a`.
        #[test]
        fn the_reach_cull_is_as_exact_a_kilometre_out(a in vec3(), b in vec3(), c in vec3(), p in vec3(), out in far()) {
            let (a, b, c, p) = (a + out, b + out, c + out, p + out);
            let (Some(t), Some(near)) = (Triangle::new(a, b, c), Triangle::new(Vec3::ZERO, b - a, c - a)) else {
                return Ok(());
            };
            prop_assume!((b - a).cross(c - a).length() > 1e-3);
            let nearest = reference_nearest(&near, p - a);
            let distance = nearest.distance(p - a);
            let past = distance * (1.0 + 1e-5) + 1e-6;
            prop_assert!(t.may_lie_within::<f32>(p.into(), past), "a point {distance} m away is left out at reach {past}");
            let foot = (p - a) - near.normal * (p - a).dot(near.normal);
            let short = distance * (1.0 - 1e-4) - 1e-6;
            if foot.distance(nearest) < 1e-6 && short > 0.0 {
                prop_assert!(!t.may_lie_within::<f32>(p.into(), short), "a point {distance} m above the face is kept at reach {short}");
            }
        }

        /// Every lane of a row gets the bits the same point gets alone.
        #[test]
        fn rows_of_lanes_match_points_alone(a in vec3(), b in vec3(), c in vec3(), points in prop::collection::vec(vec3(), 8)) {
            type W = crate::lanes::Lanes<8>;
            let Some(t) = Triangle::new(a, b, c) else { return Ok(()) };
            let column = |f: fn(&Vec3) -> f32| points.iter().map(f).collect::<Vec<f32>>();
            let (x, y, z) = (column(|p| p.x), column(|p| p.y), column(|p| p.z));
            let row = V3::new(W::load(&x, 0), W::load(&y, 0), W::load(&z, 0));
            let closest = t.closest_point::<W>(row);
            let mut out = [[0.0f32; 8]; 3];
            closest.x.store(&mut out[0], 0);
            closest.y.store(&mut out[1], 0);
            closest.z.store(&mut out[2], 0);
            for (i, p) in points.iter().enumerate() {
                let alone: Vec3 = t.closest_point::<f32>((*p).into()).into();
                prop_assert_eq!(alone.to_array().map(f32::to_bits), [out[0][i], out[1][i], out[2][i]].map(f32::to_bits));
            }
        }
    }

    #[test]
    fn degenerate_triangles_are_refused() {
        assert!(Triangle::new(Vec3::ZERO, Vec3::X, Vec3::X * 2.0).is_none());
        assert!(Triangle::new(Vec3::ZERO, Vec3::ZERO, Vec3::Y).is_none());
        assert!(Triangle::new(Vec3::ZERO, Vec3::X, Vec3::new(f32::NAN, 0.0, 0.0)).is_none());
        let t = Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Z).unwrap();
        assert!((t.normal - Vec3::NEG_Y).length() < 1e-6, "counter-clockwise from -y");
    }
}

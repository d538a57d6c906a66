//! The CPU renderer's rasteriser: triangles clipped at the near plane, projected, and filled span
//! by span into a buffer of samples that keeps, per sample, the nearest triangle and its depth
//! (a z-buffer of 1/w). Shading comes after, once per visible surface (see `CpuCanvas::resolve`).

use bevy::prelude::{Vec2, Vec3, Vec4};

use super::super::CameraPose;

/// A triangle corner in clip space, with what shading interpolates.
#[derive(Clone, Copy, Debug)]
pub(super) struct Corner {
    pub clip: Vec4,
    pub world: Vec3,
    pub normal: Vec3,
}

impl Corner {
    fn lerp(&self, other: &Corner, t: f32) -> Corner {
        Corner {
            clip: self.clip.lerp(other.clip, t),
            world: self.world.lerp(other.world, t),
            normal: self.normal.lerp(other.normal, t),
        }
    }
}

/// A triangle on screen: its edge functions (pre-divided by its area, so they give barycentric
/// weights), the depth of its corners, and what shading needs.
#[derive(Clone, Copy, Debug)]
pub(super) struct ScreenTriangle {
    /// Per corner, `(a, b, c)` with `a x + b y + c` the corner's barycentric weight at the sample
    /// position `(x, y)`.
    weights: [Vec3; 3],
    /// The corners' bounding box on screen, lowest then highest corner.
    bounds: [Vec2; 2],
    /// 1 / w of each corner: linear on screen, larger is nearer.
    inv_w: [f32; 3],
    world: [Vec3; 3],
    normal: [Vec3; 3],
    /// Index into the frame's materials.
    pub material: u32,
}

/// What shading needs at one sample of a triangle.
pub(super) struct Surface {
    pub position: Vec3,
    pub normal: Vec3,
}

impl ScreenTriangle {
    /// The surface at sample position `p`, interpolated with perspective correction.
    pub(super) fn surface_at(&self, p: Vec2) -> Surface {
        let p = p.extend(1.0);
        let q: [f32; 3] = std::array::from_fn(|i| self.weights[i].dot(p).max(0.0) * self.inv_w[i]);
        let sum = (q[0] + q[1] + q[2]).max(f32::MIN_POSITIVE);
        let blend = |v: &[Vec3; 3]| (v[0] * q[0] + v[1] * q[1] + v[2] * q[2]) / sum;
        Surface {
            position: blend(&self.world),
            normal: blend(&self.normal).normalize_or(Vec3::Y),
        }
    }
}

/// How a triangle's back side is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Sides {
    /// Only the front (counter-clockwise) side, as Bevy culls by default.
    Front,
    /// Both, the back lit with the normal turned towards the camera (cloth).
    Both,
}

/// Turns clip-space triangles into [`ScreenTriangle`]s for an image `width` x `height` samples.
pub(super) struct Projector {
    width: f32,
    height: f32,
}

impl Projector {
    pub(super) fn new(width: u32, height: u32) -> Self {
        Self {
            width: width as f32,
            height: height as f32,
        }
    }

    /// Clips the triangle at the near plane (what is nearer than `CameraPose::NEAR` is cut off),
    /// culls or turns its back, and pushes the 0, 1 or 2 triangles left on screen.
    pub(super) fn push(&self, corners: [Corner; 3], sides: Sides, material: u32, out: &mut Vec<ScreenTriangle>) {
        let mut polygon = [corners[0]; 4];
        let mut count = 0;
        for i in 0..3 {
            let (a, b) = (&corners[i], &corners[(i + 1) % 3]);
            let (inside_a, inside_b) = (a.clip.w >= CameraPose::NEAR, b.clip.w >= CameraPose::NEAR);
            if inside_a {
                polygon[count] = *a;
                count += 1;
            }
            if inside_a != inside_b {
                let t = (CameraPose::NEAR - a.clip.w) / (b.clip.w - a.clip.w);
                polygon[count] = a.lerp(b, t);
                count += 1;
            }
        }
        for k in 1..count.saturating_sub(1) {
            if let Some(triangle) = self.setup([polygon[0], polygon[k], polygon[k + 1]], sides, material) {
                out.push(triangle);
            }
        }
    }

    /// Projects a triangle wholly in front of the near plane and sets up its edge functions.
    fn setup(&self, mut corners: [Corner; 3], sides: Sides, material: u32) -> Option<ScreenTriangle> {
        let screen = |c: &Corner| {
            let ndc = c.clip.truncate().truncate() / c.clip.w;
            Vec2::new((ndc.x + 1.0) * 0.5 * self.width, (1.0 - ndc.y) * 0.5 * self.height)
        };
        let mut xy = corners.each_ref().map(screen);
        // Twice the signed area with y down: negative for a counter-clockwise (front) triangle.
        let area = (xy[1] - xy[0]).perp_dot(xy[2] - xy[0]);
        if !area.is_finite() || area == 0.0 {
            return None;
        }
        if area > 0.0 {
            match sides {
                Sides::Front => return None,
                Sides::Both => corners.iter_mut().for_each(|c| c.normal = -c.normal),
            }
        } else {
            // Wind every triangle the same way, so the edge functions are positive inside.
            corners.swap(1, 2);
            xy.swap(1, 2);
        }
        let area = area.abs();
        // The weight of corner i is the edge function of the edge opposite it.
        let weights = [(1, 2), (2, 0), (0, 1)].map(|(j, k)| {
            let (a, b) = (xy[j], xy[k]);
            let (ea, eb) = (a.y - b.y, b.x - a.x);
            Vec3::new(ea, eb, -(ea * a.x + eb * a.y)) / area
        });
        Some(ScreenTriangle {
            weights,
            bounds: [xy[0].min(xy[1]).min(xy[2]), xy[0].max(xy[1]).max(xy[2])],
            inv_w: corners.map(|c| 1.0 / c.clip.w),
            world: corners.map(|c| c.world),
            normal: corners.map(|c| c.normal),
            material,
        })
    }
}

/// Marks a sample no triangle covers.
pub(super) const NO_TRIANGLE: u32 = u32::MAX;

/// The nearest triangle at every sample, and its depth.
pub(super) struct SampleBuffer {
    pub width: usize,
    pub height: usize,
    /// 1 / w of the nearest surface so far; 0 is infinitely far.
    depth: Vec<f32>,
    /// Index of the nearest triangle, or [`NO_TRIANGLE`].
    pub triangle: Vec<u32>,
}

impl SampleBuffer {
    pub(super) fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            depth: vec![0.0; width * height],
            triangle: vec![NO_TRIANGLE; width * height],
        }
    }

    pub(super) fn clear(&mut self) {
        self.depth.fill(0.0);
        self.triangle.fill(NO_TRIANGLE);
    }

    /// Fills triangle `index` in, row by row: on each row the samples inside all three edges
    /// form one span, found from the edge functions, and each sample of it keeps the triangle
    /// where it is nearer than what the sample holds.
    pub(super) fn fill(&mut self, triangle: &ScreenTriangle, index: u32) {
        let [low, high] = triangle.bounds;
        let Some((top, bottom)) = samples_within(low.y, high.y, self.height) else {
            return;
        };
        let w = &triangle.weights;
        let depth = w[0] * triangle.inv_w[0] + w[1] * triangle.inv_w[1] + w[2] * triangle.inv_w[2];
        for row in top..=bottom {
            let y = row as f32 + 0.5;
            // Along the row each edge function is `a x + (b y + c)`: inside where it is >= 0.
            let (mut left, mut right) = (low.x, high.x);
            for e in w {
                let (a, rest) = (e.x, e.y * y + e.z);
                if a > 0.0 {
                    left = left.max(-rest / a);
                } else if a < 0.0 {
                    right = right.min(-rest / a);
                } else if rest < 0.0 {
                    right = f32::NEG_INFINITY;
                }
            }
            let Some((first, last)) = samples_within(left, right, self.width) else {
                continue;
            };
            let start = row * self.width;
            let depth_row = depth.y * y + depth.z;
            for column in first..=last {
                let d = depth.x * (column as f32 + 0.5) + depth_row;
                let k = start + column;
                if d > self.depth[k] {
                    self.depth[k] = d;
                    self.triangle[k] = index;
                }
            }
        }
    }
}

/// The samples `i` of `0..count` whose centres `i + 0.5` lie in `[low, high]`.
fn samples_within(low: f32, high: f32, count: usize) -> Option<(usize, usize)> {
    let first = (low - 0.5).ceil().max(0.0);
    let last = (high - 0.5).floor().min(count as f32 - 1.0);
    (first <= last).then_some((first as usize, last as usize))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const W: u32 = 64;
    const H: u32 = 48;

    /// A corner at sample position `(x, y)` (y down) and clip `w`.
    fn at(x: f32, y: f32, w: f32) -> Corner {
        let ndc = Vec2::new(x / W as f32 * 2.0 - 1.0, 1.0 - y / H as f32 * 2.0);
        Corner {
            clip: Vec4::new(ndc.x * w, ndc.y * w, CameraPose::NEAR, w),
            world: Vec3::new(x, y, w),
            normal: Vec3::Z,
        }
    }

    fn filled(corners: [Corner; 3], sides: Sides) -> (SampleBuffer, Vec<ScreenTriangle>) {
        let mut triangles = Vec::new();
        Projector::new(W, H).push(corners, sides, 0, &mut triangles);
        let mut samples = SampleBuffer::new(W as usize, H as usize);
        for (i, t) in triangles.iter().enumerate() {
            samples.fill(t, i as u32);
        }
        (samples, triangles)
    }

    /// Twice the signed area of `(a, b, p)`, in f64.
    fn side(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
        (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)
    }

    proptest! {
        #[test]
        fn the_filled_samples_are_the_samples_inside_the_triangle(
            xs in proptest::array::uniform3(-20.0f32..84.0),
            ys in proptest::array::uniform3(-20.0f32..68.0),
        ) {
            let corners = [0, 1, 2].map(|i| at(xs[i], ys[i], 1.0));
            let (samples, _) = filled(corners, Sides::Both);
            let p: [(f64, f64); 3] = [0, 1, 2].map(|i| (f64::from(xs[i]), f64::from(ys[i])));
            let area = side(p[0], p[1], p[2]);
            prop_assume!(area.abs() > 1e-3);
            for row in 0..H as usize {
                for column in 0..W as usize {
                    let c = (column as f64 + 0.5, row as f64 + 0.5);
                    let edges = [side(p[1], p[2], c), side(p[2], p[0], c), side(p[0], p[1], c)].map(|e| e * area.signum());
                    // Distance to the nearest edge line, in samples: exactly on an edge either
                    // answer is right.
                    let lengths = [(1, 2), (2, 0), (0, 1)].map(|(j, k): (usize, usize)| {
                        ((p[k].0 - p[j].0).powi(2) + (p[k].1 - p[j].1).powi(2)).sqrt()
                    });
                    let closest = (0..3).map(|i| (edges[i] / lengths[i]).abs()).fold(f64::INFINITY, f64::min);
                    if closest < 1e-3 {
                        continue;
                    }
                    let inside = edges.iter().all(|&e| e > 0.0);
                    let got = samples.triangle[row * W as usize + column] != NO_TRIANGLE;
                    prop_assert_eq!(got, inside, "sample ({}, {}) of {:?}", column, row, p);
                }
            }
        }
    }

    #[test]
    fn the_nearer_surface_wins_where_two_surfaces_cross() {
        // Two rectangles over the whole view: the first leans from near on the left to far on
        // the right, the second the other way; they cross at x = 32.
        let quad = |left: f32, right: f32| {
            let (tl, tr, bl, br) = (
                at(0.0, 0.0, left),
                at(64.0, 0.0, right),
                at(0.0, 48.0, left),
                at(64.0, 48.0, right),
            );
            [[tl, tr, bl], [tr, br, bl]]
        };
        let mut triangles = Vec::new();
        let projector = Projector::new(W, H);
        for (material, corners) in [(0, quad(1.0, 3.0)), (1, quad(3.0, 1.0))] {
            for c in corners {
                projector.push(c, Sides::Both, material, &mut triangles);
            }
        }
        assert_eq!(triangles.len(), 4);
        // The same picture whichever is drawn first: the z-buffer, not the order, decides.
        for order in [[0usize, 1, 2, 3], [3, 2, 1, 0]] {
            let mut samples = SampleBuffer::new(W as usize, H as usize);
            for i in order {
                samples.fill(&triangles[i], i as u32);
            }
            for row in [0, 24, 47] {
                let material = |x: usize| triangles[samples.triangle[row * W as usize + x] as usize].material;
                assert!(
                    (0..31).all(|x| material(x) == 0),
                    "left of the crossing the first is nearer"
                );
                assert!(
                    (33..64).all(|x| material(x) == 1),
                    "right of the crossing the second is nearer"
                );
            }
        }
    }

    #[test]
    fn a_triangle_reaching_behind_the_camera_is_cut_at_the_near_plane_not_lost() {
        // A floor: two corners far in front, one behind the camera (w < 0).
        let corners = [
            Corner {
                clip: Vec4::new(-3.0, -1.0, 0.1, 3.0),
                world: Vec3::ZERO,
                normal: Vec3::Y,
            },
            Corner {
                clip: Vec4::new(3.0, -1.0, 0.1, 3.0),
                world: Vec3::ZERO,
                normal: Vec3::Y,
            },
            Corner {
                clip: Vec4::new(0.0, -1.0, 0.1, -2.0),
                world: Vec3::ZERO,
                normal: Vec3::Y,
            },
        ];
        let mut triangles = Vec::new();
        Projector::new(W, H).push(corners, Sides::Both, 0, &mut triangles);
        assert_eq!(triangles.len(), 2, "the visible quadrilateral, as two triangles");
        let mut samples = SampleBuffer::new(W as usize, H as usize);
        for (i, t) in triangles.iter().enumerate() {
            samples.fill(t, i as u32);
        }
        let covered = samples.triangle.iter().filter(|&&t| t != NO_TRIANGLE).count();
        // The floor fills the lower part of the view and nothing above its horizon (y = -1/3).
        assert!(covered > (W * H) as usize / 4, "{covered}");
        for row in 0..H as usize / 2 {
            assert!((0..W as usize).all(|c| samples.triangle[row * W as usize + c] == NO_TRIANGLE));
        }
        assert!(samples.depth.iter().all(|d| d.is_finite() && *d >= 0.0));
    }

    #[test]
    fn single_sided_triangles_seen_from_behind_are_culled_and_double_sided_ones_turn() {
        // Counter-clockwise on screen with y up is the front: here (y down) that is clockwise.
        let front = [at(10.0, 40.0, 1.0), at(50.0, 40.0, 1.0), at(30.0, 5.0, 1.0)];
        let back = [front[0], front[2], front[1]];
        let (shown, _) = filled(front, Sides::Front);
        assert!(shown.triangle.contains(&0));
        let (culled, _) = filled(back, Sides::Front);
        assert!(!culled.triangle.contains(&0));
        let (_, turned) = filled(back, Sides::Both);
        let surface = turned[0].surface_at(Vec2::new(30.0, 30.0));
        assert!(
            surface.normal.z < -0.99,
            "the back's normal faces the other way: {}",
            surface.normal
        );
    }

    #[test]
    fn interpolation_is_perspective_correct() {
        // A triangle whose corners lie at depths 1 and 3: halfway across the screen is not
        // halfway in the world.
        let near = at(0.0, 24.0, 1.0);
        let far = at(64.0, 0.0, 3.0);
        let far2 = at(64.0, 48.0, 3.0);
        let (_, triangles) = filled([near, far, far2], Sides::Both);
        let surface = triangles[0].surface_at(Vec2::new(32.0, 24.0));
        // At the screen's middle 1/w is halfway between 1 and 1/3, so w = 1.5.
        assert!((surface.position.z - 1.5).abs() < 1e-3, "{}", surface.position);
    }
}

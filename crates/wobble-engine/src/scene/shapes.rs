//! Point sets for the scene file's shapes. Each is centred on the origin; the body's `position`
//! moves it.

use glam::Vec3;

/// The points (and triangles, for surfaces) of a shape.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShapePoints {
    /// Point positions.
    pub positions: Vec<Vec3>,
    /// Triangles, for shapes that have a surface (cloth, mesh); the mesh topologies build their
    /// springs along them.
    pub triangles: Vec<[u32; 3]>,
    /// The skin a renderer draws over the points: the triangles of a cloth or mesh, the outer
    /// faces of a lattice; empty for shapes drawn as points only.
    pub surface: Vec<[u32; 3]>,
}

/// A filled box lattice, index `x + nx (y + ny z)`.
pub fn lattice(counts: (u32, u32, u32), spacing: f32) -> ShapePoints {
    let (nx, ny, nz) = counts;
    let centre = Vec3::new(nx as f32 - 1.0, ny as f32 - 1.0, nz as f32 - 1.0) * (0.5 * spacing);
    let mut positions = Vec::with_capacity((nx * ny * nz) as usize);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                positions.push(Vec3::new(x as f32, y as f32, z as f32) * spacing - centre);
            }
        }
    }
    ShapePoints {
        positions,
        triangles: Vec::new(),
        surface: lattice_surface(counts),
    }
}

/// The outer faces of a lattice of `counts` points (index `x + nx (y + ny z)`), two triangles per
/// quad, wound counter-clockwise seen from outside. A flat lattice gets its one layer's faces twice,
/// once per side.
pub fn lattice_surface(counts: (u32, u32, u32)) -> Vec<[u32; 3]> {
    let (nx, ny, nz) = counts;
    let index = |x: u32, y: u32, z: u32| x + nx * (y + ny * z);
    let mut triangles = Vec::new();
    // Each face: the fixed axis and its value, the two axes it spans (in an order that makes
    // u x v point outwards), as closures from (u, v) to a point index.
    let mut quad = |a: u32, b: u32, c: u32, d: u32| {
        triangles.push([a, b, c]);
        triangles.push([a, c, d]);
    };
    for z in 0..nz.saturating_sub(1) {
        for y in 0..ny.saturating_sub(1) {
            // x = 0 faces -x, x = nx - 1 faces +x.
            quad(
                index(0, y, z),
                index(0, y, z + 1),
                index(0, y + 1, z + 1),
                index(0, y + 1, z),
            );
            let x = nx - 1;
            quad(
                index(x, y, z),
                index(x, y + 1, z),
                index(x, y + 1, z + 1),
                index(x, y, z + 1),
            );
        }
    }
    for z in 0..nz.saturating_sub(1) {
        for x in 0..nx.saturating_sub(1) {
            // y = 0 faces -y, y = ny - 1 faces +y.
            quad(
                index(x, 0, z),
                index(x + 1, 0, z),
                index(x + 1, 0, z + 1),
                index(x, 0, z + 1),
            );
            let y = ny - 1;
            quad(
                index(x, y, z),
                index(x, y, z + 1),
                index(x + 1, y, z + 1),
                index(x + 1, y, z),
            );
        }
    }
    for y in 0..ny.saturating_sub(1) {
        for x in 0..nx.saturating_sub(1) {
            // z = 0 faces -z, z = nz - 1 faces +z.
            quad(
                index(x, y, 0),
                index(x, y + 1, 0),
                index(x + 1, y + 1, 0),
                index(x + 1, y, 0),
            );
            let z = nz - 1;
            quad(
                index(x, y, z),
                index(x + 1, y, z),
                index(x + 1, y + 1, z),
                index(x, y + 1, z),
            );
        }
    }
    triangles
}

/// The lattice points of `spacing` inside a ball of `radius`.
pub fn sphere(radius: f32, spacing: f32) -> ShapePoints {
    let n = (radius / spacing).floor() as i32;
    let mut positions = Vec::new();
    for z in -n..=n {
        for y in -n..=n {
            for x in -n..=n {
                let p = Vec3::new(x as f32, y as f32, z as f32) * spacing;
                if p.length() <= radius {
                    positions.push(p);
                }
            }
        }
    }
    ShapePoints {
        positions,
        triangles: Vec::new(),
        surface: Vec::new(),
    }
}

/// A horizontal sheet in the xz plane, index `x + nx z`, two triangles per quad.
pub fn cloth(counts: (u32, u32), spacing: f32) -> ShapePoints {
    let (nx, nz) = counts;
    let centre = Vec3::new(nx as f32 - 1.0, 0.0, nz as f32 - 1.0) * (0.5 * spacing);
    let mut positions = Vec::with_capacity((nx * nz) as usize);
    for z in 0..nz {
        for x in 0..nx {
            positions.push(Vec3::new(x as f32, 0.0, z as f32) * spacing - centre);
        }
    }
    let mut triangles = Vec::new();
    for z in 0..nz.saturating_sub(1) {
        for x in 0..nx.saturating_sub(1) {
            let i = x + nx * z;
            triangles.push([i, i + 1, i + nx + 1]);
            triangles.push([i, i + nx + 1, i + nx]);
        }
    }
    ShapePoints {
        positions,
        surface: triangles.clone(),
        triangles,
    }
}

/// Parses an OBJ file's text: one point per `v` line, in file order (so that `pinned` indices mean
/// the file's vertex numbers minus one; a general OBJ loader renumbers vertices by first use), and every face (`f`) as
/// triangles (polygons as fans), scaled and centred on the vertices' bounding box. Other
/// statements (normals, texture coordinates, groups, materials) are ignored. Errors name the line.
pub fn obj_mesh(text: &str, scale: f32) -> Result<ShapePoints, String> {
    let mut shape = obj_triangles(text, scale)?;
    let (lo, hi) = shape.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    if !shape.positions.is_empty() {
        let centre = lo * 0.5 + hi * 0.5;
        for p in &mut shape.positions {
            *p -= centre;
        }
    }
    shape.surface = shape.triangles.clone();
    Ok(shape)
}

/// The vertices (as written, scaled) and triangles of an OBJ file's text, as [`obj_mesh`] reads
/// them; no surface.
pub fn obj_triangles(text: &str, scale: f32) -> Result<ShapePoints, String> {
    let mut shape = ShapePoints::default();
    // Per face: its line and, per corner, (resolved 1-based index, index as written).
    let mut faces: Vec<(usize, Vec<(i64, i64)>)> = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line_no = n + 1;
        let line = raw.split('#').next().unwrap_or("");
        let mut tokens = line.split_whitespace();
        match tokens.next() {
            Some("v") => shape
                .positions
                .push(obj_vertex(tokens, line_no, scale, shape.positions.len())?),
            Some("f") => faces.push((line_no, obj_face(tokens, line_no, shape.positions.len())?)),
            _ => {}
        }
    }
    let count = shape.positions.len() as i64;
    for (line_no, corners) in faces {
        let mut idx = Vec::with_capacity(corners.len());
        for (c, written) in corners {
            if c < 1 || c > count {
                return Err(format!(
                    "line {line_no}: face refers to vertex {written}, but the file has vertices 1 to {count}"
                ));
            }
            idx.push((c - 1) as u32);
        }
        for k in 1..idx.len() - 1 {
            shape.triangles.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    Ok(shape)
}

/// The vertex of an OBJ `v` line (its `tokens` after the `v`), scaled; `before` vertices come
/// before it.
fn obj_vertex<'a>(
    mut tokens: impl Iterator<Item = &'a str>,
    line_no: usize,
    scale: f32,
    before: usize,
) -> Result<Vec3, String> {
    let mut c = [0.0f32; 3];
    for (axis, value) in c.iter_mut().enumerate() {
        let token = tokens
            .next()
            .ok_or_else(|| format!("line {line_no}: a vertex needs x, y and z"))?;
        *value = token.parse::<f32>().map_err(|_| {
            format!(
                "line {line_no}: vertex coordinate {} is not a number: `{token}`",
                axis + 1
            )
        })?;
    }
    let p = Vec3::from(c) * scale;
    if !p.is_finite() {
        return Err(format!(
            "line {line_no}: vertex {} is not finite once scaled: {p}",
            before + 1
        ));
    }
    Ok(p)
}

/// The corners of an OBJ `f` line (its `tokens` after the `f`): per corner, the 1-based vertex
/// index it resolves to (negative ones count back from the `before` vertices read so far) and
/// the index as written.
fn obj_face<'a>(
    tokens: impl Iterator<Item = &'a str>,
    line_no: usize,
    before: usize,
) -> Result<Vec<(i64, i64)>, String> {
    let mut corners = Vec::new();
    for token in tokens {
        let index = token.split('/').next().unwrap_or("");
        let index: i64 = index
            .parse()
            .map_err(|_| format!("line {line_no}: face corner `{token}` does not start with a valid vertex index"))?;
        // Negative indices count back from the latest vertex.
        let resolved = if index < 0 { before as i64 + index + 1 } else { index };
        corners.push((resolved, index));
    }
    if corners.len() < 3 {
        return Err(format!(
            "line {line_no}: a face needs at least 3 corners, got {}",
            corners.len()
        ));
    }
    Ok(corners)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_centred() {
        let s = lattice((2, 3, 4), 1.0);
        assert_eq!(s.positions.len(), 24);
        let mean: Vec3 = s.positions.iter().copied().sum::<Vec3>() / 24.0;
        assert!(mean.length() < 1e-6);
    }

    #[test]
    fn lattice_surface_covers_every_outer_face_facing_outwards() {
        for counts in [(2, 2, 2), (3, 4, 5), (4, 1, 3)] {
            let s = lattice(counts, 0.1);
            let (nx, ny, nz) = counts;
            let quads = 2 * ((ny - 1) * (nz - 1) + (nx - 1) * (nz - 1) + (nx - 1) * (ny - 1));
            assert_eq!(s.surface.len() as u32, 2 * quads, "{counts:?}");
            // The lattice is centred on the origin: every face's normal points away from it. A flat
            // lattice (one layer) has each face twice, once facing each way.
            let flat = nx == 1 || ny == 1 || nz == 1;
            let mut facing = Vec3::ZERO;
            for t in &s.surface {
                let [a, b, c] = t.map(|i| s.positions[i as usize]);
                let normal = (b - a).cross(c - a);
                let centroid = (a + b + c) / 3.0;
                if flat {
                    assert!(normal.dot(centroid).abs() < 1e-6, "{counts:?} {t:?}");
                    facing += normal;
                } else {
                    assert!(normal.dot(centroid) > 1e-6, "{counts:?} {t:?} faces inwards");
                }
            }
            assert!(
                facing.length() < 1e-5,
                "{counts:?}: the two sides do not cancel: {facing}"
            );
        }
    }

    #[test]
    fn cloth_has_two_triangles_per_quad() {
        let s = cloth((3, 4), 0.1);
        assert_eq!(s.positions.len(), 12);
        assert_eq!(s.triangles.len(), 2 * 2 * 3);
    }

    #[test]
    fn obj_keeps_every_vertex_in_file_order_and_resolves_index_forms() {
        let text = "# a comment\nv 0 0 0\nv 2 0 0\nvt 0 0\nv 2 2 0\nv 9 9 9 1.0\nvn 0 0 1\nf 1/1/1 2//1 -2\n";
        let s = obj_mesh(text, 1.0).unwrap();
        assert_eq!(s.positions.len(), 4, "the unreferenced vertex is kept");
        assert_eq!(s.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn obj_errors_name_the_line() {
        assert!(obj_mesh("v 0 0 0\nv 1 0\n", 1.0).unwrap_err().contains("line 2"));
        assert!(obj_mesh("v 0 0 0\nv nan 0 0\n", 1.0).unwrap_err().contains("line 2"));
        assert!(
            obj_mesh("v 0 0 0\nv 1e38 0 0\n", 10.0)
                .unwrap_err()
                .contains("not finite")
        );
        assert!(
            obj_mesh("v 0 0 0\nf 1 2 3\n", 1.0)
                .unwrap_err()
                .contains("line 2: face refers to vertex 2")
        );
        assert!(obj_mesh("v 0 0 0\nf 1 -999999999999999 1\n", 1.0).is_err());
        assert!(obj_mesh("f 1 2\n", 1.0).unwrap_err().contains("at least 3"));
    }

    #[test]
    fn obj_quad_is_triangulated() {
        let s = obj_mesh("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", 2.0).unwrap();
        assert_eq!(s.positions.len(), 4);
        assert_eq!(s.triangles.len(), 2);
        assert_eq!(s.positions[0], Vec3::new(-1.0, -1.0, 0.0));
    }

    #[test]
    fn sphere_points_lie_inside() {
        let s = sphere(0.2, 0.05);
        assert!(s.positions.iter().all(|p| p.length() <= 0.2));
        assert!(s.positions.len() > 100);
    }
}

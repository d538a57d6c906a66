//! Point sets for the scene file's shapes. Each is centred on the origin; the body's `position`
//! moves it.

use glam::Vec3;

/// The points (and triangles, for surfaces) of a shape.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShapePoints {
    /// Point positions.
    pub positions: Vec<Vec3>,
    /// Triangles, for shapes that have a surface.
    pub triangles: Vec<[u32; 3]>,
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
    }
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
    ShapePoints { positions, triangles }
}

/// Parses an OBJ file's text: every object's vertices and triangles (polygons are triangulated),
/// scaled and centred on the vertices' bounding box.
pub fn obj_mesh(text: &str, scale: f32) -> Result<ShapePoints, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ..Default::default()
    };
    let mut reader = std::io::BufReader::new(text.as_bytes());
    let (models, _) = tobj::load_obj_buf(&mut reader, &options, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| format!("not a valid OBJ mesh: {e}"))?;
    let mut shape = ShapePoints::default();
    for model in models {
        let base = shape.positions.len() as u32;
        let mesh = model.mesh;
        shape.positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]) * scale),
        );
        for t in mesh.indices.chunks_exact(3) {
            shape.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    if let Some(bad) = shape
        .triangles
        .iter()
        .flatten()
        .find(|&&i| i as usize >= shape.positions.len())
    {
        return Err(format!(
            "a face refers to vertex {} but the mesh has {}",
            bad + 1,
            shape.positions.len()
        ));
    }
    let (lo, hi) = shape.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    if !shape.positions.is_empty() {
        let centre = (lo + hi) * 0.5;
        for p in &mut shape.positions {
            *p -= centre;
        }
    }
    Ok(shape)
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
    fn cloth_has_two_triangles_per_quad() {
        let s = cloth((3, 4), 0.1);
        assert_eq!(s.positions.len(), 12);
        assert_eq!(s.triangles.len(), 2 * 2 * 3);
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

//! The skin drawn over a body's mass points: the body's surface triangles (a cloth's sheet, a
//! mesh's triangles, a lattice's outer faces) over just the points they use.

use wobble_engine::model::BodyModel;

/// A body's skin: which points are its vertices, and its triangles over those vertices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skin {
    /// Point index (within the body) of each vertex.
    pub vertices: Vec<u32>,
    /// Three vertex indices per triangle.
    pub triangles: Vec<u32>,
}

impl Skin {
    /// The skin of `body`; empty when the body has no surface (a ball of points, a point set),
    /// which is then drawn as points.
    pub fn of(body: &BodyModel) -> Self {
        Self::over(body.point_count(), &body.surface)
    }

    /// The skin of `surface`, triangles over `point_count` points; triangles naming a point out of
    /// range are left out.
    pub fn over(point_count: usize, surface: &[[u32; 3]]) -> Self {
        let mut vertex_of = vec![u32::MAX; point_count];
        let mut skin = Skin::default();
        for triangle in surface {
            if triangle.iter().any(|&i| i as usize >= point_count) {
                continue;
            }
            for &point in triangle {
                let slot = &mut vertex_of[point as usize];
                if *slot == u32::MAX {
                    *slot = skin.vertices.len() as u32;
                    skin.vertices.push(point);
                }
                skin.triangles.push(*slot);
            }
        }
        skin
    }

    /// Whether there is nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wobble_engine::scene::shapes::{lattice, lattice_surface};

    #[test]
    fn a_lattice_skin_uses_only_its_outer_points() {
        let counts = (4, 4, 4);
        let shape = lattice(counts, 0.1);
        let skin = Skin::over(shape.positions.len(), &lattice_surface(counts));
        // 64 points, 8 of them inside.
        assert_eq!(skin.vertices.len(), 64 - 8);
        assert_eq!(skin.triangles.len(), 3 * 6 * 9 * 2);
        assert!(skin.triangles.iter().all(|&v| (v as usize) < skin.vertices.len()));
    }

    #[test]
    fn triangles_out_of_range_are_left_out() {
        let skin = Skin::over(3, &[[0, 1, 2], [0, 1, 7]]);
        assert_eq!(skin.triangles, vec![0, 1, 2]);
        assert_eq!(skin.vertices, vec![0, 1, 2]);
    }
}

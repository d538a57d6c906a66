//! Triangle meshes as colliders: the triangles, their tree (or a heightfield's cells), and how
//! a point meets them.
//!
//! A mesh is met triangle by triangle, each as a convex piece of its own (a two-sided
//! triangle is the triangle thickened by half its mesh's thickness on each side; a one-sided
//! one meets only points in front of it), in the order they are stored in. The tree (or the
//! cells) gives a row of points only the triangles near its path; every other triangle leaves
//! the row alone by the formula itself (the path's box misses the triangle's), so the result is
//! the same as going through every triangle.

mod cells;
mod contact;
mod tree;
mod triangle;

use glam::{Vec2, Vec3};
use thiserror::Error;

use cells::{CellMeeting, HeightCells};
pub(crate) use contact::collide_with_mesh_of;
use tree::Meeting;
pub use tree::TriangleTree;
pub use triangle::Triangle;

use crate::lanes::{self, Real, V3};

/// The most lanes a row has.
pub(super) const MOST_LANES: usize = 32;

/// Which sides of a mesh's triangles meet points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MeshSides {
    /// Both: each triangle is a slab `thickness` metres thick (zero: the triangle itself), so
    /// an open surface such as a bowl, a floor or a terrain is solid from either side.
    Both {
        /// Metres, zero or more.
        thickness: f32,
    },
    /// Only the side the normals point to (corners counter-clockwise seen from there): for a
    /// closed mesh, whose inside is never reached from outside. A point behind a triangle
    /// passes it.
    Front,
}

/// What is wrong with a mesh given as vertices and triangles.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum MeshError {
    /// It has no triangles.
    #[error("the mesh has no triangles")]
    NoTriangles,
    /// A vertex is not finite.
    #[error("vertex {vertex} is not a finite point")]
    NotFinite {
        /// Its index.
        vertex: usize,
    },
    /// A triangle names a vertex that is not there.
    #[error("triangle {triangle} names vertex {index}, but the mesh has {vertices} vertices")]
    NoSuchVertex {
        /// The triangle's index.
        triangle: usize,
        /// The vertex index it names.
        index: u32,
        /// How many vertices there are.
        vertices: usize,
    },
    /// A triangle has no area (its corners on a line or at one place).
    #[error("triangle {triangle} is degenerate: its corners lie on a line (remove it or fix its vertices)")]
    Degenerate {
        /// The triangle's index.
        triangle: usize,
    },
    /// A heightfield's heights do not fill whole rows of at least two cells' corners.
    #[error(
        "a heightfield needs at least 2 rows of `columns` ({columns}) heights, a whole number of rows (it has {heights} heights): a heightfield with no cells has no surface"
    )]
    NotWholeRows {
        /// Heights given.
        heights: usize,
        /// Heights a row.
        columns: usize,
    },
    /// A heightfield's spacing is not a positive, finite number on both axes.
    #[error("a heightfield's spacing ({x}, {z}) must be positive and finite along x and z")]
    BadSpacing {
        /// Metres between columns, along x.
        x: f32,
        /// Metres between rows, along z.
        z: f32,
    },
    /// The thickness is negative or not finite.
    #[error("the thickness {thickness} must be a finite number, zero or more")]
    BadThickness {
        /// The thickness given.
        thickness: f32,
    },
}

/// A mesh collider's shape: its triangles, what finds those near a box (each triangle's box
/// widened by half the thickness), and its sides.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// In the finder's order.
    triangles: Vec<Triangle>,
    /// Each stored triangle's index among the triangles given.
    given_index: Vec<u32>,
    finder: Finder,
    sides: MeshSides,
    /// The box about the frame's origin that holds the mesh with its thickness.
    bounds: (Vec3, Vec3),
}

/// What finds the triangles whose boxes meet a box, in ascending stored order.
#[derive(Clone, Debug, PartialEq)]
enum Finder {
    /// A tree, for triangles in any arrangement (stored in the order of its leaves).
    Tree(TriangleTree),
    /// A heightfield's cells (its triangles stored row by row, two a cell).
    Cells(HeightCells),
}

impl TriangleMesh {
    /// The mesh of `triangles` (indices into `vertices`, counter-clockwise seen from the front)
    /// met on `sides`.
    pub fn new(vertices: &[Vec3], triangles: &[[u32; 3]], sides: MeshSides) -> Result<Self, MeshError> {
        let (built, boxes) = built_triangles(vertices, triangles, sides)?;
        let (tree, order) = TriangleTree::build(&boxes);
        let bounds = tree.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
        Ok(Self {
            triangles: order.iter().map(|&i| built[i as usize]).collect(),
            given_index: order,
            finder: Finder::Tree(tree),
            sides,
            bounds,
        })
    }

    /// The mesh over a grid of `heights` (row by row along x, `columns` a row, rows along z),
    /// `spacing` metres apart, centred on the frame's origin: two triangles a cell, facing +y.
    /// Its cells find the triangles near a point (no tree), and they are stored in the order
    /// given: cell by cell, row by row.
    pub fn heightfield(
        heights: &[f32],
        columns: usize,
        spacing: (f32, f32),
        sides: MeshSides,
    ) -> Result<Self, MeshError> {
        let rows = heights.len().checked_div(columns).unwrap_or(0);
        if columns < 2 || rows < 2 || rows * columns != heights.len() {
            return Err(MeshError::NotWholeRows {
                heights: heights.len(),
                columns,
            });
        }
        if !(spacing.0.is_finite() && spacing.0 > 0.0 && spacing.1.is_finite() && spacing.1 > 0.0) {
            return Err(MeshError::BadSpacing {
                x: spacing.0,
                z: spacing.1,
            });
        }
        let centre = Vec3::new((columns - 1) as f32 * spacing.0, 0.0, (rows - 1) as f32 * spacing.1) * 0.5;
        let vertices: Vec<Vec3> = (0..rows * columns)
            .map(|i| {
                let (x, z) = ((i % columns) as f32, (i / columns) as f32);
                Vec3::new(x * spacing.0, heights[i], z * spacing.1) - centre
            })
            .collect();
        let mut triangles = Vec::with_capacity(2 * (rows - 1) * (columns - 1));
        for z in 0..rows - 1 {
            for x in 0..columns - 1 {
                let corner = |dx: usize, dz: usize| ((z + dz) * columns + x + dx) as u32;
                triangles.push([corner(0, 0), corner(0, 1), corner(1, 0)]);
                triangles.push([corner(1, 0), corner(0, 1), corner(1, 1)]);
            }
        }
        let (built, boxes) = built_triangles(&vertices, &triangles, sides)?;
        let cells = HeightCells::new(
            heights,
            Vec2::new(-centre.x, -centre.z),
            Vec2::new(spacing.0, spacing.1),
            [(columns - 1) as u32, (rows - 1) as u32],
            sides.half_thickness(),
            &boxes,
        );
        Ok(Self {
            triangles: built,
            given_index: (0..triangles.len() as u32).collect(),
            bounds: cells.bounds(),
            finder: Finder::Cells(cells),
            sides,
        })
    }

    /// The heights, columns a row and spacing a heightfield was built from
    /// ([`Self::heightfield`]); `None` for a mesh of plain triangles.
    pub fn as_heightfield(&self) -> Option<(&[f32], usize, (f32, f32))> {
        match &self.finder {
            Finder::Tree(_) => None,
            Finder::Cells(cells) => Some(cells.grid()),
        }
    }

    /// The triangles, in the order of what finds them: a tree's leaves, or a heightfield's
    /// cells row by row.
    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    /// The box of the stored triangle `t` widened by half the mesh's thickness on every side.
    #[inline(always)]
    pub(crate) fn triangle_box(&self, t: usize) -> (Vec3, Vec3) {
        match &self.finder {
            Finder::Tree(tree) => tree.triangle_box(t),
            Finder::Cells(cells) => cells.triangle_box(t),
        }
    }

    /// The stored triangles whose boxes (widened by half the thickness) meet `lo..=hi`, in
    /// ascending order, from triangle `first` on.
    #[inline(always)]
    pub(crate) fn meeting(&self, lo: Vec3, hi: Vec3, first: u32) -> MeshMeeting<'_> {
        match &self.finder {
            Finder::Tree(tree) => MeshMeeting::Tree(tree.meeting(lo, hi, first)),
            Finder::Cells(cells) => MeshMeeting::Cells(cells.meeting(lo, hi, first)),
        }
    }

    /// Index among the triangles given of the stored triangle `t`.
    pub fn given_index(&self, t: usize) -> usize {
        self.given_index[t] as usize
    }

    /// The triangles in the order they were given, each with three corners of its own: a mesh
    /// built from them ([`Self::new`]) has this one's triangles (a heightfield's then found by a
    /// tree, in another order: [`Self::as_heightfield`] gives what rebuilds it as it is).
    pub fn vertices_and_triangles(&self) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut given = vec![0; self.triangles.len()];
        for (stored, &index) in self.given_index.iter().enumerate() {
            given[index as usize] = stored;
        }
        let vertices = given
            .iter()
            .flat_map(|&t| {
                let t = &self.triangles[t];
                [t.a, t.b, t.c]
            })
            .collect();
        let triangles = (0..given.len() as u32).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
        (vertices, triangles)
    }

    /// The sides that meet points.
    pub fn sides(&self) -> MeshSides {
        self.sides
    }

    /// The lowest and highest corner of the box about the frame's origin that holds the mesh
    /// with its thickness.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.bounds
    }

    /// The tree over the triangles; `None` for a heightfield, whose cells find them.
    pub fn tree(&self) -> Option<&TriangleTree> {
        match &self.finder {
            Finder::Tree(tree) => Some(tree),
            Finder::Cells(_) => None,
        }
    }

    /// The distance from the mesh's surface to `p` (in the mesh's frame; negative inside a
    /// two-sided mesh's thickness) and the outward normal there: the nearest triangle's (the
    /// first in the stored order among equally near ones). Points behind a one-sided triangle are
    /// not inside it: they are as far as from its front. Each lane's nearest triangle is found
    /// through the tree or the cells ([`Self::nearest_surface`]), with the answer of going
    /// through every triangle.
    pub fn surface_of<R: Real>(&self, p: V3<R>) -> (R, V3<R>) {
        assert!(R::LANES <= MOST_LANES, "a row has at most {MOST_LANES} lanes");
        let mut point = [[0.0f32; MOST_LANES]; 3];
        for (column, row) in point.iter_mut().zip([p.x, p.y, p.z]) {
            row.store(column, 0);
        }
        let mut surface = [[0.0f32; MOST_LANES]; 4];
        for lane in 0..R::LANES {
            let (distance, normal) = self.nearest_surface(Vec3::new(point[0][lane], point[1][lane], point[2][lane]));
            for (column, value) in surface.iter_mut().zip([distance, normal.x, normal.y, normal.z]) {
                column[lane] = value;
            }
        }
        let [distance, x, y, z] = &surface;
        (
            R::load(distance, 0),
            V3::new(R::load(x, 0), R::load(y, 0), R::load(z, 0)),
        )
    }

    /// [`Self::surface_of`] for one point: the triangles whose boxes meet a cube about `p` (at
    /// first a triangle's size, or the distance to the mesh's bounds), the cube wider each time
    /// (twice, or just wide enough to hold the nearest triangle found) until it holds a triangle
    /// nearer than its half side (no triangle outside it is as near) or the whole mesh. A point
    /// near the surface meets a few triangles, one off the mesh's edge those within its distance
    /// of the edge. A point that is not finite goes through every triangle.
    pub fn nearest_surface(&self, p: Vec3) -> (f32, Vec3) {
        let every = || self.nearest_of(p, 0..self.triangles.len() as u32);
        if !p.is_finite() {
            return every();
        }
        let (lo, hi) = self.bounds;
        // About a triangle's size to start with, or the distance to the mesh's bounds (no
        // triangle is nearer), and never below the rounding at `p`.
        let size = (hi - lo).max_element() / (self.triangles.len() as f32).sqrt();
        let to_bounds = (lo - p).max(p - hi).max(Vec3::ZERO).length();
        let rounding = 64.0 * f32::EPSILON * (p.abs().max_element() + lo.abs().max(hi.abs()).max_element());
        let mut half = size.max(to_bounds).max(rounding).max(f32::MIN_POSITIVE);
        loop {
            let (query_lo, query_hi) = (p - Vec3::splat(half), p + Vec3::splat(half));
            let nearest = self.nearest_of(p, self.meeting(query_lo, query_hi, 0));
            let holds_all = query_lo.cmple(lo).all() && query_hi.cmpge(hi).all();
            // A triangle the cube leaves out (its box widened by the half thickness) lies
            // farther than `half` plus the half thickness on some axis, so its distance is
            // greater than `half`, less the rounding.
            let slack = 1e-4 * half + 2.0 * rounding + 8.0 * f32::EPSILON * self.sides.half_thickness();
            let surely_nearer = half - slack;
            if holds_all || nearest.0 < surely_nearer {
                return nearest;
            }
            if !half.is_finite() {
                return every();
            }
            // A cube wide enough to hold the nearest found is the last one needed; before a
            // triangle is found, twice as wide.
            half = if nearest.0.is_finite() {
                (half * 2.0).min((nearest.0 + 2.0 * slack) * 1.01)
            } else {
                half * 2.0
            };
        }
    }

    /// The surface of the nearest of `triangles` (ascending stored indices) to `p`: the first
    /// of equally near ones; an infinite distance and `+y` for none.
    fn nearest_of(&self, p: Vec3, triangles: impl Iterator<Item = u32>) -> (f32, Vec3) {
        let mut nearest = (f32::INFINITY, Vec3::Y);
        for t in triangles {
            let (distance, normal) = self.triangle_surface::<f32>(&self.triangles[t as usize], p.into());
            if distance < nearest.0 {
                nearest = (distance, normal.into());
            }
        }
        nearest
    }

    /// The distance from `triangle`'s surface to `p` and the outward normal, as its mesh's
    /// sides make it.
    #[inline(always)]
    fn triangle_surface<R: Real>(&self, triangle: &Triangle, p: V3<R>) -> (R, V3<R>) {
        let offset = p - triangle.closest_point(p);
        let length = offset.dot(offset).sqrt();
        let zero = R::splat(0.0);
        // On the triangle the normal is the face's, on the side the point is.
        let side = R::select(triangle.height_of(p).lt(zero), R::splat(-1.0), R::splat(1.0));
        let on = length.le(zero);
        let safe = R::select(on, R::splat(1.0), length);
        let normal = V3::select(
            on,
            V3::splat(triangle.normal).scale(side),
            offset.scale(R::splat(1.0) / safe),
        );
        (length - R::splat(self.sides.half_thickness()), normal)
    }
}

/// `triangles` (indices into `vertices`) built, in the order given, with their boxes widened
/// by half the thickness of `sides`; what is wrong with them, in the order [`TriangleMesh::new`]
/// checks it (the thickness first).
#[allow(clippy::type_complexity)]
fn built_triangles(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    sides: MeshSides,
) -> Result<(Vec<Triangle>, Vec<(Vec3, Vec3)>), MeshError> {
    if let MeshSides::Both { thickness } = sides
        && !(thickness.is_finite() && thickness >= 0.0)
    {
        return Err(MeshError::BadThickness { thickness });
    }
    if triangles.is_empty() {
        return Err(MeshError::NoTriangles);
    }
    if let Some(vertex) = vertices.iter().position(|v| !v.is_finite()) {
        return Err(MeshError::NotFinite { vertex });
    }
    let mut built = Vec::with_capacity(triangles.len());
    for (triangle, corners) in triangles.iter().enumerate() {
        let corner = |k: usize| {
            vertices
                .get(corners[k] as usize)
                .copied()
                .ok_or(MeshError::NoSuchVertex {
                    triangle,
                    index: corners[k],
                    vertices: vertices.len(),
                })
        };
        let (a, b, c) = (corner(0)?, corner(1)?, corner(2)?);
        built.push(Triangle::new(a, b, c).ok_or(MeshError::Degenerate { triangle })?);
    }
    let half = Vec3::splat(sides.half_thickness());
    let boxes = built
        .iter()
        .map(|t| {
            let (lo, hi) = t.bounds();
            (lo - half, hi + half)
        })
        .collect();
    Ok((built, boxes))
}

/// The walk of [`TriangleMesh::meeting`]. It lives on the stack for one walk, so the tree's
/// larger variant (its stack of nodes) is kept inline rather than allocated each walk.
#[allow(clippy::large_enum_variant)]
pub(crate) enum MeshMeeting<'a> {
    /// A tree's walk.
    Tree(Meeting<'a>),
    /// A heightfield's cells, row by row.
    Cells(CellMeeting<'a>),
}

impl Iterator for MeshMeeting<'_> {
    type Item = u32;

    #[inline(always)]
    fn next(&mut self) -> Option<u32> {
        match self {
            MeshMeeting::Tree(meeting) => meeting.next(),
            MeshMeeting::Cells(meeting) => meeting.next(),
        }
    }
}

impl MeshSides {
    /// Half the thickness of a two-sided mesh; zero for a one-sided one.
    pub fn half_thickness(self) -> f32 {
        match self {
            MeshSides::Both { thickness } => 0.5 * thickness,
            MeshSides::Front => 0.0,
        }
    }
}

/// The lanes in front of `triangle` (on or in front of its plane).
#[inline(always)]
fn in_front<R: Real>(triangle: &Triangle, p: V3<R>) -> R::Mask {
    triangle.height_of(p).ge(R::splat(0.0))
}

/// Every lane, or those in front of `triangle` for a one-sided mesh.
#[inline(always)]
fn facing<R: Real>(sides: MeshSides, triangle: &Triangle, p: V3<R>) -> R::Mask {
    match sides {
        MeshSides::Both { .. } => lanes::every_lane::<R>(),
        MeshSides::Front => in_front(triangle, p),
    }
}

#[cfg(test)]
mod tests;

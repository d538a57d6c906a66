//! The CPU renderer: the scene the GPU renderer draws (each body's skin with its smooth normals
//! from the same mesh code, a sphere per point of bodies without a skin, every scene box with the
//! ground), seen through the same camera and lit by the same lights, drawn without a graphics
//! adapter.
//!
//! A frame is drawn in three phases: the geometry (skins re-meshed from the state, boxes moved
//! to the clock), the rasterisation (every triangle into a z-buffer of 4 samples per pixel, the
//! sample count of the GPU path's MSAA), and the resolve (each pixel's visible surfaces shaded
//! once each and averaged in linear light, then encoded as sRGB).

mod raster;
mod shade;

use std::time::Instant;

use bevy::mesh::{Indices, Mesh, VertexAttributeValues};
use bevy::prelude::{Mat3, Mat4, Vec2, Vec3};
use wobble_engine::collision::{SceneCollider, SceneShapeCollider};

use self::raster::{Corner, NO_TRIANGLE, Projector, SampleBuffer, ScreenTriangle, Sides};
use self::shade::{Lighting, Material, SrgbEncoder, srgb_to_linear};
use super::{CameraPose, Canvas, RenderError};
use crate::plugin::{WobbleScene, WobbleSimulation, skin_mesh};
use crate::scenery::{
    BACKGROUND_SRGB, BODY_ROUGHNESS, BOX_COLOUR_SRGB, BOX_ROUGHNESS, body_colour_srgb, box_mesh, point_sphere_mesh,
    point_sphere_radius, shape_mesh,
};
use crate::skin::Skin;

/// Samples per pixel along each axis: 2 x 2 = 4 per pixel.
const SAMPLES_PER_SIDE: usize = 2;

/// Triangles as flat lists: corners' positions and normals, three indices per triangle.
#[derive(Clone, Debug, Default)]
struct Geometry {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    indices: Vec<u32>,
}

impl Geometry {
    /// A Bevy mesh's positions, normals and triangles (empty where it lacks one of them).
    fn of(mesh: &Mesh) -> Self {
        let vectors = |attribute| match mesh.attribute(attribute) {
            Some(VertexAttributeValues::Float32x3(v)) => v.iter().map(|&p| Vec3::from_array(p)).collect(),
            _ => Vec::new(),
        };
        let (positions, normals): (Vec<Vec3>, Vec<Vec3>) =
            (vectors(Mesh::ATTRIBUTE_POSITION), vectors(Mesh::ATTRIBUTE_NORMAL));
        let indices: Vec<u32> = match mesh.indices() {
            Some(Indices::U16(i)) => i.iter().map(|&i| u32::from(i)).collect(),
            Some(Indices::U32(i)) => i.clone(),
            None => Vec::new(),
        };
        if positions.len() != normals.len() || indices.iter().any(|&i| i as usize >= positions.len()) {
            return Self::default();
        }
        Self {
            positions,
            normals,
            indices,
        }
    }
}

/// How a body is drawn.
enum BodyVisual {
    /// Its skin over the points.
    Skin(Skin),
    /// A sphere at every point (bodies without a surface).
    Spheres(Geometry),
}

/// The CPU renderer's scene and buffers.
pub(super) struct CpuCanvas {
    simulation: WobbleSimulation,
    bodies: Vec<BodyVisual>,
    colliders: Vec<(SceneCollider, Geometry)>,
    shaped_colliders: Vec<(SceneShapeCollider, Geometry)>,
    materials: Vec<Material>,
    lighting: Lighting,
    /// The clear colour, linear: what uncovered samples show.
    background: Vec3,
    encoder: SrgbEncoder,
    width: u32,
    height: u32,
    samples: SampleBuffer,
    triangles: Vec<ScreenTriangle>,
}

impl CpuCanvas {
    /// Builds the simulation and the scene's visuals.
    pub(super) fn new(scene: WobbleScene, width: u32, height: u32) -> Result<Self, RenderError> {
        let simulation = WobbleSimulation::new(&scene).ok_or(RenderError::Architecture(scene.arch))?;
        let mut materials: Vec<Material> = (0..scene.model.bodies.len())
            .map(|b| Material::from_srgb(body_colour_srgb(b), BODY_ROUGHNESS))
            .collect();
        materials.push(Material::from_srgb(BOX_COLOUR_SRGB, BOX_ROUGHNESS));
        let bodies = scene
            .model
            .bodies
            .iter()
            .map(|body| {
                let skin = Skin::of(body);
                if skin.is_empty() {
                    BodyVisual::Spheres(Geometry::of(&point_sphere_mesh(point_sphere_radius(body, true))))
                } else {
                    BodyVisual::Skin(skin)
                }
            })
            .collect();
        let colliders = scene
            .model
            .colliders
            .iter()
            .map(|c| (c.clone(), Geometry::of(&box_mesh(c.half_extents))))
            .collect();
        let shaped_colliders = scene
            .model
            .shaped_colliders
            .iter()
            .map(|c| (c.clone(), Geometry::of(&shape_mesh(&c.shape))))
            .collect();
        let side = SAMPLES_PER_SIDE;
        Ok(Self {
            simulation,
            bodies,
            colliders,
            shaped_colliders,
            materials,
            lighting: Lighting::scene(),
            background: Vec3::from_array(BACKGROUND_SRGB.map(srgb_to_linear)),
            encoder: SrgbEncoder::new(),
            width,
            height,
            samples: SampleBuffer::new(width as usize * side, height as usize * side),
            triangles: Vec::new(),
        })
    }

    /// Phase 1: every triangle of the scene as it stands now, projected and clipped into
    /// `self.triangles`.
    fn gather_triangles(&mut self, clip_from_world: Mat4) {
        let projector = Projector::new(self.samples.width as u32, self.samples.height as u32);
        self.triangles.clear();
        let state = self.simulation.state();
        let time = self.simulation.with(|sim| sim.time()) as f32;
        let triangles = &mut self.triangles;
        // Each geometry turned by `axes` and moved by `offset` into the world.
        let mut push = |g: &Geometry, axes: Mat3, offset: Vec3, sides: Sides, material: usize| {
            for t in g.indices.chunks_exact(3) {
                let corner = |i: u32| {
                    let world = axes * g.positions[i as usize] + offset;
                    Corner {
                        clip: clip_from_world * world.extend(1.0),
                        world,
                        normal: axes * g.normals[i as usize],
                    }
                };
                projector.push(
                    [corner(t[0]), corner(t[1]), corner(t[2])],
                    sides,
                    material as u32,
                    triangles,
                );
            }
        };
        for (b, (visual, body)) in self.bodies.iter().zip(&state.bodies).enumerate() {
            let positions: Vec<Vec3> = body.positions.iter().map(|&p| Vec3::from_array(p)).collect();
            match visual {
                BodyVisual::Skin(skin) => push(
                    &Geometry::of(&skin_mesh(skin, &positions)),
                    Mat3::IDENTITY,
                    Vec3::ZERO,
                    Sides::Both,
                    b,
                ),
                BodyVisual::Spheres(sphere) => {
                    for &p in &positions {
                        push(sphere, Mat3::IDENTITY, p, Sides::Both, b);
                    }
                }
            }
        }
        let box_material = self.materials.len() - 1;
        for (collider, geometry) in &self.colliders {
            push(
                geometry,
                Mat3::IDENTITY,
                collider.at_time(time).center,
                Sides::Front,
                box_material,
            );
        }
        for (collider, geometry) in &self.shaped_colliders {
            let pose = collider.shape_pose_at(time);
            push(
                geometry,
                Mat3::from_quat(pose.rotation),
                pose.position,
                Sides::Front,
                box_material,
            );
        }
    }

    /// Phase 3: each pixel's colour from its samples. Each visible triangle is shaded once, at
    /// its first sample in the pixel, and weighted by the samples it covers; uncovered samples
    /// show the background. The average is taken in linear light.
    fn resolve(&self, eye: Vec3) -> Vec<u8> {
        let width = self.width as usize;
        let mut image = vec![255u8; width * self.height as usize * 4];
        // Rows dealt out in turn to one thread per core, started for this frame and ended with it,
        // so no thread waits beside the simulation's own workers between frames.
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let mut shares: Vec<Vec<(usize, &mut [u8])>> = (0..threads).map(|_| Vec::new()).collect();
        for (y, row) in image.chunks_exact_mut(width * 4).enumerate() {
            shares[y % threads].push((y, row));
        }
        std::thread::scope(|scope| {
            let mut shares = shares.into_iter();
            let own = shares.next().unwrap_or_default();
            for share in shares {
                scope.spawn(move || share.into_iter().for_each(|(y, row)| self.resolve_row(y, row, eye)));
            }
            own.into_iter().for_each(|(y, row)| self.resolve_row(y, row, eye));
        });
        image
    }

    /// One row of [`Self::resolve`].
    fn resolve_row(&self, y: usize, row: &mut [u8], eye: Vec3) {
        let side = SAMPLES_PER_SIDE;
        let weight = 1.0 / (side * side) as f32;
        for (x, pixel) in row.chunks_exact_mut(4).enumerate() {
            let mut seen: [(u32, u32, Vec2); 4] = [(NO_TRIANGLE, 0, Vec2::ZERO); 4];
            let mut distinct = 0;
            for sy in 0..side {
                for sx in 0..side {
                    let (px, py) = (x * side + sx, y * side + sy);
                    let id = self.samples.triangle[py * self.samples.width + px];
                    let at = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                    match seen[..distinct].iter_mut().find(|s| s.0 == id) {
                        Some(s) => s.1 += 1,
                        None => {
                            seen[distinct] = (id, 1, at);
                            distinct += 1;
                        }
                    }
                }
            }
            let mut colour = Vec3::ZERO;
            for &(id, count, at) in &seen[..distinct] {
                let shaded = if id == NO_TRIANGLE {
                    self.background
                } else {
                    let triangle = &self.triangles[id as usize];
                    let surface = triangle.surface_at(at);
                    let material = &self.materials[triangle.material as usize];
                    self.lighting.shade(material, surface.position, surface.normal, eye)
                };
                colour += shaded * (count as f32 * weight);
            }
            pixel[..3].copy_from_slice(&colour.to_array().map(|c| self.encoder.encode(c)));
        }
    }
}

impl Canvas for CpuCanvas {
    fn simulation(&mut self) -> &mut WobbleSimulation {
        &mut self.simulation
    }

    fn draw(&mut self, camera: CameraPose, _frame: u32) -> Result<(Vec<u8>, f64), RenderError> {
        let started = Instant::now();
        self.gather_triangles(camera.clip_from_world(self.width as f32 / self.height as f32));
        let remesh = started.elapsed().as_secs_f64();
        self.samples.clear();
        for (i, triangle) in self.triangles.iter().enumerate() {
            self.samples.fill(triangle, i as u32);
        }
        Ok((self.resolve(camera.eye), remesh))
    }
}

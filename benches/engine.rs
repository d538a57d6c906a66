//! Micro-benchmarks of the engine's hot kernels: neighbour search, spring-graph rebuild, one
//! whole frame of every architecture on the same scenes (fixed springs and springs rebuilt every
//! frame), and the distance from a large mesh's surface. Run with `cargo bench -p wobble-engine`;
//! one group with `cargo bench -p wobble-engine -- frame`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use wobble_engine::architectures::Arch;
use wobble_engine::collision::{MeshSides, TriangleMesh};
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::scene::{SceneOrigin, load_scene};
use wobble_engine::topology::{NeighbourQuery, RestLength, SearchScratch, SpringRule, Topology, build_springs};

fn lattice(n: usize, h: f32) -> Vec<Vec3> {
    let mut v = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                v.push(Vec3::new(x as f32, y as f32, z as f32) * h);
            }
        }
    }
    v
}

fn neighbour_search(c: &mut Criterion) {
    let points = lattice(20, 0.05);
    let mut group = c.benchmark_group("neighbour_search_8000_points");
    for k in [8, 24, 48] {
        let query = NeighbourQuery::Nearest(k);
        group.bench_with_input(BenchmarkId::new("k_nearest", k), &query, |b, q| {
            let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
            // Each point's reach from the search before, as a body rebuilt every frame keeps it.
            let mut reach = vec![0.0; points.len()];
            b.iter(|| {
                let grid = q.build_grid(&points);
                let mut total = 0;
                for (i, reach) in reach.iter_mut().enumerate() {
                    *reach = q.picks(&grid, &points, i, *reach, &mut out, &mut scratch);
                    total += out.len();
                }
                black_box(total)
            });
        });
    }
    group.finish();
}

fn spring_rebuild(c: &mut Criterion) {
    let points = lattice(20, 0.05);
    let rule = SpringRule {
        stiffness: 100.0,
        rest_length: RestLength::Initial,
        weaken_by_degree: false,
    };
    c.bench_function("build_springs_fixed_radius_8000_points", |b| {
        b.iter(|| {
            black_box(build_springs(
                &points,
                &[],
                &Topology::FixedRadius { radius: 0.087 },
                rule,
                None,
            ))
        })
    });
}

/// One frame (10 substeps) of each architecture: `large_body` has fixed springs (the
/// dissertation's Figure 5-3 case), `nearest_update` rebuilds them every frame (Figure 5-1).
fn frame(c: &mut Criterion) {
    for scene in ["large_body", "nearest_update"] {
        let loaded = load_scene(&SceneOrigin::builtin(scene).unwrap()).unwrap();
        let mut group = c.benchmark_group(format!("frame_{scene}"));
        group.sample_size(20);
        for arch in Arch::ALL {
            let mut sim = arch.build(&loaded.model, SimulationOptions::default());
            group.bench_function(arch.name(), |b| b.iter(|| black_box(sim.step_frame().unwrap())));
        }
        group.finish();
    }
}

/// The distance from the surface of the mesh workload's terrain (`bench collisions --mesh`:
/// 100,352 triangles on 6 m, as a heightfield and as plain triangles in a tree) for 100 points
/// over it and 100 points a metre or more off its edge, against every triangle's closest point
/// one by one (what a mesh without a tree or cells would cost).
fn mesh_surface(c: &mut Criterion) {
    let columns = 225;
    let spacing = 6.0 / (columns - 1) as f32;
    let heights: Vec<f32> = (0..columns * columns)
        .map(|i| {
            let (x, z) = ((i % columns) as f32 * spacing, (i / columns) as f32 * spacing);
            0.015 * ((7.0 * x).sin() + (5.0 * z + 1.0).cos())
        })
        .collect();
    let sides = MeshSides::Both { thickness: 0.002 };
    let field = TriangleMesh::heightfield(&heights, columns, (spacing, spacing), sides).unwrap();
    let (vertices, triangles) = field.vertices_and_triangles();
    let tree = TriangleMesh::new(&vertices, &triangles, sides).unwrap();
    let over: Vec<Vec3> = (0..100)
        .map(|i| {
            Vec3::new(
                (i % 10) as f32 * 0.55 - 2.7,
                0.02 + 0.002 * (i % 7) as f32,
                (i / 10) as f32 * 0.55 - 2.7,
            )
        })
        .collect();
    let off: Vec<Vec3> = over.iter().map(|p| *p + Vec3::new(5.7, 0.5, 0.0)).collect();
    let mut group = c.benchmark_group("mesh_surface_100_points");
    group.sample_size(10);
    for (finder, mesh) in [("heightfield", &field), ("tree", &tree)] {
        for (place, points) in [("over", &over), ("off", &off)] {
            group.bench_function(format!("{finder}_{place}"), |b| {
                b.iter(|| points.iter().map(|&p| mesh.nearest_surface(p).0).sum::<f32>())
            });
        }
    }
    group.bench_function("every_triangle_over", |b| {
        b.iter(|| {
            (over.iter())
                .map(|&p| {
                    (field.triangles().iter())
                        .map(|t| (p - Vec3::from(t.closest_point::<f32>(p.into()))).length())
                        .fold(f32::INFINITY, f32::min)
                })
                .sum::<f32>()
        })
    });
    group.finish();
}

criterion_group!(benches, neighbour_search, spring_rebuild, frame, mesh_surface);
criterion_main!(benches);

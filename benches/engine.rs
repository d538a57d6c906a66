//! Micro-benchmarks of the engine's hot kernels: neighbour search, spring-graph rebuild, and one
//! whole frame of every architecture on the same scenes (fixed springs and springs rebuilt every
//! frame). Run with `cargo bench -p wobble-engine`; one group with `cargo bench -p wobble-engine -- frame`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use wobble_engine::architectures::Arch;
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

criterion_group!(benches, neighbour_search, spring_rebuild, frame);
criterion_main!(benches);

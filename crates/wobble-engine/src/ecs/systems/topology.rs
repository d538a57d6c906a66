//! Topology systems: rebuild the springs of closest-points and nearest-neighbour bodies once
//! per frame (the dissertation's NeighboursSystem).

use bevy_ecs::batching::BatchingStrategy;
use bevy_ecs::prelude::*;

use crate::ecs::components::{BodyMember, NeighbourPicks, Position, SoftBody, Spring, Springs};
use crate::ecs::resources::DynamicTopology;
use crate::parallel::OneThread;
use crate::topology::{Picks, SearchScratch, SpringGraph};

/// Gathers the positions of every dynamic body into its scratch and rebuilds its grid.
pub fn collect_dynamic_bodies(
    mut topology: ResMut<DynamicTopology>,
    bodies: Query<&SoftBody>,
    positions: Query<&Position>,
) {
    for body in &bodies {
        let frame = &mut topology.0[body.index as usize];
        let Some(query) = frame.query else { continue };
        frame.positions.clear();
        frame.positions.extend(
            body.points
                .iter()
                .map(|&e| positions.get(e).map(|p| p.0).unwrap_or_default()),
        );
        frame.grid.rebuild(&frame.positions, query.cell_size(&frame.positions));
    }
}

/// Fewest neighbour queries per parallel task.
const NEIGHBOUR_QUERIES_PER_TASK: usize = 64;

/// Each point picks its neighbours, in parallel (reads the grid, writes only its own picks).
pub fn pick_neighbours(topology: Res<DynamicTopology>, mut points: Query<(&BodyMember, &mut NeighbourPicks)>) {
    let topology = &*topology;
    // A neighbour query costs microseconds, so even small bodies are worth spreading out.
    points
        .par_iter_mut()
        .batching_strategy(BatchingStrategy::new().min_batch_size(NEIGHBOUR_QUERIES_PER_TASK))
        .for_each_init(SearchScratch::default, |scratch, (member, mut picks)| {
            let frame = &topology.0[member.body_index as usize];
            if let Some(query) = frame.query {
                let picks = &mut *picks;
                picks.reach = query.picks(
                    &frame.grid,
                    &frame.positions,
                    member.index as usize,
                    picks.reach,
                    &mut picks.picked,
                    scratch,
                );
            }
        });
}

/// Turns the picks of each dynamic body into its new symmetric spring graph. Surviving springs
/// keep their rest length (see [`SpringGraph::from_pairs`]).
pub fn link_picked_springs(
    mut topology: ResMut<DynamicTopology>,
    bodies: Query<&SoftBody>,
    picks: Query<&NeighbourPicks>,
) {
    let mut lists = Picks::default();
    for body in &bodies {
        let frame = &mut topology.0[body.index as usize];
        if frame.query.is_none() {
            continue;
        }
        lists.clear();
        for &e in &body.points {
            lists.push_list(picks.get(e).map_or(&[][..], |p| &p.picked));
        }
        let graph = SpringGraph::from_picks(
            &frame.positions,
            &lists,
            body.settings.spring_rule(),
            Some(&frame.graph),
            &OneThread,
        );
        frame.graph = graph;
        frame.entities.clone_from(&body.points);
    }
}

/// Writes each point's new springs into its [`Springs`] component, in parallel.
pub fn write_picked_springs(
    topology: Res<DynamicTopology>,
    mut points: Query<(&BodyMember, &mut Springs), With<NeighbourPicks>>,
) {
    let topology = &*topology;
    for_each_point!(points, |(member, mut springs)| {
        let frame = &topology.0[member.body_index as usize];
        springs.0.clear();
        springs
            .0
            .extend(frame.graph.springs_of(member.index as usize).iter().map(|l| Spring {
                other: frame.entities[l.other as usize],
                rest: l.rest,
                stiffness: l.stiffness,
            }));
    });
}

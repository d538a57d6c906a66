//! The packed architecture's collision stage: soft-soft contact between bodies, then each body's
//! points through the scene's boxes and shaped colliders (those its layers meet), a body's
//! points in pieces the crew shares.

use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

use bevy_ecs::prelude::*;

use super::{Masses, PackedBody, Positions, Radii, Velocities};
use crate::collision::{
    BROAD_PHASE_FROM_BOXES, BoxCollider, BoxGrid, ColliderFilter, ContactBody, ContactRecorder, LocalTally,
    ShapeCollider, ShapeGrid, collide_points_with_scene, collide_points_with_shapes,
};
use crate::ecs::resources::{ColliderPoses, ContactCounters, ContactReports, ShapePoses, SoftContactsOfStep};
use crate::model::{BodySettings, SceneModel, SimulationConfig};
use crate::parallel::{Crew, DisjointColumns, PARALLEL_THRESHOLD, for_each_item};

/// Points per piece in [`for_each_piece`]: a multiple of the widest vector, small enough that
/// members balance uneven work, large enough that taking a piece costs little.
const POINTS_PER_PIECE: usize = 1024;

/// Runs `update(first, piece)` over `K` arrays of equal length cut into pieces of
/// [`POINTS_PER_PIECE`], the crew's members taking the next piece as they finish one, and returns
/// the sum of what it returned: for stages whose work per point is uneven (contacts are where
/// bodies meet), where one chunk per member would leave the others waiting. Each point's update
/// must depend on its own piece only, so which member takes a piece changes nothing.
fn for_each_piece<T: Send, const K: usize>(
    crew: &Crew,
    columns: [&mut [T]; K],
    update: impl Fn(usize, [&mut [T]; K]) -> u32 + Sync,
) -> u32 {
    let len = columns[0].len();
    if len < PARALLEL_THRESHOLD || crew.members() < 2 {
        return update(0, columns);
    }
    let columns = DisjointColumns::new(columns);
    let (next, sum) = (AtomicUsize::new(0), AtomicU32::new(0));
    crew.run(&|_| {
        let mut own = 0;
        loop {
            let first = next.fetch_add(1, Ordering::Relaxed) * POINTS_PER_PIECE;
            if first >= len {
                break;
            }
            // SAFETY: the counter hands each piece out once; pieces do not overlap.
            let piece = unsafe { columns.cut(first..first + POINTS_PER_PIECE) };
            own += update(first, piece);
        }
        sum.fetch_add(own, Ordering::Relaxed);
    });
    sum.into_inner()
}

/// Takes the soft-soft snapshot of every colliding body, in scene order, and finds the
/// contacts: the bodies' columns are what the stage reads.
pub(super) fn snapshot_packed_contacts(
    config: Res<SimulationConfig>,
    crew: Res<Crew>,
    mut snapshot: ResMut<SoftContactsOfStep>,
    bodies: Query<(&PackedBody, &Positions, &Velocities, &Radii, &Masses)>,
) {
    if !config.soft_contacts {
        return;
    }
    let mut collected: Vec<ContactBody> = bodies
        .iter()
        .filter(|(body, ..)| body.settings.collides_with_bodies)
        .map(|(body, p, v, r, m)| ContactBody {
            index: body.index,
            first_id: body.first_id,
            friction: body.settings.friction,
            positions: p.0.real(),
            velocities: v.0.real(),
            radii: &r.0,
            inverse_masses: &m.inverse[m.padding..m.padding + r.0.len()],
        })
        .collect();
    collected.sort_by_key(|body| body.index);
    snapshot.0.rebuild(&collected, &*crew);
}

/// Applies the soft-soft responses: each computed from the snapshot (which holds the state
/// before any of them) and added to its body's point, in pieces the crew shares.
pub(super) fn resolve_packed_contacts(
    config: Res<SimulationConfig>,
    crew: Res<Crew>,
    snapshot: Res<SoftContactsOfStep>,
    counters: Res<ContactCounters>,
    mut bodies: Query<(&PackedBody, &mut Positions, &mut Velocities)>,
) {
    if !config.soft_contacts || snapshot.0.is_empty() {
        return;
    }
    let contacts = &snapshot.0;
    let ids = contacts.ids();
    let mut bodies: Vec<_> = bodies
        .iter_mut()
        .filter(|(body, ..)| body.settings.collides_with_bodies)
        .collect();
    // Each body's snapshot points in pieces, each with the range of the body's columns that
    // holds its points (the ids ascend, so the ranges of one body's pieces do not overlap).
    let mut pieces = Vec::new();
    for (body, positions, velocities) in &mut bodies {
        let (first, end) = (body.first_id, body.first_id + positions.0.len() as u32);
        let range = ids.partition_point(|&id| id < first)..ids.partition_point(|&id| id < end);
        let [px, py, pz] = positions.0.real_mut();
        let [vx, vy, vz] = velocities.0.real_mut();
        let (mut rest, mut taken) = ([px, py, pz, vx, vy, vz], 0);
        for start in range.clone().step_by(POINTS_PER_PIECE) {
            let snapshot_points = start..(start + POINTS_PER_PIECE).min(range.end);
            let lowest = (ids[start] - first) as usize;
            let past_highest = (ids[snapshot_points.end - 1] - first) as usize + 1;
            let mut own: [&mut [f32]; 6] = Default::default();
            for (own, column) in own.iter_mut().zip(rest.iter_mut()) {
                let (_, tail) = std::mem::take(column).split_at_mut(lowest - taken);
                (*own, *column) = tail.split_at_mut(past_highest - lowest);
            }
            taken = past_highest;
            pieces.push((snapshot_points, first + lowest as u32, own));
        }
    }
    let touched = AtomicU32::new(0);
    for_each_item(
        &*crew,
        &mut pieces,
        |_, (snapshot_points, first, [px, py, pz, vx, vy, vz])| {
            let mut own = 0;
            contacts.for_each_response(snapshot_points.clone(), |k, response| {
                let i = (ids[k] - *first) as usize;
                let (dv, dp) = (response.velocity_change, response.position_change);
                (vx[i], vy[i], vz[i]) = (vx[i] + dv.x, vy[i] + dv.y, vz[i] + dv.z);
                (px[i], py[i], pz[i]) = (px[i] + dp.x, py[i] + dp.y, pz[i] + dp.z);
                own += 1;
            });
            touched.fetch_add(own, Ordering::Relaxed);
        },
    );
    counters.soft.fetch_add(touched.into_inner(), Ordering::Relaxed);
}

/// The broad phases over the scene's boxes and over its shaped colliders (kept between steps:
/// each rebuilt only when one of its static colliders changes), and, where some body ignores
/// some collider, the same for each body's choice of colliders.
#[derive(Resource, Debug, Default)]
pub(crate) struct SceneGrids {
    every: ColliderGrids,
    filter: ColliderFilter,
    /// Per selection of the filter.
    selected: Vec<ColliderGrids>,
}

/// The broad phases over one list of boxes and one of shaped colliders.
#[derive(Debug, Default)]
struct ColliderGrids {
    boxes: BoxGrid,
    shapes: ShapeGrid,
}

impl SceneGrids {
    pub(super) fn of(model: &SceneModel) -> Self {
        let filter = ColliderFilter::of(model);
        let selected = (0..filter.selection_count())
            .map(|_| ColliderGrids::default())
            .collect();
        Self {
            every: ColliderGrids::default(),
            filter,
            selected,
        }
    }
}

/// What the points of a body go through this step: the boxes and shapes it meets, with their
/// broad phases where they are many.
#[derive(Clone, Copy)]
struct MetColliders<'a> {
    boxes: &'a [BoxCollider],
    box_grid: Option<&'a BoxGrid>,
    shapes: &'a [ShapeCollider],
    shape_grid: Option<&'a ShapeGrid>,
}

impl ColliderGrids {
    /// The grids brought up to `boxes` and `shapes` (only where they are many).
    fn update<'a>(&'a mut self, boxes: &'a [BoxCollider], shapes: &'a [ShapeCollider]) -> MetColliders<'a> {
        let box_grid = (boxes.len() >= BROAD_PHASE_FROM_BOXES).then(|| {
            self.boxes.update(boxes);
            &self.boxes
        });
        let shape_grid = (shapes.len() >= BROAD_PHASE_FROM_BOXES).then(|| {
            self.shapes.update(shapes);
            &self.shapes
        });
        MetColliders {
            boxes,
            box_grid,
            shapes,
            shape_grid,
        }
    }
}

pub(super) fn resolve_packed_scene_contacts(
    config: Res<SimulationConfig>,
    crew: Res<Crew>,
    mut grids: ResMut<SceneGrids>,
    (poses, shape_poses): (Res<ColliderPoses>, Res<ShapePoses>),
    (counters, reports): (Res<ContactCounters>, Res<ContactReports>),
    mut bodies: Query<(&PackedBody, &Radii, &Masses, &mut Positions, &mut Velocities)>,
) {
    if poses.0.is_empty() && shape_poses.0.is_empty() {
        return;
    }
    let SceneGrids {
        every,
        filter,
        selected,
    } = &mut *grids;
    let every = every.update(&poses.0, &shape_poses.0);
    if filter.filters_any() {
        filter.update(&poses.0, &shape_poses.0);
    }
    let selected: Vec<MetColliders> = (selected.iter_mut().enumerate())
        .map(|(k, grids)| {
            let (boxes, shapes) = filter.poses_of(k);
            grids.update(boxes, shapes)
        })
        .collect();
    for (body, radii, masses, mut positions, mut velocities) in &mut bodies {
        let selection = filter.selection_of(body.index as usize);
        let met = selection.map_or(every, |k| selected[k]);
        let points = (&radii.0[..], &masses.inverse[masses.padding..]);
        let columns = (positions.0.real_mut(), velocities.0.real_mut());
        let touched = match &reports.0 {
            None => collide_packed_body_with_scene(&crew, &body.settings, points, columns, met, config.dt, |()| ()),
            Some(tally) => {
                let indices = filter.scene_indices(body.index as usize);
                let flush = |mut local: LocalTally| local.flush_into(tally, indices);
                collide_packed_body_with_scene(&crew, &body.settings, points, columns, met, config.dt, flush)
            }
        };
        counters.scene.fetch_add(touched, std::sync::atomic::Ordering::Relaxed);
    }
}

/// One body's points through the colliders it meets, in pieces the crew shares, each piece's
/// contacts recorded by a recorder of its own, handed to `finish` at the end of the piece;
/// returns the contacts.
fn collide_packed_body_with_scene<R: ContactRecorder + Default>(
    crew: &Crew,
    settings: &BodySettings,
    (radii, inverse): (&[f32], &[f32]),
    ([px, py, pz], [vx, vy, vz]): ([&mut [f32]; 3], [&mut [f32]; 3]),
    met: MetColliders,
    dt: f32,
    finish: impl Fn(R) + Sync,
) -> u32 {
    let friction = settings.friction;
    let MetColliders {
        boxes,
        box_grid,
        shapes,
        shape_grid,
    } = met;
    for_each_piece(crew, [px, py, pz, vx, vy, vz], |first, [px, py, pz, vx, vy, vz]| {
        let range = first..first + px.len();
        let (radii, inverse) = (&radii[range.clone()], &inverse[range]);
        let mut recorder = R::default();
        // Every box, then every shape, as each point meets them one at a time.
        let with_boxes = if boxes.is_empty() {
            0
        } else {
            let (positions, velocities) = ([&mut *px, &mut *py, &mut *pz], [&mut *vx, &mut *vy, &mut *vz]);
            let boxes = (friction, boxes, box_grid);
            collide_points_with_scene(positions, velocities, radii, inverse, boxes, dt, &mut recorder)
        };
        let (positions, velocities) = ([px, py, pz], [vx, vy, vz]);
        let shapes = (friction, shapes, shape_grid);
        let touched =
            with_boxes + collide_points_with_shapes(positions, velocities, radii, inverse, shapes, dt, &mut recorder);
        finish(recorder);
        touched
    })
}

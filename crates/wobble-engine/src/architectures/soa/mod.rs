//! The data-oriented layout on the same ECS: an entity per body whose components are packed
//! arrays (structure of arrays; springs in bands where they fit, in slices otherwise),
//! with systems that run over every point of a body in parallel chunks, in vector lanes.

use bevy_ecs::prelude::*;
use glam::Vec3;

use std::sync::atomic::{AtomicU32, Ordering};

use super::pipeline::Stages;

mod collisions;

use crate::collision::{BodyPairFilter, BoxCollider, ColliderTally, FrameContacts, ShapeCollider, SoftContacts};
use crate::diagnostics::{BodyState, FrameMetrics, MemoryUse, MetricsAccumulator, SimulationError, find_non_finite};
use crate::ecs::SimulationOptions;
use crate::ecs::resources::{ColliderPoses, ContactCounters, ContactReports, ShapePoses, SoftContactsOfStep};
use crate::ecs::simulation::StageSchedules;
use crate::forces::{
    BandedForces, PackedPoints, Pull, SlicedForces, banded_velocities, pulled_velocity, sliced_velocities,
};
use crate::integration::integrate_positions;
use crate::model::{BodySettings, SceneModel, SimulationConfig};
use crate::parallel::{Crew, DisjointColumns, MIN_POINTS_PER_PIECE, OneThread, PARALLEL_THRESHOLD};
use crate::topology::{NeighbourQuery, PackedSprings, RebuildState, SpringBands, rebuild_sliced_springs};
use collisions::{SceneGrids, resolve_packed_contacts, resolve_packed_scene_contacts, snapshot_packed_contacts};

/// Which body this is and where its points start in the scene's order.
#[derive(Component, Clone, Debug)]
pub struct PackedBody {
    /// Name.
    pub name: String,
    /// Index of the body in the scene.
    pub index: u32,
    /// Scene-wide index of its first point.
    pub first_id: u32,
    /// Shared settings.
    pub settings: BodySettings,
}

/// One vector per point as three arrays (x, y, z), padded with zero ghost points on both sides
/// when the body's springs are in bands, so that a point's neighbours `i ± d` are always in them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Columns {
    /// x of every point (point `i` at `padding + i`).
    pub x: Vec<f32>,
    /// y.
    pub y: Vec<f32>,
    /// z.
    pub z: Vec<f32>,
    padding: usize,
    len: usize,
}

impl Columns {
    /// `values` with `padding` ghosts in front and zeros up to `padded_len`.
    pub fn new(values: &[Vec3], padding: usize, padded_len: usize) -> Self {
        let padded_len = padded_len.max(padding + values.len());
        let mut c = Self {
            x: vec![0.0; padded_len],
            y: vec![0.0; padded_len],
            z: vec![0.0; padded_len],
            padding,
            len: values.len(),
        };
        for (i, v) in values.iter().enumerate() {
            c.set(i, *v);
        }
        c
    }

    /// Points (ghosts not counted).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Point `i`'s vector.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Vec3 {
        debug_assert!(i < self.len, "point {i} of {}", self.len);
        let k = self.padding + i;
        Vec3::new(self.x[k], self.y[k], self.z[k])
    }

    /// Sets point `i`'s vector.
    #[inline(always)]
    pub fn set(&mut self, i: usize, v: Vec3) {
        debug_assert!(i < self.len, "point {i} of {}", self.len);
        let k = self.padding + i;
        (self.x[k], self.y[k], self.z[k]) = (v.x, v.y, v.z);
    }

    /// Every point's vector, in order.
    pub fn to_vec3s(&self) -> Vec<Vec3> {
        (0..self.len).map(|i| self.get(i)).collect()
    }

    /// The three padded arrays.
    pub fn padded(&self) -> [&[f32]; 3] {
        [&self.x, &self.y, &self.z]
    }

    /// The three arrays from the first point to the end of the padded range `end` (exclusive).
    fn points_mut(&mut self, end: usize) -> [&mut [f32]; 3] {
        let range = self.padding..end;
        [
            &mut self.x[range.clone()],
            &mut self.y[range.clone()],
            &mut self.z[range],
        ]
    }

    /// The three arrays over the points only.
    fn real(&self) -> [&[f32]; 3] {
        let range = self.padding..self.padding + self.len;
        [&self.x[range.clone()], &self.y[range.clone()], &self.z[range]]
    }

    /// The three arrays over the points only, to write.
    fn real_mut(&mut self) -> [&mut [f32]; 3] {
        let end = self.padding + self.len;
        self.points_mut(end)
    }

    /// Whether every value, ghosts included, is finite.
    fn all_finite(&self) -> bool {
        let finite = |values: &[f32]| values.iter().fold(true, |all, v| all & v.is_finite());
        finite(&self.x) && finite(&self.y) && finite(&self.z)
    }

    fn memory_bytes(&self) -> usize {
        (self.x.capacity() + self.y.capacity() + self.z.capacity()) * size_of::<f32>()
    }
}

/// Positions of all the body's points.
#[derive(Component, Clone, Debug, Default)]
pub struct Positions(pub Columns);
/// Velocities of all the body's points.
#[derive(Component, Clone, Debug, Default)]
pub struct Velocities(pub Columns);
/// The velocities the force stage writes (read and written arrays are apart because every point
/// reads its neighbours' velocities); swapped with [`Velocities`] when the stage ends.
#[derive(Component, Clone, Debug, Default)]
pub struct NextVelocities(pub Columns);
/// Masses and inverse masses (zero for pinned and ghost points), padded like the columns.
#[derive(Component, Clone, Debug, Default)]
pub struct Masses {
    /// kg.
    pub mass: Vec<f32>,
    /// 1/kg.
    pub inverse: Vec<f32>,
    padding: usize,
}
/// Collision half extents, by point index.
#[derive(Component, Clone, Debug, Default)]
pub struct Radii(pub Vec<f32>);
/// The body's springs, in bands where they fit and slices otherwise.
#[derive(Component, Clone, Debug)]
pub struct BodySprings(pub PackedSprings);
/// Scratch for rebuilding every-frame topologies.
#[derive(Component, Clone, Debug, Default)]
pub struct RebuildScratch {
    query: Option<NeighbourQuery>,
    state: RebuildState,
    positions: Vec<Vec3>,
}

/// How a body's points are cut into one chunk per crew member.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Chunking {
    len: usize,
    first_len: usize,
    rest_len: usize,
}

impl Chunking {
    /// The chunks for a body of `len` points on `members` threads, where every chunk but the
    /// first also does the work of `lead` extra points (the banded force stage's halo): the
    /// first chunk is longer by `lead` so that all take the same time. Chunks are multiples of
    /// the widest vector and never shorter than [`MIN_POINTS_PER_PIECE`]. `None` when the body
    /// should be updated on the calling thread alone (small body, or one thread).
    fn of(len: usize, members: usize, lead: usize) -> Option<Self> {
        let members = members.min(len / MIN_POINTS_PER_PIECE);
        if len < PARALLEL_THRESHOLD || members < 2 {
            return None;
        }
        let even = (len + (members - 1) * lead).div_ceil(members);
        let rest_len = even.saturating_sub(lead).max(MIN_POINTS_PER_PIECE);
        Some(Self {
            len,
            first_len: even.next_multiple_of(SpringBands::ALIGN),
            rest_len: rest_len.next_multiple_of(SpringBands::ALIGN),
        })
    }

    /// Member `m`'s points (empty when the body has run out; the last member takes the rest).
    fn range(&self, m: usize, members: usize) -> std::ops::Range<usize> {
        let start = |m: usize| match m {
            0 => 0,
            m => (self.first_len + (m - 1) * self.rest_len).min(self.len),
        };
        let end = if m + 1 == members { self.len } else { start(m + 1) };
        start(m)..end
    }
}

/// Runs `update(first, chunk)` over `K` arrays of equal length cut into the same chunks (see
/// [`Chunking`]; `lead` extra points of work per chunk after the first), one chunk per crew
/// member for large bodies, and returns the sum of what it returned (each member sums its own,
/// so no counter is shared per point).
fn for_each_chunk<const K: usize>(
    crew: &Crew,
    columns: [&mut [f32]; K],
    lead: usize,
    update: impl Fn(usize, [&mut [f32]; K]) -> u32 + Sync,
) -> u32 {
    let members = crew.members();
    let Some(chunking) = Chunking::of(columns[0].len(), members, lead) else {
        return update(0, columns);
    };
    let columns = DisjointColumns::new(columns);
    let sum = AtomicU32::new(0);
    crew.run(&|member| {
        let range = chunking.range(member, members);
        if !range.is_empty() {
            let first = range.start;
            // SAFETY: each member takes the one range its index names; ranges do not overlap.
            let chunk = unsafe { columns.cut(range) };
            sum.fetch_add(update(first, chunk), Ordering::Relaxed);
        }
    });
    sum.into_inner()
}

fn rebuild_packed_springs(
    crew: Res<Crew>,
    mut bodies: Query<(&PackedBody, &Positions, &mut BodySprings, &mut RebuildScratch)>,
) {
    for (body, positions, mut rows, mut scratch) in &mut bodies {
        let Some(query) = scratch.query else { continue };
        let PackedSprings::Slices(slices) = &mut rows.0 else {
            continue;
        };
        let scratch = &mut *scratch;
        scratch.positions.clear();
        scratch
            .positions
            .extend((0..positions.0.len()).map(|i| positions.0.get(i)));
        rebuild_sliced_springs(
            &scratch.positions,
            query,
            body.settings.spring_rule(),
            slices,
            &mut scratch.state,
            &*crew,
        );
    }
}

/// The force stage: every point's spring and external forces and its new velocity, written to
/// [`NextVelocities`], which then becomes [`Velocities`].
fn update_packed_velocities(
    config: Res<SimulationConfig>,
    crew: Res<Crew>,
    mut bodies: Query<(
        &PackedBody,
        &Positions,
        &mut Velocities,
        &Masses,
        &BodySprings,
        &mut NextVelocities,
    )>,
) {
    let c = *config;
    for (body, p, mut v, m, rows, mut next) in &mut bodies {
        let p = &p.0;
        let points = PackedPoints {
            positions: p.padded(),
            velocities: v.0.padded(),
            masses: &m.mass,
            inverse_masses: &m.inverse,
            damping: body.settings.damping,
            gravity: c.gravity,
            drag: c.drag,
            dt: c.dt,
        };
        match &rows.0 {
            PackedSprings::Bands(bands) => {
                let forces = BandedForces { bands, points };
                // Whole rows of lanes: the ghosts after the last point are computed and ignored.
                let end = bands.padding() + p.len().next_multiple_of(SpringBands::ALIGN);
                let start = bands.padding();
                for_each_chunk(&crew, next.0.points_mut(end), start, |first, out| {
                    banded_velocities(&forces, start + first, out);
                    0
                });
            }
            PackedSprings::Slices(slices) => {
                let forces = SlicedForces { slices, points };
                for_each_chunk(&crew, next.0.real_mut(), 0, |first, out| {
                    sliced_velocities(&forces, first, out);
                    0
                });
            }
        }
        std::mem::swap(&mut v.0, &mut next.0);
    }
}

fn integrate_packed_positions(
    config: Res<SimulationConfig>,
    crew: Res<Crew>,
    mut bodies: Query<(&Velocities, &mut Positions)>,
) {
    let dt = config.dt;
    for (velocities, mut positions) in &mut bodies {
        let v = &velocities.0;
        let from = v.padding;
        for_each_chunk(&crew, positions.0.real_mut(), 0, |first, p| {
            let range = from + first..from + first + p[0].len();
            integrate_positions(p, [&v.x[range.clone()], &v.y[range.clone()], &v.z[range]], dt);
            0
        });
    }
}

/// The packed (structure-of-arrays) simulation on a `bevy_ecs` world.
pub struct PackedEcs {
    world: World,
    schedules: StageSchedules,
    bodies: Vec<Entity>,
    config: SimulationConfig,
    has_dynamic: bool,
}

/// Spawns an entity per body holding its packed columns and springs; returns them in scene order.
fn spawn_packed_bodies(world: &mut World, model: &SceneModel) -> Vec<Entity> {
    let mut first_id = 0u32;
    model
        .bodies
        .iter()
        .enumerate()
        .map(|(b, body)| {
            let n = body.point_count();
            let springs = if body.settings.topology.is_dynamic() {
                PackedSprings::sliced(body.springs.clone(), &OneThread)
            } else {
                PackedSprings::pack(body.springs.clone(), &OneThread)
            };
            let padding = springs.padding();
            let padded_len = match &springs {
                PackedSprings::Bands(b) => b.padded_len(),
                PackedSprings::Slices(..) => n,
            };
            let padded = |values: Vec<f32>| {
                let mut out = vec![0.0; padded_len];
                out[padding..padding + n].copy_from_slice(&values);
                out
            };
            let entity = world.spawn((
                PackedBody {
                    name: body.name.clone(),
                    index: b as u32,
                    first_id,
                    settings: body.settings.clone(),
                },
                Positions(Columns::new(&body.positions, padding, padded_len)),
                Velocities(Columns::new(&body.velocities, padding, padded_len)),
                NextVelocities(Columns::new(&body.velocities, padding, padded_len)),
                Masses {
                    mass: padded(body.masses.clone()),
                    inverse: padded((0..n).map(|i| body.inverse_mass(i)).collect()),
                    padding,
                },
                Radii(body.radii.clone()),
                BodySprings(springs),
                RebuildScratch {
                    query: if body.settings.topology.is_dynamic() {
                        body.settings.topology.query()
                    } else {
                        None
                    },
                    state: RebuildState::default(),
                    positions: Vec::new(),
                },
            ));
            first_id += n as u32;
            entity.id()
        })
        .collect()
}

/// The topology, force, collision and integration schedules and their systems.
fn packed_schedules() -> [Schedule; 4] {
    let mut topology = Schedule::default();
    topology.add_systems(rebuild_packed_springs);
    let mut forces = Schedule::default();
    forces.add_systems(update_packed_velocities);
    let mut collisions = Schedule::default();
    collisions.add_systems(
        (
            snapshot_packed_contacts,
            resolve_packed_contacts,
            resolve_packed_scene_contacts,
        )
            .chain(),
    );
    let mut integration = Schedule::default();
    integration.add_systems(integrate_packed_positions);
    [topology, forces, collisions, integration]
}

impl PackedEcs {
    /// Spawns an entity per body with packed components.
    pub fn new(model: &SceneModel, options: SimulationOptions) -> Self {
        let threads = crate::ecs::init_thread_pool(None);
        let config = SimulationConfig::of(model);
        let mut world = World::new();
        // Worker threads only where some body is big enough to be split.
        let splits = model
            .bodies
            .iter()
            .any(|b| Chunking::of(b.point_count(), threads, 0).is_some());
        world.insert_resource(Crew::new(if splits { threads } else { 1 }));
        world.insert_resource(config);
        world.init_resource::<ColliderPoses>();
        world.init_resource::<ShapePoses>();
        world.insert_resource(SceneGrids::of(model));
        world.init_resource::<ContactCounters>();
        world.init_resource::<ContactReports>();
        world.insert_resource(SoftContactsOfStep(SoftContacts::with_filter(BodyPairFilter::of(model))));
        let bodies = spawn_packed_bodies(&mut world, model);
        let schedules = StageSchedules::new(packed_schedules(), options);
        let has_dynamic = model.bodies.iter().any(|b| b.settings.topology.is_dynamic());
        Self {
            world,
            schedules,
            bodies,
            config,
            has_dynamic,
        }
    }

    fn packed(&self) -> impl Iterator<Item = (&PackedBody, &Positions, &Velocities, &Masses, &BodySprings)> + '_ {
        self.bodies.iter().filter_map(|&e| {
            let w = &self.world;
            Some((
                w.get::<PackedBody>(e)?,
                w.get::<Positions>(e)?,
                w.get::<Velocities>(e)?,
                w.get::<Masses>(e)?,
                w.get::<BodySprings>(e)?,
            ))
        })
    }
}

impl Stages for PackedEcs {
    fn has_dynamic_topology(&self) -> bool {
        self.has_dynamic
    }

    fn topology(&mut self) {
        self.schedules.topology.run(&mut self.world);
    }

    fn forces(&mut self) {
        self.schedules.forces.run(&mut self.world);
    }

    fn pull(&mut self, pull: &Pull, dt: f32) {
        // Direct component access: no query state built on the per-step path.
        let Some(&entity) = self.bodies.get(pull.body) else {
            return;
        };
        let w = &self.world;
        let (Some(positions), Some(masses)) = (w.get::<Positions>(entity), w.get::<Masses>(entity)) else {
            return;
        };
        if pull.point >= positions.0.len() {
            return;
        }
        let (x, inverse_mass) = (positions.0.get(pull.point), masses.inverse[masses.padding + pull.point]);
        if let Some(mut velocities) = self.world.get_mut::<Velocities>(entity) {
            let v = velocities.0.get(pull.point);
            velocities
                .0
                .set(pull.point, pulled_velocity(x, v, inverse_mass, pull, dt));
        }
    }

    fn drive_point(&mut self, body: usize, point: usize, velocity_of: impl FnOnce(Vec3, Vec3, f32) -> Vec3) {
        let Some(&entity) = self.bodies.get(body) else {
            return;
        };
        let w = &self.world;
        if let (Some(positions), Some(masses)) = (w.get::<Positions>(entity), w.get::<Masses>(entity))
            && point < positions.0.len()
        {
            let (position, inverse_mass) = (positions.0.get(point), masses.inverse[masses.padding + point]);
            if let Some(mut velocities) = self.world.get_mut::<Velocities>(entity) {
                let v = velocities.0.get(point);
                velocities.0.set(point, velocity_of(position, v, inverse_mass));
            }
        }
    }

    fn drive_body(&mut self, body: usize, mut velocity_of: impl FnMut(usize, Vec3, Vec3, f32) -> Vec3) {
        let mut query = self.world.query::<(&Positions, &Masses, &mut Velocities)>();
        if let Some(&entity) = self.bodies.get(body)
            && let Ok((positions, masses, mut velocities)) = query.get_mut(&mut self.world, entity)
        {
            let inverse_masses = &masses.inverse[masses.padding..][..positions.0.len()];
            for (i, &inverse_mass) in inverse_masses.iter().enumerate() {
                let v = velocity_of(i, positions.0.get(i), velocities.0.get(i), inverse_mass);
                velocities.0.set(i, v);
            }
        }
    }

    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        self.packed().map(|(.., rows)| rows.0.pairs()).collect()
    }

    fn body_sizes(&self) -> Vec<usize> {
        self.packed().map(|(_, p, ..)| p.0.len()).collect()
    }

    fn collisions(&mut self, boxes: &[BoxCollider], shapes: &[ShapeCollider]) -> u32 {
        {
            let mut poses = self.world.resource_mut::<ColliderPoses>();
            poses.0.clear();
            poses.0.extend_from_slice(boxes);
            let mut shape_poses = self.world.resource_mut::<ShapePoses>();
            shape_poses.0.clear();
            shape_poses.0.extend_from_slice(shapes);
        }
        self.world.resource::<ContactCounters>().reset();
        self.schedules.collisions.run(&mut self.world);
        self.world.resource::<ContactCounters>().total()
    }

    fn record_contacts(&mut self, tally: Option<ColliderTally>) {
        self.world.resource_mut::<ContactReports>().0 = tally;
    }

    fn take_step_contacts(&mut self, frame: &mut FrameContacts) {
        if let Some(tally) = &self.world.resource::<ContactReports>().0 {
            tally.take_step_into(frame);
        }
    }

    fn integration(&mut self) {
        self.schedules.integration.run(&mut self.world);
    }

    fn spring_count(&self) -> usize {
        self.packed().map(|(.., rows)| rows.0.spring_count()).sum()
    }

    fn check_finite(&mut self, frame: u64) -> Result<(), SimulationError> {
        // The common case in one vectorised pass over the arrays (ghosts are zero); the search
        // for the first bad point only when there is one.
        if self.packed().all(|(_, p, v, ..)| p.0.all_finite() && v.0.all_finite()) {
            return Ok(());
        }
        find_non_finite(
            frame,
            self.packed().flat_map(|(body, p, v, ..)| {
                (0..p.0.len()).map(move |i| (body.name.as_str(), i as u32, p.0.get(i), v.0.get(i)))
            }),
        )
    }

    fn body_states(&self) -> Vec<BodyState> {
        self.packed()
            .map(|(body, p, v, ..)| BodyState {
                name: body.name.clone(),
                positions: p.0.to_vec3s().iter().map(|x| x.to_array()).collect(),
                velocities: v.0.to_vec3s().iter().map(|x| x.to_array()).collect(),
            })
            .collect()
    }

    fn metrics(&self) -> FrameMetrics {
        let mut m = MetricsAccumulator::new(self.config.gravity);
        for (_, p, v, masses, rows) in self.packed() {
            for i in 0..p.0.len() {
                let x = p.0.get(i);
                m.add_point(masses.mass[masses.padding + i], x, v.0.get(i));
                rows.0.for_each_link(i, |l| {
                    m.add_spring_end(x.distance(p.0.get(l.other as usize)), l.rest, l.stiffness)
                });
            }
        }
        m.finish()
    }

    fn point_count(&self) -> usize {
        self.packed().map(|(_, p, ..)| p.0.len()).sum()
    }

    fn memory(&self) -> MemoryUse {
        let mut use_ = MemoryUse::default();
        for &e in &self.bodies {
            let w = &self.world;
            let columns = [
                w.get::<Positions>(e).map(|c| &c.0),
                w.get::<Velocities>(e).map(|c| &c.0),
                w.get::<NextVelocities>(e).map(|c| &c.0),
            ];
            use_.state_bytes += columns.iter().flatten().map(|c| c.memory_bytes()).sum::<usize>();
            use_.state_bytes += w
                .get::<Masses>(e)
                .map_or(0, |m| (m.mass.capacity() + m.inverse.capacity()) * 4);
            use_.state_bytes += w.get::<Radii>(e).map_or(0, |r| r.0.capacity() * 4);
            use_.topology_bytes += w.get::<BodySprings>(e).map_or(0, |r| r.0.memory_bytes());
            // What a body rebuilt every frame keeps for its next rebuild: grid, picks, the spare
            // slices.
            use_.topology_bytes += w.get::<RebuildScratch>(e).map_or(0, |s| {
                s.state.memory_bytes() + s.positions.capacity() * size_of::<Vec3>()
            });
        }
        use_
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_the_body_once_in_order_and_balance_the_halo() {
        for (len, members, lead) in [
            (32_768, 2, 1_056),
            (32_768, 3, 1_056),
            (5_000, 4, 0),
            (1_100, 8, 64),
            (64_000, 16, 1_640),
        ] {
            let chunking = Chunking::of(len, members, lead).expect("big enough to split");
            let ranges: Vec<_> = (0..members).map(|m| chunking.range(m, members)).collect();
            assert_eq!(ranges[0].start, 0);
            assert_eq!(ranges[members - 1].end, len);
            for pair in ranges.windows(2) {
                assert_eq!(pair[0].end, pair[1].start, "{len} points on {members}: {ranges:?}");
            }
            for r in ranges.iter().filter(|r| !r.is_empty()) {
                assert_eq!(r.start % SpringBands::ALIGN, 0);
                assert!(r.len() >= MIN_POINTS_PER_PIECE.min(len) || r.end == len, "{r:?}");
            }
            // Work per chunk (its points plus the halo after the first) within a vector row
            // and the rounding of the last chunk.
            let work: Vec<_> = ranges
                .iter()
                .enumerate()
                .filter(|(_, r)| !r.is_empty())
                .map(|(m, r)| r.len() + if m > 0 { lead } else { 0 })
                .collect();
            let (lo, hi) = (work.iter().min().unwrap(), work.iter().max().unwrap());
            assert!(
                hi - lo <= members * SpringBands::ALIGN + MIN_POINTS_PER_PIECE,
                "{work:?}"
            );
        }
        assert_eq!(Chunking::of(1_000, 2, 0), None);
        assert_eq!(Chunking::of(100_000, 1, 0), None);
    }
}

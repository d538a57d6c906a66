//! The scene-collision stage over packed per-point arrays: each row of points asks the broad
//! phase ([`BoxGrid`]) for the boxes near it, rows that none of them can touch this step are
//! recognised in vector lanes and left alone, and every other point goes through the boxes
//! [`collide_point_with_box`] in scene order, so the results are those of the one-point path
//! ([`collide_point_with_scene`] over every box) to the bit.

use glam::Vec3;

use super::broad_phase::BoxGrid;
use super::colliders::BoxCollider;
use super::reports::{ColliderKind, ContactRecorder};
#[cfg(doc)]
use super::response::collide_point_with_scene;
use super::response::{
    collide_point_with_box, collide_point_with_box_of, collide_point_with_boxes_recorded, path_misses_box,
};
use crate::lanes::{self, Real, V3, run_in_widest_lanes};

mod near_piece;
mod shaped;

use near_piece::NearPiece;
pub use shaped::collide_points_with_shapes;

/// Whether a point (one per lane) certainly misses `collider` this step: the box formula's own
/// first test (`path_misses_box` in `collision/response.rs`) on the point's path relative to the
/// box, so such a point would be left untouched; NaN lanes never count as missing.
#[inline(always)]
pub fn misses_box<R: Real>(position: V3<R>, velocity: V3<R>, radius: R, collider: &BoxCollider, dt: R) -> R::Mask {
    let reach = V3::splat(collider.half_extents) + V3::new(radius, radius, radius);
    let relative = velocity - V3::splat(collider.velocity);
    let delta = position - V3::splat(collider.center);
    path_misses_box(delta, delta + relative.scale(dt), reach)
}

/// Collides every point of a packed body with every scene box in turn (as
/// [`collide_point_with_scene`] does point by point) and returns the contacts. Points with zero
/// inverse mass (pinned) are skipped. The arrays are one body's points (or a piece of them).
/// With a `grid` built for `boxes`, each row of points tests only the boxes near it (with the
/// same result); without, every box. Each contact is told to `recorder`.
pub fn collide_points_with_scene<R: ContactRecorder>(
    positions: [&mut [f32]; 3],
    velocities: [&mut [f32]; 3],
    radii: &[f32],
    inverse_masses: &[f32],
    (friction, boxes, grid): (f32, &[BoxCollider], Option<&BoxGrid>),
    dt: f32,
    recorder: &mut R,
) -> u32 {
    run_in_widest_lanes(SceneContacts {
        points: Points {
            positions,
            velocities,
            radii,
            inverse_masses,
            recorder,
        },
        friction,
        boxes,
        grid,
        dt,
    })
}

/// [`collide_point_with_scene`] over the `listed` boxes only (ascending indices into `boxes`):
/// the boxes the broad phase `grid` found near the point's path this step. A static box that
/// touches a point without pushing it out only slows it (each velocity component shrinks towards
/// zero), so its path stays within the bounds the list was made for; after a moving box touches
/// it, or a box pushes it out, the point may leave them, so it takes the boxes near its new path
/// (from the `piece`'s when that holds the path, else from the grid) and goes on through those
/// after the box that moved it (every later box if the new path has no finite bounds).
/// `relisted` is scratch for those lists.
fn collide_point_with_listed<R: ContactRecorder>(
    scene: &PieceScene,
    (position, velocity, radius): (&mut Vec3, &mut Vec3, f32),
    listed: &[u32],
    relisted: &mut Vec<u32>,
    recorder: &mut R,
) -> u32 {
    let (touched, moved_by) = collide_point_with_list(scene, (position, velocity, radius), listed, 0, recorder);
    match moved_by {
        None => touched,
        Some(b) => touched + collide_point_after_move(scene, (position, velocity, radius), b, relisted, recorder),
    }
}

/// What a point of a piece goes through: its body's friction, the scene's boxes, their grid, the
/// boxes near the piece, and the step.
#[derive(Clone, Copy)]
struct PieceScene<'a> {
    friction: f32,
    boxes: &'a [BoxCollider],
    grid: &'a BoxGrid,
    piece: &'a NearPiece,
    dt: f32,
}

/// The rest of [`collide_point_with_listed`] for a point that box `moved_by` has just moved:
/// through the boxes after it that are near its new path, asking again after every move.
fn collide_point_after_move<R: ContactRecorder>(
    scene: &PieceScene,
    (position, velocity, radius): (&mut Vec3, &mut Vec3, f32),
    mut moved_by: usize,
    relisted: &mut Vec<u32>,
    recorder: &mut R,
) -> u32 {
    let PieceScene {
        friction,
        boxes,
        grid,
        piece,
        dt,
    } = *scene;
    let mut touched = 0;
    loop {
        let after = moved_by + 1;
        match swept_bounds::<f32>((*position).into(), (*velocity).into(), radius, dt) {
            Some((lo, hi)) if piece.holds(lo, hi) => piece.colliders_near::<f32>(lo, hi, relisted),
            Some((lo, hi)) => grid.candidates(lo, hi, relisted),
            None => {
                let rest = (&boxes[after..], after);
                return touched
                    + collide_point_with_boxes_recorded(position, velocity, radius, friction, rest, dt, recorder);
            }
        }
        let (more, moved) = collide_point_with_list(scene, (position, velocity, radius), relisted, after, recorder);
        touched += more;
        match moved {
            None => return touched,
            Some(b) => moved_by = b,
        }
    }
}

/// One point through the boxes of `list` (ascending) from index `after` on, until one moves it
/// (pushes it out, or is a moving box that touches it): the contacts, and that box.
fn collide_point_with_list<R: ContactRecorder>(
    scene: &PieceScene,
    (position, velocity, radius): (&mut Vec3, &mut Vec3, f32),
    list: &[u32],
    after: usize,
    recorder: &mut R,
) -> (u32, Option<usize>) {
    let PieceScene {
        friction, boxes, dt, ..
    } = *scene;
    let mut touched = 0;
    for &b in list {
        let b = b as usize;
        if b < after {
            continue;
        }
        let (before, velocity_before) = (*position, *velocity);
        if collide_point_with_box(position, velocity, radius, friction, &boxes[b], dt) {
            touched += 1;
            if R::RECORDS {
                recorder.contact(ColliderKind::Box, b, *velocity - velocity_before);
            }
            if *position != before || boxes[b].velocity != Vec3::ZERO {
                return (touched, Some(b));
            }
        }
    }
    (touched, None)
}

/// One body's points (or a piece of them), and what their contacts are told to.
pub(super) struct Points<'a, R> {
    positions: [&'a mut [f32]; 3],
    velocities: [&'a mut [f32]; 3],
    radii: &'a [f32],
    inverse_masses: &'a [f32],
    recorder: &'a mut R,
}

/// [`collide_points_with_scene`] as a loop over rows of lanes.
struct SceneContacts<'a, R> {
    points: Points<'a, R>,
    friction: f32,
    boxes: &'a [BoxCollider],
    grid: Option<&'a BoxGrid>,
    dt: f32,
}

crate::lane_kernel!(SceneContacts<'_, R> where [R: ContactRecorder] => u32, |contacts| collide_in_lanes::<W, R>(contacts));

thread_local! {
    /// Each thread's list of a row's candidate boxes, kept between rows and steps.
    static CANDIDATES: std::cell::Cell<Vec<u32>> = const { std::cell::Cell::new(Vec::new()) };
    /// Each thread's list of the boxes near a point's path after a box moved it.
    static RELISTED: std::cell::Cell<Vec<u32>> = const { std::cell::Cell::new(Vec::new()) };
    /// Each thread's boxes near the piece of a body it is colliding.
    static PIECE: std::cell::Cell<NearPiece> = std::cell::Cell::new(NearPiece::default());
}

/// A thread's scratch of the scene-box stage, taken from the thread's own store and given back
/// when dropped, so that its allocations last from row to row and from step to step.
struct Scratch {
    /// The boxes near the row in hand.
    listed: Vec<u32>,
    /// The boxes near a point's path after a box moved it.
    relisted: Vec<u32>,
    /// The boxes near the piece of a body in hand.
    piece: NearPiece,
}

impl Scratch {
    fn take() -> Self {
        Self {
            listed: CANDIDATES.take(),
            relisted: RELISTED.take(),
            piece: PIECE.take(),
        }
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        CANDIDATES.set(std::mem::take(&mut self.listed));
        RELISTED.set(std::mem::take(&mut self.relisted));
        PIECE.set(std::mem::take(&mut self.piece));
    }
}

/// One row of lanes of a body's points.
struct Row<W: Real> {
    position: V3<W>,
    velocity: V3<W>,
    radius: W,
}

impl<R: ContactRecorder> Points<'_, R> {
    /// The row of lanes that starts at point `k`.
    #[inline(always)]
    fn row<W: Real>(&self, k: usize) -> Row<W> {
        let ([px, py, pz], [vx, vy, vz]) = (&self.positions, &self.velocities);
        Row {
            position: V3::new(W::load(px, k), W::load(py, k), W::load(pz, k)),
            velocity: V3::new(W::load(vx, k), W::load(vy, k), W::load(vz, k)),
            radius: W::load(self.radii, k),
        }
    }

    /// The lanes of pinned points (zero inverse mass) in the row at `k`, which no box moves;
    /// loaded only for the rows a box may touch.
    #[inline(always)]
    fn pinned<W: Real>(&self, k: usize) -> W::Mask {
        let inverse_mass = W::load(self.inverse_masses, k);
        W::and(inverse_mass.le(W::splat(0.0)), inverse_mass.ge(W::splat(0.0)))
    }

    /// The inverse masses of the row at `k`, where contacts are recorded (zero otherwise, unread).
    #[inline(always)]
    fn inverse_masses_for_recorder<W: Real>(&self, k: usize) -> W {
        if R::RECORDS {
            W::load(self.inverse_masses, k)
        } else {
            W::splat(0.0)
        }
    }

    /// Writes a row of lanes back at point `k`.
    #[inline(always)]
    fn store_row<W: Real>(&mut self, k: usize, position: V3<W>, velocity: V3<W>) {
        let ([px, py, pz], [vx, vy, vz]) = (&mut self.positions, &mut self.velocities);
        position.x.store(px, k);
        position.y.store(py, k);
        position.z.store(pz, k);
        velocity.x.store(vx, k);
        velocity.y.store(vy, k);
        velocity.z.store(vz, k);
    }

    /// Point `i` through `collide` (scalar work: a closure loses no vector target features
    /// here) with the recorder told of the point, written back; returns what `collide` returns.
    #[inline(always)]
    fn with_point(&mut self, i: usize, collide: impl FnOnce(&mut Vec3, &mut Vec3, &mut R) -> u32) -> u32 {
        let ([px, py, pz], [vx, vy, vz]) = (&mut self.positions, &mut self.velocities);
        let (mut p, mut v) = (Vec3::new(px[i], py[i], pz[i]), Vec3::new(vx[i], vy[i], vz[i]));
        if R::RECORDS {
            self.recorder.point(self.inverse_masses[i]);
        }
        let touched = collide(&mut p, &mut v, self.recorder);
        (px[i], py[i], pz[i]) = (p.x, p.y, p.z);
        (vx[i], vy[i], vz[i]) = (v.x, v.y, v.z);
        touched
    }
}

/// How a row of lanes goes through the scene's boxes.
enum RowPlan<'a, W: Real> {
    /// No box can touch any lane this step.
    Untouched,
    /// Every box, the whole row in lanes (there is no grid, or a lane's path is not finite).
    EveryBox,
    /// Many lanes may touch the boxes listed near the row: the whole row through those in lanes.
    ListedInLanes {
        listed: &'a [u32],
        bounds: (Vec3, Vec3),
        may_touch: W::Mask,
    },
    /// A few lanes may: each of those points alone through the listed boxes.
    ListedPointByPoint { listed: &'a [u32], near_lanes: u32 },
}

/// [`collide_points_with_scene`] a row of lanes at a time, each row by its [`RowPlan`], then the
/// points short of a row one at a time.
#[inline(always)]
fn collide_in_lanes<W: Real, R: ContactRecorder>(contacts: SceneContacts<R>) -> u32 {
    let SceneContacts {
        mut points,
        friction,
        boxes,
        grid,
        dt,
    } = contacts;
    let (len, lanes) = (points.radii.len(), W::LANES);
    let mut scratch = Scratch::take();
    let Scratch {
        listed,
        relisted,
        piece,
    } = &mut scratch;
    // The grid asked once for the boxes near the piece's swept bounds (of the rows whose bounds
    // are finite; the others test every box). Without such bounds, every row tests every box.
    let [px, py, pz] = &points.positions;
    let [vx, vy, vz] = &points.velocities;
    let (bounds, all_finite) = piece_swept_bounds::<W>([px, py, pz], [vx, vy, vz], points.radii, dt);
    let grid = match (grid, bounds) {
        (Some(grid), Some((lo, hi))) => {
            piece.fill(grid, lo, hi, lanes);
            Some(grid)
        }
        _ => None,
    };
    // No box reaches any point of the piece: nothing to do.
    if grid.is_some() && all_finite && piece.colliders.is_empty() {
        return 0;
    }
    let scene = grid.map(|grid| PieceScene {
        friction,
        boxes,
        grid,
        piece,
        dt,
    });
    let (mut touched, mut k) = (0, 0);
    while k + lanes <= len {
        let row = points.row::<W>(k);
        touched += match plan_row(&row, scene.as_ref(), boxes, listed, dt) {
            RowPlan::Untouched => 0,
            RowPlan::EveryBox => {
                let (pinned, inverse_masses) = (points.pinned::<W>(k), points.inverse_masses_for_recorder::<W>(k));
                let (position, velocity, row_touched) = collide_row_with_scene(
                    (row.position, row.velocity, row.radius, inverse_masses),
                    pinned,
                    (friction, boxes, dt),
                    points.recorder,
                );
                points.store_row(k, position, velocity);
                row_touched
            }
            RowPlan::ListedInLanes {
                listed,
                bounds,
                may_touch,
            } => {
                let scene = scene.as_ref().expect("rows are listed only with a grid");
                row_through_listed(&mut points, k, row, may_touch, scene, listed, bounds, relisted)
            }
            RowPlan::ListedPointByPoint { listed, near_lanes } => {
                let scene = scene.as_ref().expect("rows are listed only with a grid");
                lanes_through_listed(&mut points, k, near_lanes, scene, listed, relisted)
            }
        };
        k += lanes;
    }
    for i in k..len {
        if points.inverse_masses[i] != 0.0 {
            touched += collide_last_point(&mut points, i, scene.as_ref(), (friction, boxes, dt), listed, relisted);
        }
    }
    touched
}

/// The plan of a row: with a grid and finite paths, the boxes near the row's swept bounds are
/// listed into `listed`; the lanes that may touch a box decide the rest.
#[inline(always)]
fn plan_row<'a, W: Real>(
    row: &Row<W>,
    scene: Option<&PieceScene>,
    boxes: &[BoxCollider],
    listed: &'a mut Vec<u32>,
    dt: f32,
) -> RowPlan<'a, W> {
    let (position, velocity, radius) = (row.position, row.velocity, row.radius);
    // (No closures here: they would not inherit the vector target features.)
    let mut near = None;
    if let Some(scene) = scene
        && let Some((lo, hi)) = swept_bounds(position, velocity, radius, dt)
    {
        scene.piece.colliders_near::<W>(lo, hi, listed);
        if listed.is_empty() {
            return RowPlan::Untouched;
        }
        near = Some((lo, hi));
    }
    let listed = &listed[..];
    let may_touch = match near {
        Some(_) => boxes_may_touch(
            position,
            velocity,
            radius,
            listed.iter().map(|&b| &boxes[b as usize]),
            dt,
        ),
        None => boxes_may_touch(position, velocity, radius, boxes.iter(), dt),
    };
    let lanes = W::bits(may_touch);
    match near {
        _ if lanes == 0 => RowPlan::Untouched,
        None => RowPlan::EveryBox,
        Some(bounds) if lanes.count_ones() >= ROW_IN_LANES_FROM => RowPlan::ListedInLanes {
            listed,
            bounds,
            may_touch,
        },
        Some(_) => RowPlan::ListedPointByPoint {
            listed,
            near_lanes: lanes,
        },
    }
}

/// A row through its listed boxes in lanes; the lanes a box moved out of the row's bounds then
/// go on alone. Returns the contacts.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn row_through_listed<W: Real, R: ContactRecorder>(
    points: &mut Points<R>,
    k: usize,
    row: Row<W>,
    may_touch: W::Mask,
    scene: &PieceScene,
    listed: &[u32],
    bounds: (Vec3, Vec3),
    relisted: &mut Vec<u32>,
) -> u32 {
    let (mut position, mut velocity) = (row.position, row.velocity);
    let mut moved_by = [0usize; 32];
    let inverse_masses = points.inverse_masses_for_recorder::<W>(k);
    let (mut touched, mut escaped) = collide_row_with_listed(
        (&mut position, &mut velocity, row.radius, inverse_masses),
        W::and_not(may_touch, points.pinned::<W>(k)),
        scene,
        (listed, bounds),
        &mut moved_by,
        points.recorder,
    );
    points.store_row(k, position, velocity);
    while escaped != 0 {
        let lane = escaped.trailing_zeros() as usize;
        escaped &= escaped - 1;
        let (i, radius) = (k + lane, points.radii[k + lane]);
        touched += points.with_point(i, |p, v, recorder| {
            collide_point_after_move(scene, (p, v, radius), moved_by[lane], relisted, recorder)
        });
    }
    touched
}

/// The points of `lanes` in the row at `k` (not pinned ones) alone through the row's listed
/// boxes. Returns the contacts.
#[inline(always)]
fn lanes_through_listed<R: ContactRecorder>(
    points: &mut Points<R>,
    k: usize,
    mut lanes: u32,
    scene: &PieceScene,
    listed: &[u32],
    relisted: &mut Vec<u32>,
) -> u32 {
    let mut touched = 0;
    while lanes != 0 {
        let i = k + lanes.trailing_zeros() as usize;
        lanes &= lanes - 1;
        if points.inverse_masses[i] != 0.0 {
            let radius = points.radii[i];
            touched += points.with_point(i, |p, v, recorder| {
                collide_point_with_listed(scene, (p, v, radius), listed, relisted, recorder)
            });
        }
    }
    touched
}

/// One of the points short of a row (not pinned), alone: through the boxes near its path, or
/// every box where there is no grid or its path is not finite.
#[inline(always)]
fn collide_last_point<R: ContactRecorder>(
    points: &mut Points<R>,
    i: usize,
    scene: Option<&PieceScene>,
    (friction, boxes, dt): (f32, &[BoxCollider], f32),
    listed: &mut Vec<u32>,
    relisted: &mut Vec<u32>,
) -> u32 {
    let radius = points.radii[i];
    points.with_point(i, |p, v, recorder| {
        match (scene, swept_bounds::<f32>((*p).into(), (*v).into(), radius, dt)) {
            (Some(scene), Some((lo, hi))) => {
                if scene.piece.holds(lo, hi) {
                    scene.piece.colliders_near::<f32>(lo, hi, listed);
                } else {
                    scene.grid.candidates(lo, hi, listed);
                }
                collide_point_with_listed(scene, (p, v, radius), listed, relisted, recorder)
            }
            _ => collide_point_with_boxes_recorded(p, v, radius, friction, (boxes, 0), dt, recorder),
        }
    })
}

/// The box of each lane's point swept along this step's path, unwidened: where it is and where
/// its velocity takes it, less and plus its radius.
#[inline(always)]
fn path_box<W: Real>(position: V3<W>, velocity: V3<W>, radius: W, dt: W) -> (V3<W>, V3<W>) {
    let end = position + velocity.scale(dt);
    (
        V3::new(
            lanes::min(position.x, end.x) - radius,
            lanes::min(position.y, end.y) - radius,
            lanes::min(position.z, end.z) - radius,
        ),
        V3::new(
            lanes::max(position.x, end.x) + radius,
            lanes::max(position.y, end.y) + radius,
            lanes::max(position.z, end.z) + radius,
        ),
    )
}

/// The lanes whose swept box is finite (no NaN, no infinity) with a radius that is not negative.
#[inline(always)]
fn finite_path_box<W: Real>(low: V3<W>, high: V3<W>, radius: W) -> W::Mask {
    let infinity = W::splat(f32::INFINITY);
    W::and(
        W::and(
            W::and(low.x.abs().lt(infinity), low.y.abs().lt(infinity)),
            W::and(low.z.abs().lt(infinity), high.x.abs().lt(infinity)),
        ),
        W::and(
            W::and(high.y.abs().lt(infinity), high.z.abs().lt(infinity)),
            radius.ge(W::splat(0.0)),
        ),
    )
}

/// The bounds of a piece's point boxes swept along this step's paths, over its rows of lanes
/// whose boxes are all finite and its last points (short of a row) whose box is, widened as
/// [`swept_bounds`] widens a row's (so that they hold the bounds `swept_bounds` gives each of
/// those rows, and each of those points); `None` if there is no such row or point or the
/// widened bounds are not finite. Also whether every point's box was finite.
#[inline(always)]
fn piece_swept_bounds<W: Real>(
    [px, py, pz]: [&[f32]; 3],
    [vx, vy, vz]: [&[f32]; 3],
    radii: &[f32],
    dt: f32,
) -> (Option<(Vec3, Vec3)>, bool) {
    let (len, lanes, every_lane) = (px.len(), W::LANES, lanes::first_lanes::<W>(W::LANES));
    let (infinity, lanes_dt) = (W::splat(f32::INFINITY), W::splat(dt));
    let (mut low, mut high) = (
        V3::new(infinity, infinity, infinity),
        -V3::new(infinity, infinity, infinity),
    );
    let (mut all_finite, mut k) = (true, 0);
    while k + lanes <= len {
        let position = V3::new(W::load(px, k), W::load(py, k), W::load(pz, k));
        let velocity = V3::new(W::load(vx, k), W::load(vy, k), W::load(vz, k));
        let radius = W::load(radii, k);
        let (row_low, row_high) = path_box(position, velocity, radius, lanes_dt);
        if W::bits(finite_path_box(row_low, row_high, radius)) == every_lane {
            low = V3::new(
                lanes::min(low.x, row_low.x),
                lanes::min(low.y, row_low.y),
                lanes::min(low.z, row_low.z),
            );
            high = V3::new(
                lanes::max(high.x, row_high.x),
                lanes::max(high.y, row_high.y),
                lanes::max(high.z, row_high.z),
            );
        } else {
            all_finite = false;
        }
        k += lanes;
    }
    let mut lo = Vec3::new(low.x.min_lane(), low.y.min_lane(), low.z.min_lane());
    let mut hi = Vec3::new(high.x.max_lane(), high.y.max_lane(), high.z.max_lane());
    for i in k..len {
        let (position, velocity) = (V3::new(px[i], py[i], pz[i]), V3::new(vx[i], vy[i], vz[i]));
        let (point_low, point_high) = path_box::<f32>(position, velocity, radii[i], dt);
        if finite_path_box(point_low, point_high, radii[i]) {
            (lo, hi) = (lo.min(point_low.into()), hi.max(point_high.into()));
        } else {
            all_finite = false;
        }
    }
    if !lo.cmple(hi).all() {
        return (None, all_finite);
    }
    let margin = 1e-4 * (1.0 + lo.abs().max(hi.abs()).max_element());
    let (lo, hi) = (lo - Vec3::splat(margin), hi + Vec3::splat(margin));
    ((lo.is_finite() && hi.is_finite()).then_some((lo, hi)), all_finite)
}

/// A row of points (one per lane) through every box in scene order, as
/// [`collide_point_with_scene`] takes each point: the lanes the boxes may touch and that are not
/// `pinned` take each box's result, the others keep theirs; each contact told to `recorder`
/// (with the row's `inverse_masses`). Returns the row and its contacts.
#[inline(always)]
fn collide_row_with_scene<W: Real, R: ContactRecorder>(
    (mut position, mut velocity, radius, inverse_masses): (V3<W>, V3<W>, W, W),
    pinned: W::Mask,
    (friction, boxes, dt): (f32, &[BoxCollider], f32),
    recorder: &mut R,
) -> (V3<W>, V3<W>, u32) {
    let dt = W::splat(dt);
    // The lanes some box may touch (the others would come through every box unchanged anyway).
    let mut may_touch = lanes::no_lane::<W>();
    for collider in boxes {
        may_touch = W::or(
            may_touch,
            W::and_not(
                lanes::every_lane::<W>(),
                misses_box(position, velocity, radius, collider, dt),
            ),
        );
    }
    let active = W::and_not(may_touch, pinned);
    let mut touched = 0;
    for (b, collider) in boxes.iter().enumerate() {
        let (mut p, mut v) = (position, velocity);
        let touches = W::and(
            collide_point_with_box_of(&mut p, &mut v, radius, friction, collider, dt),
            active,
        );
        let before = velocity;
        position = V3::select(active, p, position);
        velocity = V3::select(active, v, velocity);
        touched += W::bits(touches).count_ones();
        recorder.lanes::<W>(ColliderKind::Box, b, touches, (before, velocity), inverse_masses);
    }
    (position, velocity, touched)
}

/// Bounds of a row's point boxes swept along this step's path (where each point is and where
/// its velocity takes it, grown by its radius), widened a little for the rounding of the
/// box-relative arithmetic in [`collide_point_with_box`]. `None` if a lane is not finite.
#[inline(always)]
pub(super) fn swept_bounds<W: Real>(position: V3<W>, velocity: V3<W>, radius: W, dt: f32) -> Option<(Vec3, Vec3)> {
    let end = position + velocity.scale(W::splat(dt));
    // Plain inlined functions rather than closures, which would not inherit the target features.
    let x = axis_bounds(position.x, end.x, radius);
    let y = axis_bounds(position.y, end.y, radius);
    let z = axis_bounds(position.z, end.z, radius);
    let every_lane = lanes::first_lanes::<W>(W::LANES);
    // A negative or NaN radius would invert or hide the bounds: such rows test every box.
    let sized = W::bits(radius.ge(W::splat(0.0)));
    let (lo, hi) = (Vec3::new(x.0, y.0, z.0), Vec3::new(x.1, y.1, z.1));
    if x.2 & y.2 & z.2 & sized != every_lane {
        return None;
    }
    let margin = 1e-4 * (1.0 + lo.abs().max(hi.abs()).max_element());
    let (lo, hi) = (lo - Vec3::splat(margin), hi + Vec3::splat(margin));
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

/// The lowest and highest of `start` and `end` less and plus `radius` over the lanes, and the
/// lanes (as bits) where both are defined.
#[inline(always)]
fn axis_bounds<W: Real>(start: W, end: W, radius: W) -> (f32, f32, u32) {
    let (lo, hi) = (lanes::min(start, end), lanes::max(start, end));
    let defined = W::and(start.defined(), end.defined());
    ((lo - radius).min_lane(), (hi + radius).max_lane(), W::bits(defined))
}

/// The lanes of a row that one of `boxes` may touch. (The iterator only picks boxes: the lane
/// arithmetic is in this function's own body, which inherits the vector target features.)
#[inline(always)]
fn boxes_may_touch<'a, W: Real>(
    position: V3<W>,
    velocity: V3<W>,
    radius: W,
    boxes: impl Iterator<Item = &'a BoxCollider>,
    dt: f32,
) -> W::Mask {
    let (dt, every_lane) = (W::splat(dt), lanes::every_lane::<W>());
    let mut may_touch = lanes::no_lane::<W>();
    for collider in boxes {
        may_touch = W::or(
            may_touch,
            W::and_not(every_lane, misses_box(position, velocity, radius, collider, dt)),
        );
    }
    may_touch
}

/// Rows with at least this many lanes that a listed box may touch go through their boxes in
/// lanes; the others point by point.
const ROW_IN_LANES_FROM: u32 = 4;

/// The lanes `active` of a row through its `listed` boxes (ascending) in lanes, each lane
/// keeping its own result of each box in turn, as [`collide_point_with_listed`] takes one point:
/// that is the same result as long as a lane's path stays within the row's swept `bounds`, which
/// the list was made for. A lane that a box leaves outside them stops there, with that box in
/// `moved_by[lane]`, to go on alone. Returns the contacts and those lanes, as bits.
#[inline(always)]
fn collide_row_with_listed<W: Real, R: ContactRecorder>(
    (position, velocity, radius, inverse_masses): (&mut V3<W>, &mut V3<W>, W, W),
    mut active: W::Mask,
    scene: &PieceScene,
    (listed, (lo, hi)): (&[u32], (Vec3, Vec3)),
    moved_by: &mut [usize; 32],
    recorder: &mut R,
) -> (u32, u32) {
    let PieceScene {
        friction, boxes, dt, ..
    } = *scene;
    let (row_lo, row_hi) = (
        V3::new(W::splat(lo.x), W::splat(lo.y), W::splat(lo.z)),
        V3::new(W::splat(hi.x), W::splat(hi.y), W::splat(hi.z)),
    );
    let (lanes_dt, mut touched, mut escaped) = (W::splat(dt), 0, 0);
    for &b in listed {
        let collider = &boxes[b as usize];
        let (mut p, mut v) = (*position, *velocity);
        let touches = W::and(
            collide_point_with_box_of(&mut p, &mut v, radius, friction, collider, lanes_dt),
            active,
        );
        let before = *velocity;
        *position = V3::select(active, p, *position);
        *velocity = V3::select(active, v, *velocity);
        touched += W::bits(touches).count_ones();
        recorder.lanes::<W>(
            ColliderKind::Box,
            b as usize,
            touches,
            (before, *velocity),
            inverse_masses,
        );
        let left = W::and_not(
            active,
            paths_within(*position, *velocity, radius, lanes_dt, row_lo, row_hi),
        );
        let mut left_bits = W::bits(left);
        if left_bits != 0 {
            escaped |= left_bits;
            active = W::and_not(active, left);
            while left_bits != 0 {
                moved_by[left_bits.trailing_zeros() as usize] = b as usize;
                left_bits &= left_bits - 1;
            }
        }
    }
    (touched, escaped)
}

/// The lanes whose point box swept along this step's path, widened as [`swept_bounds`] widens
/// one point's, lies within `lo..=hi` (never a lane that is not finite).
#[inline(always)]
fn paths_within<W: Real>(position: V3<W>, velocity: V3<W>, radius: W, dt: W, lo: V3<W>, hi: V3<W>) -> W::Mask {
    let (low, high) = path_box(position, velocity, radius, dt);
    let (low_x, low_y, low_z, high_x, high_y, high_z) = (low.x, low.y, low.z, high.x, high.y, high.z);
    let largest = lanes::max(
        lanes::max(
            lanes::max(low_x.abs(), high_x.abs()),
            lanes::max(low_y.abs(), high_y.abs()),
        ),
        lanes::max(low_z.abs(), high_z.abs()),
    );
    let margin = W::splat(1e-4) * (W::splat(1.0) + largest);
    W::and(
        W::and(
            W::and((low_x - margin).ge(lo.x), (high_x + margin).le(hi.x)),
            W::and((low_y - margin).ge(lo.y), (high_y + margin).le(hi.y)),
        ),
        W::and((low_z - margin).ge(lo.z), (high_z + margin).le(hi.z)),
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::collision::{ColliderContacts, ColliderTally, FrameContacts, LocalTally, SceneIndices};
    use proptest::prelude::*;

    /// What `local` recorded, as a report over a step of `dt` (of `boxes` boxes and `shapes`
    /// shaped colliders).
    pub(crate) fn report_of(local: &mut LocalTally, (boxes, shapes): (usize, usize), dt: f32) -> ColliderContacts {
        let tally = ColliderTally::new(boxes, shapes);
        local.flush_into(&tally, SceneIndices::default());
        let mut frame = FrameContacts::default();
        tally.take_step_into(&mut frame);
        frame.finish(dt)
    }

    /// Per point, every box in scene order: what the other architectures run.
    fn one_point_at_a_time(
        points: &[(Vec3, Vec3, f32, f32)],
        boxes: &[BoxCollider],
        friction: f32,
        dt: f32,
    ) -> (Vec<[u32; 6]>, u32, ColliderContacts) {
        let (mut touched, mut recorder) = (0, LocalTally::default());
        let state = points
            .iter()
            .map(|&(mut p, mut v, radius, inverse_mass)| {
                if inverse_mass != 0.0 {
                    recorder.point(inverse_mass);
                    let boxes = (boxes, 0);
                    touched +=
                        collide_point_with_boxes_recorded(&mut p, &mut v, radius, friction, boxes, dt, &mut recorder);
                }
                [p.x, p.y, p.z, v.x, v.y, v.z].map(f32::to_bits)
            })
            .collect();
        (state, touched, report_of(&mut recorder, (boxes.len(), 0), dt))
    }

    fn in_rows(
        points: &[(Vec3, Vec3, f32, f32)],
        boxes: &[BoxCollider],
        grid: Option<&BoxGrid>,
        friction: f32,
        dt: f32,
    ) -> (Vec<[u32; 6]>, u32, ColliderContacts) {
        let column = |f: fn(&(Vec3, Vec3, f32, f32)) -> f32| points.iter().map(f).collect::<Vec<f32>>();
        let (mut px, mut py, mut pz) = (column(|p| p.0.x), column(|p| p.0.y), column(|p| p.0.z));
        let (mut vx, mut vy, mut vz) = (column(|p| p.1.x), column(|p| p.1.y), column(|p| p.1.z));
        let (radii, inverse) = (column(|p| p.2), column(|p| p.3));
        let mut recorder = LocalTally::default();
        let touched = collide_points_with_scene(
            [&mut px, &mut py, &mut pz],
            [&mut vx, &mut vy, &mut vz],
            &radii,
            &inverse,
            (friction, boxes, grid),
            dt,
            &mut recorder,
        );
        let state = (0..points.len())
            .map(|i| [px[i], py[i], pz[i], vx[i], vy[i], vz[i]].map(f32::to_bits))
            .collect();
        (state, touched, report_of(&mut recorder, (boxes.len(), 0), dt))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Points falling and sliding through a field of small boxes (some moving, one large,
        /// some overlapping the points already), with and without the broad phase: the same
        /// bits, contacts and report of each box's contacts.
        #[test]
        fn the_broad_phase_changes_no_bit(
            field in prop::collection::vec((0.0f32..4.0, 0.0f32..1.0, 0.0f32..4.0, 0.02f32..0.3, 0u8..12), 16..80),
            raw in prop::collection::vec((0usize..1000, -1.6f32..1.6, -1.6f32..1.6, -1.6f32..1.6, -30.0f32..30.0, -30.0f32..30.0, -30.0f32..30.0, (0.0f32..0.05, 0u8..20)), 1..200),
        ) {
            let mut boxes: Vec<BoxCollider> = field
                .iter()
                .map(|&(x, y, z, half, kind)| BoxCollider {
                    center: Vec3::new(x, y, z),
                    half_extents: Vec3::new(half, half * 0.5, half * 1.5),
                    velocity: if kind == 0 { Vec3::new(2.0, 0.0, -1.0) } else { Vec3::ZERO },
                    friction: 0.2 + kind as f32 * 0.05,
                })
                .collect();
            boxes.insert(3, BoxCollider {
                center: Vec3::new(0.0, -50.0, 0.0),
                half_extents: Vec3::new(1000.0, 50.0, 1000.0),
                velocity: Vec3::ZERO,
                friction: 0.5,
            });
            // Each point near one of the boxes: inside, beside or about to enter it.
            let points: Vec<_> = raw
                .iter()
                .map(|&(near, x, y, z, vx, vy, vz, (radius, pinned))| {
                    let b = &boxes[near % boxes.len()];
                    let offset = Vec3::new(x, y, z) * b.half_extents.min(Vec3::splat(2.0));
                    (b.center + offset, Vec3::new(vx, vy, vz), radius, if pinned == 0 { 0.0 } else { 100.0 })
                })
                .collect();
            let mut grid = BoxGrid::default();
            grid.update(&boxes);
            prop_assert!(grid.gridded_colliders() > 0);
            // A long step, so that paths cross several boxes.
            let (friction, dt) = (0.4, 1.0 / 60.0);
            let expected = one_point_at_a_time(&points, &boxes, friction, dt);
            prop_assume!(expected.1 > 0, "a case without contacts tests nothing");
            prop_assert_eq!(&in_rows(&points, &boxes, None, friction, dt), &expected);
            prop_assert_eq!(&in_rows(&points, &boxes, Some(&grid), friction, dt), &expected);
        }
    }

    /// A fast moving box pushes a row of resting points out into the path of a static box far
    /// from where they were: the broad phase's list, made for where they were, does not hold
    /// that box, and the points must go on through every later box.
    #[test]
    fn a_point_a_moving_box_throws_meets_boxes_outside_its_list() {
        let small = |center: Vec3, velocity: Vec3| BoxCollider {
            center,
            half_extents: Vec3::splat(0.05),
            velocity,
            friction: 0.0,
        };
        let mut boxes: Vec<BoxCollider> = (0..20)
            .map(|i| small(Vec3::new(-5.0 - i as f32, 0.0, 0.0), Vec3::ZERO))
            .collect();
        boxes.push(small(Vec3::new(-0.04, 0.0, 0.4), Vec3::new(50.0, 0.0, 0.0)));
        boxes.push(small(Vec3::new(0.5, 0.0, 0.4), Vec3::ZERO));
        let points = vec![(Vec3::new(0.0, 0.0, 0.4), Vec3::ZERO, 0.01, 100.0); 16];
        let mut grid = BoxGrid::default();
        grid.update(&boxes);
        let dt = 1.0 / 60.0;
        let expected = one_point_at_a_time(&points, &boxes, 0.0, dt);
        assert_eq!(
            expected.1, 32,
            "every point is thrown by the moving box into the static one"
        );
        assert_eq!(in_rows(&points, &boxes, Some(&grid), 0.0, dt), expected);
    }
}

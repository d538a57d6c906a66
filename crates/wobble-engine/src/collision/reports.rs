//! Contact reports: for each collider, how many points touch it and the force they put on it.
//!
//! The contact stages tell a [`ContactRecorder`] of every point-collider contact the velocity
//! change it made; the unit recorder `()` keeps nothing and costs nothing (the stages are generic
//! over it). [`LocalTally`] keeps a piece of work's contacts, [`ColliderTally`] the step's, summed
//! in fixed point so that the sum does not depend on the order the pieces and threads add in:
//! the same bits in every architecture and on any number of threads.

use std::sync::atomic::{AtomicI64, AtomicU32, Ordering};

use glam::Vec3;

use crate::lanes::{Real, V3};

/// Impulses are summed in units of 2⁻³² N·s (range ±2³¹ N·s).
const IMPULSE_UNIT: f64 = 4_294_967_296.0;

/// Which kind of collider a contact is with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColliderKind {
    /// A scene box.
    Box,
    /// A shaped collider.
    Shape,
}

/// What the contact stages tell of each point-collider contact.
pub trait ContactRecorder {
    /// Whether anything is kept (the stages skip their bookkeeping where not).
    const RECORDS: bool;

    /// The point that the next contacts are of has this inverse mass.
    fn point(&mut self, inverse_mass: f32);

    /// The point touched collider `index` (of the list the stage was given) of `kind`, which
    /// changed its velocity by `velocity_change`.
    fn contact(&mut self, kind: ColliderKind, index: usize, velocity_change: Vec3);

    /// The lanes `touched` of a row touched collider `index` of `kind`, which took their
    /// velocities from `before` to `after`; `inverse_masses` of the row's points.
    #[inline(always)]
    fn lanes<W: Real>(
        &mut self,
        kind: ColliderKind,
        index: usize,
        touched: W::Mask,
        (before, after): (V3<W>, V3<W>),
        inverse_masses: W,
    ) {
        let mut bits = W::bits(touched);
        if !Self::RECORDS || bits == 0 {
            return;
        }
        let mut columns = [[0.0f32; 32]; 7];
        for (column, lanes) in
            columns
                .iter_mut()
                .zip([before.x, before.y, before.z, after.x, after.y, after.z, inverse_masses])
        {
            lanes.store(column, 0);
        }
        let [bx, by, bz, ax, ay, az, inverse] = &columns;
        while bits != 0 {
            let lane = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            self.point(inverse[lane]);
            let change = Vec3::new(ax[lane] - bx[lane], ay[lane] - by[lane], az[lane] - bz[lane]);
            self.contact(kind, index, change);
        }
    }
}

/// Keeps nothing.
impl ContactRecorder for () {
    const RECORDS: bool = false;

    #[inline(always)]
    fn point(&mut self, _: f32) {}

    #[inline(always)]
    fn contact(&mut self, _: ColliderKind, _: usize, _: Vec3) {}
}

/// One collider's contacts in a tally: how many, and the impulse they gave the points, in fixed
/// point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Tallied {
    contacts: u32,
    impulse: [i64; 3],
}

/// The contacts of one piece of work with each collider it touched, by the collider's index in
/// the lists the stage was given.
#[derive(Clone, Debug, Default)]
pub struct LocalTally {
    inverse_mass: f32,
    /// `(kind, index, tallied)`, the colliders in the order first touched.
    entries: Vec<(ColliderKind, u32, Tallied)>,
}

/// A contact's impulse on its point, `velocity_change / inverse_mass`, in fixed point (zero for a
/// point without inverse mass: a pinned point takes no momentum). Saturates past ±2³¹ N·s.
fn fixed_impulse(velocity_change: Vec3, inverse_mass: f32) -> [i64; 3] {
    if inverse_mass > 0.0 {
        velocity_change
            .to_array()
            .map(|c| (c as f64 / inverse_mass as f64 * IMPULSE_UNIT).round() as i64)
    } else {
        [0; 3]
    }
}

/// Where the stage's lists index the scene's: the boxes' and the shapes' scene indices, each
/// the identity where `None`.
#[derive(Clone, Copy, Debug, Default)]
pub struct SceneIndices<'a> {
    /// Scene index of each box of the stage's list.
    pub boxes: Option<&'a [u32]>,
    /// Scene index of each shaped collider of the stage's list.
    pub shapes: Option<&'a [u32]>,
}

impl LocalTally {
    /// Adds everything kept to `tally`, the indices mapped through `indices`, and empties itself.
    pub fn flush_into(&mut self, tally: &ColliderTally, indices: SceneIndices) {
        for (kind, index, tallied) in self.entries.drain(..) {
            if let Some(cell) = tally.cell(kind, index as usize, indices) {
                cell.add(tallied);
            }
        }
    }
}

/// Records one point's contacts straight into a step's tally, the indices mapped to the scene's:
/// what the architectures that take a point at a time use (nothing kept between points).
#[derive(Debug)]
pub struct PointTally<'a> {
    tally: &'a ColliderTally,
    indices: SceneIndices<'a>,
    inverse_mass: f32,
}

impl<'a> PointTally<'a> {
    /// Records into `tally`, mapping the stage's indices through `indices`.
    pub fn new(tally: &'a ColliderTally, indices: SceneIndices<'a>) -> Self {
        Self {
            tally,
            indices,
            inverse_mass: 0.0,
        }
    }
}

impl ContactRecorder for PointTally<'_> {
    const RECORDS: bool = true;

    #[inline]
    fn point(&mut self, inverse_mass: f32) {
        self.inverse_mass = inverse_mass;
    }

    fn contact(&mut self, kind: ColliderKind, index: usize, velocity_change: Vec3) {
        if let Some(cell) = self.tally.cell(kind, index, self.indices) {
            cell.add(Tallied {
                contacts: 1,
                impulse: fixed_impulse(velocity_change, self.inverse_mass),
            });
        }
    }
}

impl ContactRecorder for LocalTally {
    const RECORDS: bool = true;

    #[inline]
    fn point(&mut self, inverse_mass: f32) {
        self.inverse_mass = inverse_mass;
    }

    fn contact(&mut self, kind: ColliderKind, index: usize, velocity_change: Vec3) {
        let index = index as u32;
        // A piece touches few colliders, the last one most often.
        let position = match self.entries.iter().rposition(|e| e.0 == kind && e.1 == index) {
            Some(k) => k,
            None => {
                self.entries.push((kind, index, Tallied::default()));
                self.entries.len() - 1
            }
        };
        let tallied = &mut self.entries[position].2;
        tallied.contacts += 1;
        for (sum, value) in tallied
            .impulse
            .iter_mut()
            .zip(fixed_impulse(velocity_change, self.inverse_mass))
        {
            *sum = sum.saturating_add(value);
        }
    }
}

/// One collider's cell of a [`ColliderTally`].
#[derive(Debug, Default)]
struct TallyCell {
    contacts: AtomicU32,
    impulse: [AtomicI64; 3],
}

impl TallyCell {
    fn add(&self, tallied: Tallied) {
        self.contacts.fetch_add(tallied.contacts, Ordering::Relaxed);
        for (sum, value) in self.impulse.iter().zip(tallied.impulse) {
            sum.fetch_add(value, Ordering::Relaxed);
        }
    }

    fn take(&self) -> Tallied {
        Tallied {
            contacts: self.contacts.swap(0, Ordering::Relaxed),
            impulse: self.impulse.each_ref().map(|sum| sum.swap(0, Ordering::Relaxed)),
        }
    }
}

/// One step's contacts with every collider of a scene, which pieces of work on any thread add
/// to.
#[derive(Debug, Default)]
pub struct ColliderTally {
    boxes: Vec<TallyCell>,
    shapes: Vec<TallyCell>,
}

impl ColliderTally {
    /// An empty tally of `boxes` boxes and `shapes` shaped colliders.
    pub fn new(boxes: usize, shapes: usize) -> Self {
        Self {
            boxes: (0..boxes).map(|_| TallyCell::default()).collect(),
            shapes: (0..shapes).map(|_| TallyCell::default()).collect(),
        }
    }

    /// The cell of collider `index` of the stage's list of `kind`, mapped through `indices`
    /// (`None` past the scene's colliders).
    fn cell(&self, kind: ColliderKind, index: usize, indices: SceneIndices) -> Option<&TallyCell> {
        let (map, cells) = match kind {
            ColliderKind::Box => (indices.boxes, &self.boxes),
            ColliderKind::Shape => (indices.shapes, &self.shapes),
        };
        let scene_index = match map {
            Some(map) => *map.get(index)? as usize,
            None => index,
        };
        cells.get(scene_index)
    }

    /// Moves the step's contacts into `frame` (one entry per box, then per shaped collider, as
    /// [`ColliderContacts::boxes`] and [`ColliderContacts::shapes`] keep them) and empties the
    /// tally: the contact counts replace the frame's, the impulses add to them.
    pub fn take_step_into(&self, frame: &mut FrameContacts) {
        frame.boxes.resize(self.boxes.len(), StepSum::default());
        frame.shapes.resize(self.shapes.len(), StepSum::default());
        for (cells, sums) in [(&self.boxes, &mut frame.boxes), (&self.shapes, &mut frame.shapes)] {
            for (cell, sum) in cells.iter().zip(sums.iter_mut()) {
                let tallied = cell.take();
                sum.contacts = tallied.contacts;
                for (total, value) in sum.impulse.iter_mut().zip(tallied.impulse) {
                    *total = total.saturating_add(value);
                }
            }
        }
    }
}

/// The contacts of the steps of a frame so far, per collider.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameContacts {
    boxes: Vec<StepSum>,
    shapes: Vec<StepSum>,
}

/// A collider's contacts in the last step, and the impulse of the frame's steps, fixed point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct StepSum {
    contacts: u32,
    impulse: [i64; 3],
}

impl FrameContacts {
    /// The frame's report over `frame_time` seconds (forces of zero for a frame of no time), and
    /// empties itself for the next frame.
    pub fn finish(&mut self, frame_time: f32) -> ColliderContacts {
        let per_second = if frame_time > 0.0 { 1.0 / frame_time as f64 } else { 0.0 };
        let report = |sums: &mut Vec<StepSum>| -> Vec<ColliderContact> {
            sums.drain(..)
                .map(|sum| {
                    let impulse = sum.impulse.map(|c| c as f64 / IMPULSE_UNIT);
                    // The points' momentum gain is the collider's loss: the force on the collider
                    // is the opposite of the impulse the points took, per unit time.
                    let force = impulse.map(|c| (-c * per_second) as f32);
                    ColliderContact {
                        contacts: sum.contacts,
                        force: Vec3::from_array(force) + Vec3::ZERO,
                    }
                })
                .collect()
        };
        ColliderContacts {
            boxes: report(&mut self.boxes),
            shapes: report(&mut self.shapes),
        }
    }
}

/// What the bodies did to one collider over a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ColliderContact {
    /// How many points touched it in the frame's last step.
    pub contacts: u32,
    /// The mean force the points put on it over the frame, newtons: the momentum its contacts
    /// took from them, over the frame's time.
    pub force: Vec3,
}

/// Every collider's contacts over a frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColliderContacts {
    /// Per scene box, in scene order.
    pub boxes: Vec<ColliderContact>,
    /// Per shaped collider, in scene order.
    pub shapes: Vec<ColliderContact>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impulses_sum_to_the_same_bits_in_any_order_and_give_the_force_on_the_collider() {
        let changes = [
            Vec3::new(0.0, 0.3, 0.01),
            Vec3::new(0.1, 0.2, 0.0),
            Vec3::new(-0.05, 1e-6, 0.0),
        ];
        let tally_of = |order: &[usize]| {
            let tally = ColliderTally::new(1, 2);
            for &k in order {
                let mut local = LocalTally::default();
                local.point(100.0);
                local.contact(ColliderKind::Shape, 1, changes[k]);
                local.flush_into(&tally, SceneIndices::default());
            }
            let mut frame = FrameContacts::default();
            tally.take_step_into(&mut frame);
            frame.finish(0.5)
        };
        let (one, other) = (tally_of(&[0, 1, 2]), tally_of(&[2, 0, 1]));
        assert_eq!(one, other);
        assert_eq!(one.shapes[1].contacts, 3);
        assert_eq!(one.boxes[0], ColliderContact::default());
        let expected = -(changes.iter().sum::<Vec3>() / 100.0) / 0.5;
        assert!(
            (one.shapes[1].force - expected).length() < 1e-6,
            "{}",
            one.shapes[1].force
        );
    }

    #[test]
    fn a_frame_keeps_the_last_steps_count_and_every_steps_impulse() {
        let tally = ColliderTally::new(1, 0);
        let mut frame = FrameContacts::default();
        for contacts in [3, 1] {
            let mut local = LocalTally::default();
            local.point(1.0);
            for _ in 0..contacts {
                local.contact(ColliderKind::Box, 0, Vec3::Y);
            }
            local.flush_into(&tally, SceneIndices::default());
            tally.take_step_into(&mut frame);
        }
        let report = frame.finish(1.0);
        assert_eq!(report.boxes[0].contacts, 1);
        assert!((report.boxes[0].force - Vec3::new(0.0, -4.0, 0.0)).length() < 1e-6);
        assert_eq!(frame, FrameContacts::default(), "finishing empties the frame");
    }
}

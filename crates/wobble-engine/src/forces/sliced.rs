//! The force stage over springs in slices ([`SpringSlices`]): each point's spring forces, its
//! external force and its velocity update, for a row of points at once in vector lanes, the
//! other ends read with gathers.
//!
//! It runs the same formula functions as every other architecture, each point's springs in row
//! order (ascending other end), so its results are the bits of the one-point path.

use super::banded::load3;
use super::{PackedPoints, external_force_of, spring_force_of};
use crate::integration::integrate_velocity_of;
use crate::lanes::{Real, V3, run_in_widest_lanes};
use crate::topology::SpringSlices;

/// What the sliced force stage reads: the springs, and the points (point `i` at `i`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlicedForces<'a> {
    /// The springs.
    pub slices: &'a SpringSlices,
    /// The points and the body's settings.
    pub points: PackedPoints<'a>,
}

/// Writes the velocity after this step's forces of points `first..first + len` into `out`
/// (three columns of `len` values each). `first` is a multiple of [`SpringSlices::SLICE`].
pub(crate) fn sliced_velocities(forces: &SlicedForces, first: usize, out: [&mut [f32]; 3]) {
    run_in_widest_lanes(SlicedRows { forces, first, out })
}

/// [`sliced_velocities`] as a loop over rows of lanes.
struct SlicedRows<'a, 'b> {
    forces: &'a SlicedForces<'a>,
    first: usize,
    out: [&'b mut [f32]; 3],
}

crate::lane_kernel!(SlicedRows<'_, '_> => (), |kernel| sliced_in_lanes::<W>(kernel.forces, kernel.first, kernel.out));

#[inline(always)]
fn sliced_in_lanes<W: Real>(forces: &SlicedForces, first: usize, out: [&mut [f32]; 3]) {
    let [ox, oy, oz] = out;
    let (len, lanes, points) = (ox.len(), W::LANES, forces.slices.point_count());
    // Every bound the unchecked loads and gathers below rely on, checked once: the points are
    // in every array, and the slices' other ends are points of the body (their invariant).
    assert!(
        first.is_multiple_of(SpringSlices::SLICE) && first + len <= points && SpringSlices::SLICE.is_multiple_of(lanes),
        "the sliced stage starts at a slice and stays within the body"
    );
    let arrays = forces.points.positions.iter().chain(&forces.points.velocities);
    let mut arrays = arrays
        .copied()
        .chain([forces.points.masses, forces.points.inverse_masses]);
    assert!(
        arrays.all(|a| a.len() >= points),
        "the sliced stage's arrays hold every point"
    );
    let whole = len / lanes * lanes;
    for k in (0..whole).step_by(lanes) {
        // SAFETY: `first + k + lanes <= first + len <= points`.
        let v = unsafe { velocity::<W>(forces, first + k) };
        v.x.store(ox, k);
        v.y.store(oy, k);
        v.z.store(oz, k);
    }
    // A last partial row, one point at a time.
    for k in whole..len {
        // SAFETY: `first + k < points`.
        let v = unsafe { velocity::<f32>(forces, first + k) };
        (ox[k], oy[k], oz[k]) = (v.x, v.y, v.z);
    }
}

/// New velocity of the row of points at `i` (within one slice): external force, then each
/// point's springs in entry order, which is ascending order of the other end.
///
/// # Safety
/// `i + W::LANES <= points`, every array of `f` holds every point, `W::LANES` divides the slice.
#[inline(always)]
unsafe fn velocity<W: Real>(f: &SlicedForces, i: usize) -> V3<W> {
    let slices = f.slices;
    // SAFETY (loads): the caller's bounds.
    let (position, velocity, mass) = unsafe {
        (
            load3::<W>(f.points.positions, i),
            load3::<W>(f.points.velocities, i),
            W::load_unchecked(f.points.masses, i),
        )
    };
    let mut total = external_force_of(mass, velocity, V3::splat(f.points.gravity), W::splat(f.points.drag));
    let damping = W::splat(f.points.damping);
    let (start, width) = slices.columns(i / SpringSlices::SLICE);
    let lane = i % SpringSlices::SLICE;
    for k in 0..width {
        let entry = start + k * SpringSlices::SLICE + lane;
        // SAFETY: a slice's columns hold `SLICE` entries each, and the lanes from `lane` stay
        // within the slice; the other ends are points of the body, which every array holds.
        unsafe {
            let rest = W::load_unchecked(slices.rest(), entry);
            let present = rest.defined();
            if !W::any(present) {
                continue;
            }
            let other = V3::new(
                W::gather_unchecked(f.points.positions[0], slices.other(), entry),
                W::gather_unchecked(f.points.positions[1], slices.other(), entry),
                W::gather_unchecked(f.points.positions[2], slices.other(), entry),
            );
            let other_velocity = V3::new(
                W::gather_unchecked(f.points.velocities[0], slices.other(), entry),
                W::gather_unchecked(f.points.velocities[1], slices.other(), entry),
                W::gather_unchecked(f.points.velocities[2], slices.other(), entry),
            );
            let stiffness = W::load_unchecked(slices.stiffness(), entry);
            let force = spring_force_of(position, velocity, other, other_velocity, rest, stiffness, damping);
            total = V3::select(present, total + force, total);
        }
    }
    // SAFETY: the caller's bounds.
    let inverse_mass = unsafe { W::load_unchecked(f.points.inverse_masses, i) };
    integrate_velocity_of(velocity, total, inverse_mass, W::splat(f.points.dt))
}

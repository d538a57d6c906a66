//! The force stage over springs in bands ([`SpringBands`]): each point's spring forces, its
//! external force and its velocity update, for a row of points at once in vector lanes.
//!
//! It runs the same formula functions as every other architecture ([`spring_force_of`],
//! [`external_force_of`], [`integrate_velocity_of`]) with the springs of each point in the same
//! order (ascending other end), so its results are the bits of the one-point path.

use super::{PackedPoints, external_force_of, spring_force_of};
use crate::integration::integrate_velocity_of;
use crate::lanes::{Real, V3, run_in_widest_lanes};
use crate::topology::SpringBands;

/// What the banded force stage reads: the springs, and the points in padded arrays (point `i` at
/// `bands.padding() + i`, ghost points zero).
#[derive(Clone, Copy, Debug)]
pub(crate) struct BandedForces<'a> {
    /// The springs.
    pub bands: &'a SpringBands,
    /// The points and the body's settings.
    pub points: PackedPoints<'a>,
}

/// Writes the velocity after this step's forces of the padded indices `start..start + len` into
/// `out` (three columns of `len` values each). `start` is at least `bands.padding()` and a
/// multiple of [`SpringBands::ALIGN`] (the ring's rows must fall on its places), and the range ends
/// within the points rounded up to `ALIGN`: what the packed architecture passes.
pub(crate) fn banded_velocities(forces: &BandedForces, start: usize, out: [&mut [f32]; 3]) {
    run_in_widest_lanes(BandedRows { forces, start, out })
}

/// [`banded_velocities`] as a loop over rows of lanes.
struct BandedRows<'a, 'b> {
    forces: &'a BandedForces<'a>,
    start: usize,
    out: [&'b mut [f32]; 3],
}

crate::lane_kernel!(BandedRows<'_, '_> => (), |kernel| banded_in_lanes::<W>(kernel.forces, kernel.start, kernel.out));

#[inline(always)]
fn banded_in_lanes<W: Real>(forces: &BandedForces, start: usize, out: [&mut [f32]; 3]) {
    let [ox, oy, oz] = out;
    let (len, lanes, padding) = (ox.len(), W::LANES, forces.bands.padding());
    let whole = len / lanes * lanes;
    // The bounds of every row read below, checked once here so that the loads in the loop need
    // not be: rows start at `start - padding` or later and, with their farthest neighbour
    // (`padding` ahead), end by `start + len + padding` (whole rows by `start + whole + padding`;
    // the tail's one-lane loads are checked anyway).
    assert!(
        start >= padding && start.is_multiple_of(SpringBands::ALIGN) && padding.is_multiple_of(lanes),
        "the banded stage starts at a whole row after the padding"
    );
    let end = start + len + padding;
    let arrays = forces.points.positions.iter().chain(&forces.points.velocities);
    let arrays = arrays
        .copied()
        .chain([forces.points.masses, forces.points.inverse_masses]);
    let bands = (0..forces.bands.offsets().len()).map(|o| forces.bands.rest(o));
    assert!(
        arrays.chain(bands).all(|a| a.len() >= end),
        "the banded stage's arrays hold the rows it reads"
    );
    // Taken out of the thread-local rather than used in a closure: closures would not inherit
    // this function's vector target features.
    let mut buffer = RING.take();
    let mut ring = SpringRing::new(&mut buffer, forces.bands, lanes);
    // The springs whose lower end lies before this chunk (less than `padding` before).
    let mut i = start - padding;
    while i < start {
        // SAFETY: `start - padding <= i` and `i + padding + lanes <= start + padding <= end`.
        unsafe { ring.compute::<W>(forces, i) };
        i += lanes;
    }
    for k in (0..whole).step_by(lanes) {
        // SAFETY: `start <= start + k` and `start + k + padding + lanes <= end`.
        let v = unsafe {
            ring.compute::<W>(forces, start + k);
            ring.velocity::<W>(forces, start + k)
        };
        v.x.store(ox, k);
        v.y.store(oy, k);
        v.z.store(oz, k);
    }
    // A last partial row, one point at a time through the same ring.
    for k in whole..len {
        // SAFETY: one lane at a time the loads are checked (`f32` has no unchecked load).
        let v = unsafe {
            ring.compute::<f32>(forces, start + k);
            ring.velocity::<f32>(forces, start + k)
        };
        (ox[k], oy[k], oz[k]) = (v.x, v.y, v.z);
    }
    RING.set(buffer);
}

thread_local! {
    /// Each thread's spring ring (see [`SpringRing`]), kept between steps so that the stage
    /// allocates only when a body needs a larger one.
    static RING: std::cell::Cell<Vec<f32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// The forces of the springs whose lower end is among the last points visited, by offset: each
/// spring's force is computed once, at its lower end, and read back negated at its upper end
/// (exactly the force computed from that end: [`spring_force_of`] is antisymmetric to the bit).
///
/// Point `i`'s forces sit at place `i % places`; the first row of lanes is mirrored after the last
/// place so that a row read at any place is contiguous.
struct SpringRing<'a> {
    buffer: &'a mut [f32],
    places: usize,
    lanes: usize,
    offsets: usize,
}

impl<'a> SpringRing<'a> {
    fn new(buffer: &'a mut Vec<f32>, bands: &SpringBands, lanes: usize) -> Self {
        // Room for the farthest backward neighbour, the current row and one more.
        let places = (bands.padding() + 2 * lanes).next_multiple_of(lanes);
        let needed = bands.offsets().len() * 3 * (places + lanes);
        if buffer.len() < needed {
            buffer.resize(needed, 0.0);
        }
        Self {
            buffer: &mut buffer[..needed],
            places,
            lanes,
            offsets: bands.offsets().len(),
        }
    }

    /// Start of offset `o`'s component `c`.
    #[inline(always)]
    fn column(&self, o: usize, c: usize) -> usize {
        (o * 3 + c) * (self.places + self.lanes)
    }

    /// Computes and keeps the forward springs of the row at padded index `i`.
    ///
    /// # Safety
    /// Every array of `f` holds `i + padding + W::LANES` values, and `W::LANES` is at most the
    /// ring's lanes.
    #[inline(always)]
    unsafe fn compute<W: Real>(&mut self, f: &BandedForces, i: usize) {
        // SAFETY (loads): the rows at `i` and at `i + d` (`d <= padding`) are in every array.
        let (position, velocity) = unsafe { (load3::<W>(f.points.positions, i), load3::<W>(f.points.velocities, i)) };
        let damping = W::splat(f.points.damping);
        let place = i % self.places;
        for (o, &d) in f.bands.offsets().iter().enumerate() {
            let rest = unsafe { W::load_unchecked(f.bands.rest(o), i) };
            if !W::any(rest.defined()) {
                continue;
            }
            let j = i + d as usize;
            let (other, other_velocity) = unsafe { (load3(f.points.positions, j), load3(f.points.velocities, j)) };
            let force = spring_force_of(
                position,
                velocity,
                other,
                other_velocity,
                rest,
                W::splat(f.bands.stiffness(o)),
                damping,
            );
            // SAFETY: `place < places`; the lanes as the caller guarantees.
            unsafe {
                self.keep(o, 0, place, force.x);
                self.keep(o, 1, place, force.y);
                self.keep(o, 2, place, force.z);
            }
        }
    }

    /// Stores component `c` of offset `o`'s forces at `place`, and in the mirror for the first row.
    ///
    /// # Safety
    /// `W::LANES` is at most the ring's lanes, `place < places`, `o` one of the body's offsets.
    #[inline(always)]
    unsafe fn keep<W: Real>(&mut self, o: usize, c: usize, place: usize, value: W) {
        debug_assert!(W::LANES <= self.lanes && place < self.places && o < self.offsets);
        let column = self.column(o, c);
        // SAFETY: a column holds `places + lanes` values (the constructor sized the buffer for
        // every offset's three columns), and by the caller's bounds the lanes fit.
        unsafe { value.store_unchecked(self.buffer, column + place) };
        if place == 0 {
            // SAFETY: as above, the mirror being the column's last `lanes` values.
            unsafe { value.store_unchecked(self.buffer, column + self.places) };
        }
    }

    /// The force of offset `o`'s spring whose lower end is the row at padded index `i`.
    ///
    /// # Safety
    /// `W::LANES` is at most the ring's lanes, `o` one of the body's offsets.
    #[inline(always)]
    unsafe fn force<W: Real>(&self, o: usize, i: usize) -> V3<W> {
        debug_assert!(W::LANES <= self.lanes && o < self.offsets);
        let place = i % self.places;
        let column = |c| self.column(o, c) + place;
        // SAFETY: as in `keep`: `place < places`, a column holds `places + lanes` values.
        unsafe {
            V3::new(
                W::load_unchecked(self.buffer, column(0)),
                W::load_unchecked(self.buffer, column(1)),
                W::load_unchecked(self.buffer, column(2)),
            )
        }
    }

    /// New velocity of the row at padded index `m`, its springs in ascending order of the other
    /// end (as spring lists give them to [`point_force`](super::point_force)).
    ///
    /// # Safety
    /// `m >= padding`, every array of `f` holds `m + W::LANES` values, and `W::LANES` is at most
    /// the ring's lanes.
    #[inline(always)]
    unsafe fn velocity<W: Real>(&self, f: &BandedForces, m: usize) -> V3<W> {
        // SAFETY (loads): the rows at `m` and at `m - d` (`d <= padding <= m`) are in every array.
        let velocity = unsafe { load3::<W>(f.points.velocities, m) };
        let mass = unsafe { W::load_unchecked(f.points.masses, m) };
        let mut total = external_force_of(mass, velocity, V3::splat(f.points.gravity), W::splat(f.points.drag));
        let offsets = f.bands.offsets();
        for o in (0..offsets.len()).rev() {
            let lower = m - offsets[o] as usize;
            let present = unsafe { W::load_unchecked(f.bands.rest(o), lower) }.defined();
            if W::any(present) {
                total = V3::select(present, total + -unsafe { self.force::<W>(o, lower) }, total);
            }
        }
        for o in 0..offsets.len() {
            let present = unsafe { W::load_unchecked(f.bands.rest(o), m) }.defined();
            if W::any(present) {
                total = V3::select(present, total + unsafe { self.force::<W>(o, m) }, total);
            }
        }
        let inverse_mass = unsafe { W::load_unchecked(f.points.inverse_masses, m) };
        integrate_velocity_of(velocity, total, inverse_mass, W::splat(f.points.dt))
    }
}

/// The three columns at `k` (closures would not inherit the vector target features, so the
/// hot path is plain inlined functions).
///
/// # Safety
/// Each column holds `k + R::LANES` values.
#[inline(always)]
pub(super) unsafe fn load3<R: Real>(columns: [&[f32]; 3], k: usize) -> V3<R> {
    // SAFETY: the caller's bound.
    unsafe {
        V3::new(
            R::load_unchecked(columns[0], k),
            R::load_unchecked(columns[1], k),
            R::load_unchecked(columns[2], k),
        )
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::forces::point_force;
    use crate::integration::integrate_velocity;
    use crate::lanes::Lanes;
    use crate::topology::{RestLength, SpringGraph, SpringRule};

    /// A 26-neighbour lattice of 7 x 5 x 9 = 315 points (not a multiple of any lane count), its
    /// springs made at rest, then every point moved and set moving a little, one point pinned.
    struct Body {
        positions: Vec<Vec3>,
        velocities: Vec<Vec3>,
        masses: Vec<f32>,
        inverse: Vec<f32>,
        graph: SpringGraph,
    }

    fn body() -> Body {
        let (nx, ny, nz) = (7i32, 5i32, 9i32);
        let index = |x: i32, y: i32, z: i32| (x + nx * (y + ny * z)) as u32;
        let mut rest_positions = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    rest_positions.push(Vec3::new(x as f32, y as f32, z as f32) * 0.05);
                }
            }
        }
        let mut pairs = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    for (dx, dy, dz) in
                        (-1..=1).flat_map(|a| (-1..=1).flat_map(move |b| (-1..=1).map(move |c| (a, b, c))))
                    {
                        let (u, v, w) = (x + dx, y + dy, z + dz);
                        if (0..nx).contains(&u) && (0..ny).contains(&v) && (0..nz).contains(&w) {
                            pairs.push((index(x, y, z), index(u, v, w)));
                        }
                    }
                }
            }
        }
        let rule = SpringRule {
            stiffness: 100.0,
            rest_length: RestLength::Initial,
            weaken_by_degree: false,
        };
        let graph = SpringGraph::from_pairs(&rest_positions, &pairs, rule, None);
        let wobble = |i: usize, k: f32| (i as f32 * k).sin() * 0.004;
        let positions: Vec<Vec3> = rest_positions
            .iter()
            .enumerate()
            .map(|(i, p)| *p + Vec3::new(wobble(i, 1.3), wobble(i, 2.1), wobble(i, 0.7)))
            .collect();
        let velocities = (0..positions.len())
            .map(|i| Vec3::new(wobble(i, 0.9), -wobble(i, 1.7), wobble(i, 3.1)) * 100.0)
            .collect();
        let masses = vec![0.01; positions.len()];
        let mut inverse = vec![100.0; positions.len()];
        inverse[17] = 0.0;
        Body {
            positions,
            velocities,
            masses,
            inverse,
            graph,
        }
    }

    const GRAVITY: Vec3 = Vec3::new(0.0, -9.81, 0.0);
    const DAMPING: f32 = 0.1;
    const DRAG: f32 = 0.3;
    const DT: f32 = 1.0 / 600.0;

    /// The one-point path over spring lists, as every other architecture runs it.
    fn reference(b: &Body) -> Vec<[u32; 3]> {
        (0..b.positions.len())
            .map(|i| {
                let ends = b.graph.springs_of(i).iter().map(|l| {
                    let j = l.other as usize;
                    (b.positions[j], b.velocities[j], l.rest, l.stiffness)
                });
                let force = point_force(
                    b.masses[i],
                    b.positions[i],
                    b.velocities[i],
                    DAMPING,
                    GRAVITY,
                    DRAG,
                    ends,
                );
                integrate_velocity(b.velocities[i], force, b.inverse[i], DT)
                    .to_array()
                    .map(f32::to_bits)
            })
            .collect()
    }

    /// The banded path in two chunks (so the second starts with a halo), each run by `kernel`.
    fn banded(b: &Body, kernel: impl Fn(&BandedForces, usize, [&mut [f32]; 3])) -> Vec<[u32; 3]> {
        let bands = SpringBands::from_graph(&b.graph).expect("a lattice fits in bands");
        let (pad, len) = (bands.padding(), bands.padded_len());
        let column = |values: &[f32]| {
            let mut out = vec![0.0; len];
            out[pad..pad + values.len()].copy_from_slice(values);
            out
        };
        let split = |v: &[Vec3]| {
            let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) = (
                v.iter().map(|p| p.x).collect(),
                v.iter().map(|p| p.y).collect(),
                v.iter().map(|p| p.z).collect(),
            );
            [column(&x), column(&y), column(&z)]
        };
        let (p, v, m, inv) = (
            split(&b.positions),
            split(&b.velocities),
            column(&b.masses),
            column(&b.inverse),
        );
        let forces = BandedForces {
            bands: &bands,
            points: PackedPoints {
                positions: [&p[0], &p[1], &p[2]],
                velocities: [&v[0], &v[1], &v[2]],
                masses: &m,
                inverse_masses: &inv,
                damping: DAMPING,
                gravity: GRAVITY,
                drag: DRAG,
                dt: DT,
            },
        };
        let n = b.positions.len();
        // The second chunk ends at the last point: a partial row of lanes at its end.
        let end = pad + n;
        let mut out = [vec![0.0; len], vec![0.0; len], vec![0.0; len]];
        let [ox, oy, oz] = &mut out;
        let cut = pad + 160;
        kernel(&forces, pad, [&mut ox[pad..cut], &mut oy[pad..cut], &mut oz[pad..cut]]);
        kernel(&forces, cut, [&mut ox[cut..end], &mut oy[cut..end], &mut oz[cut..end]]);
        (0..n)
            .map(|i| [out[0][pad + i], out[1][pad + i], out[2][pad + i]].map(f32::to_bits))
            .collect()
    }

    #[test]
    fn every_lane_width_gives_the_bits_of_the_one_point_path() {
        let b = body();
        let expected = reference(&b);
        assert_eq!(banded(&b, banded_in_lanes::<f32>), expected, "one lane");
        assert_eq!(banded(&b, banded_in_lanes::<Lanes<8>>), expected, "8 portable lanes");
        assert_eq!(banded(&b, banded_in_lanes::<Lanes<16>>), expected, "16 portable lanes");
        assert_eq!(banded(&b, banded_velocities), expected, "the widest lanes this CPU has");
        #[cfg(target_arch = "x86_64")]
        {
            use crate::lanes::x86;
            let run = |f: &BandedForces, start: usize, out: [&mut [f32]; 3]| {
                let rows = BandedRows { forces: f, start, out };
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2, checked just above.
                    unsafe { x86::run_avx2(rows) }
                }
            };
            if std::arch::is_x86_feature_detected!("avx2") {
                assert_eq!(banded(&b, run), expected, "AVX2");
            }
        }
    }
}

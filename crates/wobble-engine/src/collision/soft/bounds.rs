//! Phase 1 of soft-soft contact: each body's bounds, and the bounds of the other bodies that
//! meet them (a body-level broad phase: bodies apart from each other cost nothing after this).

use glam::Vec3;

use super::ContactBody;
use crate::collision::filter::BodyPairFilter;
use crate::lanes::{Real, V3, run_in_widest_lanes};
use crate::parallel::{Workers, for_each_item};

/// The bodies' bounds of one step.
#[derive(Clone, Debug, Default)]
pub(super) struct BodyBounds {
    /// By body index: the union of the body's point boxes (`None` for a body not handed over).
    by_index: Vec<Option<(Vec3, Vec3)>>,
    /// Per contact body: its bounds and largest radius (`None` for no points).
    own: Vec<Option<((Vec3, Vec3), f32)>>,
    /// Per contact body: the bounds of the other bodies that meet its own.
    pub(super) others: Vec<Vec<(Vec3, Vec3)>>,
}

/// Where bodies meet: the box their near points lie in, the contact reach there and how many
/// points the bodies that meet have.
#[derive(Clone, Copy, Debug)]
pub(super) struct ContactRegion {
    pub lo: Vec3,
    pub hi: Vec3,
    pub reach: f32,
    pub points: usize,
}

impl BodyBounds {
    /// Finds every body's bounds (the bodies shared among `workers`), each body's list of the
    /// other bodies that meet it (and that `filter` lets touch it), and the region where they
    /// meet (`None` where no two meet).
    pub(super) fn find(
        &mut self,
        bodies: &[ContactBody<'_>],
        filter: &BodyPairFilter,
        workers: &dyn Workers,
    ) -> Option<ContactRegion> {
        self.own.clear();
        self.own.resize(bodies.len(), None);
        for_each_item(workers, &mut self.own, |k, own| {
            *own = body_bounds_and_largest_radius(bodies[k].positions, bodies[k].radii);
        });
        self.by_index.clear();
        for (body, own) in bodies.iter().zip(&self.own) {
            let b = body.index as usize;
            if self.by_index.len() <= b {
                self.by_index.resize(b + 1, None);
            }
            self.by_index[b] = match (self.by_index[b], own) {
                (Some((lo, hi)), Some(((olo, ohi), _))) => Some((lo.min(*olo), hi.max(*ohi))),
                (found, own) => found.or(own.map(|(bounds, _)| bounds)),
            };
        }
        self.others.resize_with(bodies.len(), Vec::new);
        self.others.truncate(bodies.len());
        self.meetings(bodies, filter)
    }

    /// Each body's list of the bodies whose bounds meet its own, and the region where they meet:
    /// a body's near points lie where its bounds meet theirs, widened by its largest radius; the
    /// region spans those meetings widened by twice the largest radius (room for the rounding),
    /// for contacts of up to that reach. A point outside the region is still exact (binning
    /// clamps it into the cells at the region's edge), it only shares them with more points.
    fn meetings(&mut self, bodies: &[ContactBody<'_>], filter: &BodyPairFilter) -> Option<ContactRegion> {
        let (mut lo, mut hi, mut reach, mut points) = (Vec3::INFINITY, Vec3::NEG_INFINITY, 0.0f32, 0);
        for ((body, own), others) in bodies.iter().zip(&self.own).zip(&mut self.others) {
            others.clear();
            let index = body.index as usize;
            let Some(((blo, bhi), largest)) = *own else {
                continue;
            };
            others.extend(self.by_index.iter().enumerate().filter_map(|(b, other)| {
                other.filter(|&(olo, ohi)| {
                    filter.allows(index as u32, b as u32) && blo.cmple(ohi).all() && bhi.cmpge(olo).all()
                })
            }));
            let widening = Vec3::splat(2.0 * largest);
            for &(olo, ohi) in others.iter() {
                (lo, hi) = (lo.min(blo.max(olo - widening)), hi.max(bhi.min(ohi + widening)));
            }
            if !others.is_empty() {
                (reach, points) = (reach.max(2.0 * largest), points + body.len());
            }
        }
        (points > 0).then_some(ContactRegion { lo, hi, reach, points })
    }
}

/// The box of a point: its centre less and plus its radius.
#[inline]
pub fn point_box(position: Vec3, radius: f32) -> (Vec3, Vec3) {
    (position - Vec3::splat(radius), position + Vec3::splat(radius))
}

/// Whether a point's box overlaps (closed) the bounds of a body other than its own: the
/// body-level broad phase, one point at a time.
#[inline]
pub fn near_another_body(bounds: &[Option<(Vec3, Vec3)>], body: u32, position: Vec3, radius: f32) -> bool {
    let (lo, hi) = point_box(position, radius);
    bounds.iter().enumerate().any(|(other, b)| {
        other != body as usize && b.is_some_and(|(blo, bhi)| boxes_overlap::<f32>(lo.into(), hi.into(), blo, bhi))
    })
}

/// Whether the box `lo..=hi` (one per lane) overlaps the closed box `blo..=bhi`.
#[inline(always)]
pub(crate) fn boxes_overlap<R: Real>(lo: V3<R>, hi: V3<R>, blo: Vec3, bhi: Vec3) -> R::Mask {
    let (blo, bhi) = (V3::<R>::splat(blo), V3::<R>::splat(bhi));
    let below = R::and(R::and(lo.x.le(bhi.x), lo.y.le(bhi.y)), lo.z.le(bhi.z));
    let above = R::and(R::and(hi.x.ge(blo.x), hi.y.ge(blo.y)), hi.z.ge(blo.z));
    R::and(below, above)
}

/// The bounds of a packed body's point boxes (the union of every point's centre less and plus
/// its radius), `None` for no points.
pub fn body_bounds(positions: [&[f32]; 3], radii: &[f32]) -> Option<(Vec3, Vec3)> {
    body_bounds_and_largest_radius(positions, radii).map(|(bounds, _)| bounds)
}

/// [`body_bounds`] and the largest radius of the body's points (0 for none; NaN radii are
/// passed over), found in the same pass.
pub fn body_bounds_and_largest_radius(positions: [&[f32]; 3], radii: &[f32]) -> Option<((Vec3, Vec3), f32)> {
    run_in_widest_lanes(BoundsOf { positions, radii })
}

struct BoundsOf<'a> {
    positions: [&'a [f32]; 3],
    radii: &'a [f32],
}

crate::lane_kernel!(BoundsOf<'_> => Option<((Vec3, Vec3), f32)>, |kernel| bounds_in_lanes::<W>(kernel));

/// [`body_bounds_and_largest_radius`], a row of lanes at a time, the rest one point at a time.
#[inline(always)]
fn bounds_in_lanes<W: Real>(kernel: BoundsOf<'_>) -> Option<((Vec3, Vec3), f32)> {
    let [px, py, pz] = kernel.positions;
    let (len, lanes) = (px.len(), W::LANES);
    if len == 0 {
        return None;
    }
    let (mut bounds, mut largest) = ((Vec3::INFINITY, Vec3::NEG_INFINITY), 0.0f32);
    let mut k = 0;
    if len >= lanes {
        let (mut lo, mut hi) = (V3::splat(Vec3::INFINITY), V3::splat(Vec3::NEG_INFINITY));
        let mut largest_in_lanes = W::splat(0.0);
        while k + lanes <= len {
            let p = V3::new(W::load(px, k), W::load(py, k), W::load(pz, k));
            let r = W::load(kernel.radii, k);
            lo = V3::min(lo, p - V3::new(r, r, r));
            hi = V3::max(hi, p + V3::new(r, r, r));
            largest_in_lanes = W::select(largest_in_lanes.lt(r), r, largest_in_lanes);
            k += lanes;
        }
        bounds = (
            Vec3::new(lo.x.min_lane(), lo.y.min_lane(), lo.z.min_lane()),
            Vec3::new(hi.x.max_lane(), hi.y.max_lane(), hi.z.max_lane()),
        );
        largest = largest_in_lanes.max_lane();
    }
    for k in k..len {
        let (lo, hi) = point_box(Vec3::new(px[k], py[k], pz[k]), kernel.radii[k]);
        bounds = (bounds.0.min(lo), bounds.1.max(hi));
        largest = if largest < kernel.radii[k] {
            kernel.radii[k]
        } else {
            largest
        };
    }
    Some((bounds, largest))
}

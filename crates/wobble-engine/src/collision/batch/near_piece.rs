//! The colliders near a piece of a body's points, asked of the broad phase once per piece.

use glam::Vec3;

use crate::collision::broad_phase::{ColliderGrid, Gridded};
use crate::lanes::{Real, V3};

/// The colliders (boxes, or shaped colliders) near a piece of a body's points: the broad phase
/// asked once for the bounds of all its rows, with each candidate's reach
/// ([`ColliderGrid::reach_of`]) in columns, so that each row, and each point a collider has
/// moved, picks its own colliders from them instead of asking the grid.
#[derive(Debug, Default)]
pub(super) struct NearPiece {
    /// The piece's bounds: the rows' swept bounds lie within.
    pub(super) lo: Vec3,
    pub(super) hi: Vec3,
    /// The grid's candidates for those bounds, ascending.
    pub(super) colliders: Vec<u32>,
    /// Their reach: the lowest x, y and z, then the highest, with a row of lanes of slack that
    /// no bounds overlap.
    pub(super) reach: [Vec<f32>; 6],
}

impl NearPiece {
    /// Asks `grid` for the colliders near `lo..=hi` and keeps those whose reach overlaps them, with
    /// a slack of `lanes` in the columns.
    pub(super) fn fill<T: Gridded>(&mut self, grid: &ColliderGrid<T>, lo: Vec3, hi: Vec3, lanes: usize) {
        (self.lo, self.hi) = (lo, hi);
        grid.candidates(lo, hi, &mut self.colliders);
        self.reach.iter_mut().for_each(Vec::clear);
        self.colliders.retain(|&b| {
            let (low, high) = grid.reach_of(b);
            low.cmple(hi).all() && high.cmpge(lo).all()
        });
        for &b in &self.colliders {
            let (low, high) = grid.reach_of(b);
            for axis in 0..3 {
                self.reach[axis].push(low[axis]);
                self.reach[3 + axis].push(high[axis]);
            }
        }
        for _ in 0..lanes {
            for axis in 0..3 {
                self.reach[axis].push(f32::INFINITY);
                self.reach[3 + axis].push(f32::NEG_INFINITY);
            }
        }
    }

    /// Whether `lo..=hi` lies within the piece's bounds (false for an empty piece).
    pub(super) fn holds(&self, lo: Vec3, hi: Vec3) -> bool {
        lo.cmpge(self.lo).all() && hi.cmple(self.hi).all()
    }

    /// Writes into `out`, ascending, the piece's colliders whose reach overlaps `lo..=hi`: for
    /// bounds the piece [`holds`](Self::holds), every box that `ColliderGrid::candidates` would find
    /// that may touch a point there, a row of lanes of colliders at a time.
    #[inline(always)]
    pub(super) fn colliders_near<W: Real>(&self, lo: Vec3, hi: Vec3, out: &mut Vec<u32>) {
        out.clear();
        let [lx, ly, lz, hx, hy, hz] = &self.reach;
        let (row_lo, row_hi) = (
            V3::new(W::splat(lo.x), W::splat(lo.y), W::splat(lo.z)),
            V3::new(W::splat(hi.x), W::splat(hi.y), W::splat(hi.z)),
        );
        for start in (0..self.colliders.len()).step_by(W::LANES) {
            // The slack's lanes overlap nothing.
            let (reach_lo, reach_hi) = (
                V3::new(W::load(lx, start), W::load(ly, start), W::load(lz, start)),
                V3::new(W::load(hx, start), W::load(hy, start), W::load(hz, start)),
            );
            let overlaps = W::and(
                W::and(
                    W::and(reach_lo.x.le(row_hi.x), reach_hi.x.ge(row_lo.x)),
                    W::and(reach_lo.y.le(row_hi.y), reach_hi.y.ge(row_lo.y)),
                ),
                W::and(reach_lo.z.le(row_hi.z), reach_hi.z.ge(row_lo.z)),
            );
            let mut near = W::bits(overlaps);
            while near != 0 {
                out.push(self.colliders[start + near.trailing_zeros() as usize]);
                near &= near - 1;
            }
        }
    }
}

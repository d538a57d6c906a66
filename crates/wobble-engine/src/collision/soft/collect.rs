//! Columns collected from points given one at a time, for the architectures that keep one object
//! or entity per point: what they hand to [`SoftContacts::rebuild`](super::SoftContacts::rebuild).

use super::{ContactBody, ContactPoint};

/// Per-body columns of the points an architecture collects one at a time.
#[derive(Clone, Debug, Default)]
pub struct CollectedBodies {
    /// Per stretch of consecutive ids of one body: its body, first id, friction and where its
    /// points start in the columns.
    stretches: Vec<(u32, u32, f32, usize)>,
    positions: [Vec<f32>; 3],
    velocities: [Vec<f32>; 3],
    radii: Vec<f32>,
    inverse_masses: Vec<f32>,
}

impl CollectedBodies {
    /// Gathers `(id, point)` pairs in ascending id order, a new stretch of columns wherever the
    /// body or the friction changes or an id is not the one after the last.
    pub fn collect(&mut self, points: impl IntoIterator<Item = (u32, ContactPoint)>) {
        self.stretches.clear();
        for column in self.positions.iter_mut().chain(&mut self.velocities) {
            column.clear();
        }
        self.radii.clear();
        self.inverse_masses.clear();
        let mut next_id = None;
        for (id, p) in points {
            let continues = self.stretches.last().is_some_and(|&(body, _, friction, _)| {
                body == p.body && friction.to_bits() == p.friction.to_bits() && next_id == Some(id)
            });
            if !continues {
                debug_assert!(next_id.is_none_or(|next| next <= id), "ids must ascend");
                self.stretches.push((p.body, id, p.friction, self.radii.len()));
            }
            for (column, value) in self.positions.iter_mut().zip(p.position.to_array()) {
                column.push(value);
            }
            for (column, value) in self.velocities.iter_mut().zip(p.velocity.to_array()) {
                column.push(value);
            }
            self.radii.push(p.radius);
            self.inverse_masses.push(p.inverse_mass);
            next_id = id.checked_add(1);
        }
    }

    /// The collected stretches, in id order.
    pub fn bodies(&self) -> Vec<ContactBody<'_>> {
        let ends = self.stretches.iter().skip(1).map(|s| s.3).chain([self.radii.len()]);
        self.stretches
            .iter()
            .zip(ends)
            .map(|(&(index, first_id, friction, start), end)| ContactBody {
                index,
                first_id,
                friction,
                positions: self.positions.each_ref().map(|c| &c[start..end]),
                velocities: self.velocities.each_ref().map(|c| &c[start..end]),
                radii: &self.radii[start..end],
                inverse_masses: &self.inverse_masses[start..end],
            })
            .collect()
    }
}

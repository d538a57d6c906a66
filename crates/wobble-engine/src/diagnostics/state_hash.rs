//! A short fingerprint of a simulation's state: every point's position and velocity to the bit,
//! the frame and the clock. Two runs that give the same hash gave the same state; a change that
//! moves one bit of one point changes it. The committed hashes of the built-in scenes
//! (`crates/wobble-engine/tests/state_hashes.txt`) pin the engine's results in review.

use std::fmt;

use super::SceneState;

/// The BLAKE3 hash of a [`SceneState`]'s canonical bytes (see [`SceneState::hash`]), shown as its
/// first 16 hexadecimal digits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StateHash(pub [u8; 32]);

impl fmt::Display for StateHash {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for byte in &self.0[..8] {
            write!(f, "{byte:02x}")?;
        }
        Ok(())
    }
}

impl SceneState {
    /// The state's hash. The bytes hashed are, all little-endian: the frame (u64), the time's
    /// bits (f64), the body count (u64), then per body its point count (u64) and the bits of
    /// every position and every velocity component (f32), in point order. Body names are not
    /// state and are left out; the same bytes give the same hash on every machine.
    pub fn hash(&self) -> StateHash {
        let mut hasher = blake3::Hasher::new();
        hasher.update(&self.frame.to_le_bytes());
        hasher.update(&self.time.to_bits().to_le_bytes());
        hasher.update(&(self.bodies.len() as u64).to_le_bytes());
        for body in &self.bodies {
            hasher.update(&(body.positions.len() as u64).to_le_bytes());
            for vectors in [&body.positions, &body.velocities] {
                for v in vectors.iter().flatten() {
                    hasher.update(&v.to_bits().to_le_bytes());
                }
            }
        }
        StateHash(*hasher.finalize().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::BodyState;

    fn state() -> SceneState {
        SceneState {
            frame: 3,
            time: 0.05,
            bodies: vec![BodyState {
                name: "a".into(),
                positions: vec![[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]],
                velocities: vec![[0.5, 0.0, -0.5], [0.0, 0.0, 0.0]],
            }],
        }
    }

    #[test]
    fn one_bit_of_one_component_changes_the_hash() {
        let base = state().hash();
        let mut moved = state();
        moved.bodies[0].velocities[1][2] = f32::from_bits(1);
        assert_ne!(moved.hash(), base);
        // -0 and +0 are different bits, so different states.
        let mut negative_zero = state();
        negative_zero.bodies[0].velocities[1][0] = -0.0;
        assert_ne!(negative_zero.hash(), base);
        let mut later = state();
        later.frame = 4;
        assert_ne!(later.hash(), base);
    }

    #[test]
    fn names_are_not_state_and_points_do_not_slide_between_bodies() {
        let mut renamed = state();
        renamed.bodies[0].name = "b".into();
        assert_eq!(renamed.hash(), state().hash());
        // The same points split over two bodies are another state.
        let mut split = state();
        let second = BodyState {
            name: "b".into(),
            positions: split.bodies[0].positions.split_off(1),
            velocities: split.bodies[0].velocities.split_off(1),
        };
        split.bodies.push(second);
        assert_ne!(split.hash(), state().hash());
    }

    #[test]
    fn the_hash_is_shown_as_sixteen_hex_digits() {
        let shown = state().hash().to_string();
        assert_eq!(shown.len(), 16);
        assert!(shown.chars().all(|c| c.is_ascii_hexdigit()));
    }
}

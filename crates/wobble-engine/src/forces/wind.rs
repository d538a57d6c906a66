//! Wind and the air's force on cloth: a uniform or gusting flow of air, and the drag and lift it
//! puts on each triangle of a body from the triangle's velocity relative to the air (the flat
//! plate model of Bullet's soft-body aerodynamics).
//!
//! A triangle of area `A` and unit normal `n` moving at `v` relative to the air (the mean of its
//! corners' velocities less the wind's) meets a dynamic pressure `q = ρ |v|² / 2`. With `u` the
//! direction of `v` and `n` turned so that `c = n · u ≥ 0` (the face the motion leads with):
//! - drag `−q A C_D c u` opposes the motion, in proportion to the area the motion sees (`c A`);
//! - lift `−q A C_L c (n − c u)` acts across the motion, in the plane of `n` and `u`, the flat
//!   plate's `sin α cos α` at the angle of attack `α`.
//!
//! A third of the force acts on each corner. The air acts on both faces of a triangle alike, as on
//! a sheet of cloth.

use std::f32::consts::TAU;

use glam::{Quat, Vec3};

/// A flow of air over the whole scene: its mean velocity, and gusts that swell and slacken its
/// speed and swing its direction about the vertical, over a period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wind {
    /// Mean velocity of the air, m/s (zero: still air, which still resists motion through it).
    pub velocity: Vec3,
    /// How far gusts swell and slacken the speed, as a fraction of the mean (0 to 1; 0: steady).
    pub gust: f32,
    /// How far gusts swing the direction either way about the vertical, radians.
    pub sway: f32,
    /// The period of the gusts, seconds.
    pub period: f32,
    /// Density of the air, kg/m³ (1.2 at sea level).
    pub density: f32,
}

/// Density of air at sea level and 20 °C, kg/m³.
pub const AIR_DENSITY: f32 = 1.204;

/// A wind that cannot blow.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WindError {
    /// A value is not finite, the gust is outside 0 to 1, the density is negative or the period
    /// is not positive.
    #[error(
        "a wind needs a finite velocity, a gust from 0 to 1, a finite sway, a period above zero and a density of zero or more (got {0:?})"
    )]
    BadValue(Wind),
}

impl Wind {
    /// A steady wind at `velocity` through air of sea-level density.
    pub fn steady(velocity: Vec3) -> Self {
        Self {
            velocity,
            gust: 0.0,
            sway: 0.0,
            period: 1.0,
            density: AIR_DENSITY,
        }
    }

    /// Checks that the wind can blow.
    pub fn validate(&self) -> Result<(), WindError> {
        let ok = self.velocity.is_finite()
            && (0.0..=1.0).contains(&self.gust)
            && self.sway.is_finite()
            && self.period.is_finite()
            && self.period > 0.0
            && self.density.is_finite()
            && self.density >= 0.0;
        if ok { Ok(()) } else { Err(WindError::BadValue(*self)) }
    }

    /// The air's velocity at time `t`: the mean, its speed scaled by `1 + gust · g(t)` and its
    /// direction turned about +y by `sway · sin(0.7 φ + 0.4)`, where `φ = 2π t / period` and
    /// `g = 0.6 sin φ + 0.4 sin(2.3 φ + 1.3)` (two waves out of step, so that no two gusts are
    /// alike within a few periods; `|g| ≤ 1`).
    pub fn velocity_at(&self, t: f32) -> Vec3 {
        if self.gust == 0.0 && self.sway == 0.0 {
            return self.velocity;
        }
        let phase = TAU * t / self.period;
        let strength = 1.0 + self.gust * (0.6 * phase.sin() + 0.4 * (2.3 * phase + 1.3).sin());
        let turn = Quat::from_rotation_y(self.sway * (0.7 * phase + 0.4).sin());
        turn * self.velocity * strength
    }
}

/// How a body's triangles catch the air: the flat plate's coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirCoefficients {
    /// Drag coefficient `C_D` (a flat plate square to the flow: about 1.2).
    pub drag: f32,
    /// Lift coefficient `C_L` (0: the air only resists; a sail: about 1).
    pub lift: f32,
}

impl Default for AirCoefficients {
    fn default() -> Self {
        Self { drag: 1.0, lift: 0.5 }
    }
}

/// The air's force on one triangle with `corners` moving at `velocities`, in air of `density`
/// flowing at `air`: drag and lift as the module describes (zero for a triangle without area
/// or at rest in the air). A third of it acts on each corner.
#[inline]
pub fn triangle_air_force(
    corners: [Vec3; 3],
    velocities: [Vec3; 3],
    air: Vec3,
    density: f32,
    coefficients: AirCoefficients,
) -> Vec3 {
    let [a, b, c] = corners;
    let cross = (b - a).cross(c - a);
    let double_area = cross.length();
    let relative = (velocities[0] + velocities[1] + velocities[2]) / 3.0 - air;
    let speed = relative.length();
    if !(double_area > 0.0 && speed > 0.0) {
        return Vec3::ZERO;
    }
    let direction = relative / speed;
    let mut normal = cross / double_area;
    let mut cosine = normal.dot(direction);
    if cosine < 0.0 {
        (normal, cosine) = (-normal, -cosine);
    }
    let pressure_times_area = 0.5 * density * speed * speed * (0.5 * double_area);
    let drag = direction * (coefficients.drag * cosine);
    let lift = (normal - direction * cosine) * (coefficients.lift * cosine);
    -(drag + lift) * pressure_times_area
}

/// Adds to `changes` (one per point) the velocity the air gives each point of a body over a step
/// of `dt` seconds: every triangle's force in triangle order, a third to each corner, divided by
/// the corner's mass (pinned points, of inverse mass zero, gain nothing).
#[allow(clippy::too_many_arguments)]
pub fn add_air_velocity_changes(
    triangles: &[[u32; 3]],
    (positions, velocities, inverse_masses): (&[Vec3], &[Vec3], &[f32]),
    wind_velocity: Vec3,
    density: f32,
    coefficients: AirCoefficients,
    dt: f32,
    changes: &mut [Vec3],
) {
    for &[i, j, k] in triangles {
        let [i, j, k] = [i as usize, j as usize, k as usize];
        let force = triangle_air_force(
            [positions[i], positions[j], positions[k]],
            [velocities[i], velocities[j], velocities[k]],
            wind_velocity,
            density,
            coefficients,
        );
        let share = force * (dt / 3.0);
        for corner in [i, j, k] {
            changes[corner] += share * inverse_masses[corner];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Z];

    #[test]
    fn a_plate_square_to_the_wind_feels_the_drag_formula_and_no_lift() {
        // Area 1/2 m², in the x-z plane; the wind blows up through it at 10 m/s.
        let force = triangle_air_force(
            UNIT,
            [Vec3::ZERO; 3],
            Vec3::Y * 10.0,
            1.2,
            AirCoefficients { drag: 1.2, lift: 0.8 },
        );
        let expected = 0.5 * 1.2 * 100.0 * 0.5 * 1.2;
        assert!((force - Vec3::Y * expected).length() < 1e-4, "{force}");
    }

    #[test]
    fn a_plate_along_the_wind_feels_nothing_and_one_at_an_angle_is_lifted() {
        let c = AirCoefficients { drag: 1.0, lift: 1.0 };
        assert_eq!(
            triangle_air_force(UNIT, [Vec3::ZERO; 3], Vec3::X * 5.0, 1.2, c),
            Vec3::ZERO
        );
        // The plate pitched 30° nose up into a wind along +x (its upwind edge high): drag
        // along +x, lift up (+y).
        let pitch = Quat::from_rotation_z(-30f32.to_radians());
        let corners = UNIT.map(|p| pitch * p);
        let force = triangle_air_force(corners, [Vec3::ZERO; 3], Vec3::X * 10.0, 1.2, c);
        let q_area = 0.5 * 1.2 * 100.0 * 0.5;
        let (sin, cos) = (30f32.to_radians().sin(), 30f32.to_radians().cos());
        assert!((force.x - q_area * sin).abs() < 1e-3, "drag {force}");
        assert!((force.y - q_area * sin * cos).abs() < 1e-3, "lift {force}");
        assert!(force.z.abs() < 1e-4);
    }

    #[test]
    fn moving_with_the_wind_is_still_air_and_either_face_is_the_same() {
        let c = AirCoefficients::default();
        let v = [Vec3::new(1.0, 2.0, 0.5); 3];
        assert_eq!(triangle_air_force(UNIT, v, v[0], 1.2, c), Vec3::ZERO);
        let flipped = [UNIT[0], UNIT[2], UNIT[1]];
        let wind = Vec3::new(3.0, -4.0, 1.0);
        let (f, g) = (
            triangle_air_force(UNIT, [Vec3::ZERO; 3], wind, 1.2, c),
            triangle_air_force(flipped, [Vec3::ZERO; 3], wind, 1.2, c),
        );
        assert!((f - g).length() < 1e-5, "{f} vs {g}");
        // The air never speeds a triangle up relative to it: the force opposes the motion.
        assert!(f.dot(-wind) < 0.0);
    }

    #[test]
    fn gusts_stay_within_their_bounds_and_bad_winds_are_refused() {
        let wind = Wind {
            gust: 0.5,
            sway: 0.3,
            period: 2.0,
            ..Wind::steady(Vec3::X * 8.0)
        };
        let speeds: Vec<f32> = (0..2000).map(|k| wind.velocity_at(k as f32 * 0.01).length()).collect();
        let (lo, hi) = speeds
            .iter()
            .fold((f32::MAX, 0f32), |(lo, hi), &s| (lo.min(s), hi.max(s)));
        assert!(lo >= 4.0 - 1e-3 && hi <= 12.0 + 1e-3 && hi - lo > 4.0, "{lo}..{hi}");
        assert!(wind.velocity_at(0.0).y.abs() < 1e-6, "sways about the vertical only");
        assert_eq!(Wind::steady(Vec3::X).velocity_at(3.0), Vec3::X);
        for bad in [
            Wind { gust: 1.5, ..wind },
            Wind { period: 0.0, ..wind },
            Wind { density: -1.0, ..wind },
            Wind::steady(Vec3::NAN),
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}

//! The CPU renderer's lighting: the model of Bevy's `StandardMaterial` for the scene's lights
//! (Burley diffuse, GGX specular, the ambient light's split-sum approximation), the camera's
//! exposure, and Bevy's default tone mapping (Tony McMapface, from the same lookup table), so the
//! CPU image looks like the GPU one.

use std::f32::consts::PI;
use std::sync::OnceLock;

use bevy::asset::RenderAssetUsages;
use bevy::image::{CompressedImageFormats, Image, ImageSampler, ImageType};
use bevy::prelude::Vec3;

use crate::scenery::{AMBIENT_BRIGHTNESS, LIGHTS};

/// Bevy's default exposure (`Exposure::BLENDER`, EV100 9.7), as a factor on light.
const EXPOSURE: f32 = 1.0 / (1.2 * 831.7464); // 2^-9.7 / 1.2

/// Specular reflectance at normal incidence of a dielectric with `StandardMaterial`'s default
/// reflectance of 0.5: 0.16 x 0.5².
const F0: f32 = 0.04;

/// A surface's look: linear base colour and perceptual roughness.
#[derive(Clone, Copy, Debug)]
pub(super) struct Material {
    pub base_colour: Vec3,
    pub roughness: f32,
}

impl Material {
    /// A material from an sRGB colour.
    pub(super) fn from_srgb([r, g, b]: [f32; 3], roughness: f32) -> Self {
        Self {
            base_colour: Vec3::new(srgb_to_linear(r), srgb_to_linear(g), srgb_to_linear(b)),
            roughness,
        }
    }
}

/// The scene's lights as the shader sees them: the direction to each directional light and its
/// illuminance after exposure; the ambient light after exposure.
pub(super) struct Lighting {
    suns: Vec<(Vec3, f32)>,
    ambient: f32,
}

impl Lighting {
    /// The lights of [`crate::scenery`].
    pub(super) fn scene() -> Self {
        Self {
            suns: LIGHTS
                .iter()
                .map(|l| (l.from.normalize(), l.illuminance * EXPOSURE))
                .collect(),
            ambient: AMBIENT_BRIGHTNESS * EXPOSURE,
        }
    }

    /// The colour, linear and tone-mapped for display, of a point at `position` with unit
    /// `normal`, seen from `eye`.
    pub(super) fn shade(&self, material: &Material, position: Vec3, normal: Vec3, eye: Vec3) -> Vec3 {
        let v = (eye - position).normalize_or(normal);
        let n_dot_v = normal.dot(v).max(1e-4);
        let perceptual = material.roughness.clamp(0.089, 1.0);
        let roughness = perceptual * perceptual;
        let diffuse_colour = material.base_colour;
        let mut light = Vec3::ZERO;
        for &(l, illuminance) in &self.suns {
            let n_dot_l = normal.dot(l).clamp(0.0, 1.0);
            if n_dot_l <= 0.0 {
                continue;
            }
            let h = (l + v).normalize_or(normal);
            let n_dot_h = normal.dot(h).clamp(0.0, 1.0);
            let l_dot_h = l.dot(h).clamp(0.0, 1.0);
            let diffuse = diffuse_colour * burley(roughness, n_dot_v, n_dot_l, l_dot_h);
            let specular =
                ggx(roughness, n_dot_h) * smith_ggx_correlated(roughness, n_dot_v, n_dot_l) * schlick(F0, 1.0, l_dot_h);
            light += (diffuse + Vec3::splat(specular)) * (illuminance * n_dot_l);
        }
        let [diffuse_scale, diffuse_bias] = env_brdf(1.0, n_dot_v).to_array();
        let diffuse_ambient = diffuse_colour * diffuse_scale + Vec3::splat(diffuse_bias);
        let [specular_scale, specular_bias] = env_brdf(perceptual, n_dot_v).to_array();
        let specular_ambient = F0 * specular_scale + specular_bias;
        light += (diffuse_ambient + Vec3::splat(specular_ambient)) * self.ambient;
        tony_mc_mapface(light)
    }
}

/// Burley's diffuse term (Bevy's `Fd_Burley`).
fn burley(roughness: f32, n_dot_v: f32, n_dot_l: f32, l_dot_h: f32) -> f32 {
    let f90 = 0.5 + 2.0 * roughness * l_dot_h * l_dot_h;
    schlick(1.0, f90, n_dot_l) * schlick(1.0, f90, n_dot_v) / PI
}

/// Schlick's Fresnel approximation.
fn schlick(f0: f32, f90: f32, cos: f32) -> f32 {
    f0 + (f90 - f0) * (1.0 - cos).powi(5)
}

/// The GGX normal distribution (Bevy's `D_GGX`).
fn ggx(roughness: f32, n_dot_h: f32) -> f32 {
    let one_minus = 1.0 - n_dot_h * n_dot_h;
    let a = n_dot_h * roughness;
    let k = roughness / (one_minus + a * a);
    k * k / PI
}

/// The height-correlated Smith visibility term (Bevy's `V_SmithGGXCorrelated`).
fn smith_ggx_correlated(roughness: f32, n_dot_v: f32, n_dot_l: f32) -> f32 {
    let a2 = roughness * roughness;
    let lambda_v = n_dot_l * ((n_dot_v - a2 * n_dot_v) * n_dot_v + a2).sqrt();
    let lambda_l = n_dot_v * ((n_dot_l - a2 * n_dot_l) * n_dot_l + a2).sqrt();
    0.5 / (lambda_v + lambda_l)
}

/// The split-sum environment BRDF's scale and bias (Bevy's `F_AB`, Karis' fit).
fn env_brdf(perceptual_roughness: f32, n_dot_v: f32) -> bevy::prelude::Vec2 {
    let c0 = [-1.0, -0.0275, -0.572, 0.022];
    let c1 = [1.0, 0.0425, 1.04, -0.04];
    let r: [f32; 4] = std::array::from_fn(|i| perceptual_roughness * c0[i] + c1[i]);
    let a004 = (r[0] * r[0]).min((-9.28 * n_dot_v).exp2()) * r[0] + r[1];
    bevy::prelude::Vec2::new(-1.04 * a004 + r[2], 1.04 * a004 + r[3])
}

/// Side of Tony McMapface's lookup cube.
const LUT_SIDE: usize = 48;

/// Bevy's Tony McMapface lookup table (`bevy_core_pipeline`'s `tony_mc_mapface.ktx2`), decoded
/// once: linear RGB by red fastest, then green, then blue.
fn lut() -> &'static [[f32; 3]] {
    static LUT: OnceLock<Vec<[f32; 3]>> = OnceLock::new();
    LUT.get_or_init(|| {
        let image = Image::from_buffer(
            include_bytes!("../../../assets/tony_mc_mapface.ktx2"),
            ImageType::Extension("ktx2"),
            CompressedImageFormats::NONE,
            false,
            ImageSampler::Default,
            RenderAssetUsages::default(),
        );
        let texels: Vec<[f32; 3]> = image
            .ok()
            .and_then(|i| i.data)
            .map(|data| {
                data.chunks_exact(4)
                    .map(|t| rgb9e5(u32::from_le_bytes([t[0], t[1], t[2], t[3]])))
                    .collect()
            })
            .unwrap_or_default();
        // The table is part of this crate, so it always decodes; a clamp to white stands in if not.
        if texels.len() == LUT_SIDE.pow(3) {
            texels
        } else {
            Vec::new()
        }
    })
}

/// A shared-exponent float triple (RGB9E5: three 9-bit mantissas, a 5-bit exponent).
fn rgb9e5(bits: u32) -> [f32; 3] {
    let exponent = ((bits >> 27) & 0x1f) as i32 - 15 - 9;
    let scale = 2f32.powi(exponent);
    [0, 9, 18].map(|shift| ((bits >> shift) & 0x1ff) as f32 * scale)
}

/// Bevy's default tone mapping: the stimulus squashed into the cube by `x / (x + 1)` and looked up
/// with trilinear filtering.
pub(super) fn tony_mc_mapface(stimulus: Vec3) -> Vec3 {
    let lut = lut();
    if lut.is_empty() {
        return stimulus.clamp(Vec3::ZERO, Vec3::ONE);
    }
    let side = LUT_SIDE as f32 - 1.0;
    let x = stimulus.max(Vec3::ZERO);
    let at = (x / (x + Vec3::ONE) * side).clamp(Vec3::ZERO, Vec3::splat(side));
    let base = at.floor().min(Vec3::splat(side - 1.0));
    let t = at - base;
    let [i, j, k] = base.to_array().map(|b| b as usize);
    let texel =
        |di: usize, dj: usize, dk: usize| Vec3::from(lut[(i + di) + LUT_SIDE * ((j + dj) + LUT_SIDE * (k + dk))]);
    let along_x = |dj, dk| texel(0, dj, dk).lerp(texel(1, dj, dk), t.x);
    let along_y = |dk| along_x(0, dk).lerp(along_x(1, dk), t.y);
    along_y(0).lerp(along_y(1), t.z)
}

/// sRGB transfer function, decoding.
pub(super) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// sRGB transfer function, encoding.
pub(super) fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Linear values in [0, 1] to 8-bit sRGB by a table with [`ENCODE_STEPS`] steps.
pub(super) struct SrgbEncoder {
    table: Vec<u8>,
}

/// Steps of the encoding table: fine enough that no step skips an 8-bit level.
const ENCODE_STEPS: usize = 1 << 14;

impl SrgbEncoder {
    pub(super) fn new() -> Self {
        let table = (0..=ENCODE_STEPS)
            .map(|i| (linear_to_srgb(i as f32 / ENCODE_STEPS as f32) * 255.0 + 0.5) as u8)
            .collect();
        Self { table }
    }

    /// The 8-bit sRGB level of a linear value (clamped to [0, 1]).
    pub(super) fn encode(&self, linear: f32) -> u8 {
        self.table[(linear.clamp(0.0, 1.0) * ENCODE_STEPS as f32 + 0.5) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lookup_table_decodes_and_maps_black_to_black_and_grows() {
        assert_eq!(lut().len(), LUT_SIDE.pow(3));
        assert!(tony_mc_mapface(Vec3::ZERO).max_element() < 0.01);
        let mut last = 0.0;
        for x in [0.05, 0.2, 0.5, 1.0, 2.0, 5.0, 20.0] {
            let y = tony_mc_mapface(Vec3::splat(x)).x;
            assert!(y > last, "{x} -> {y}");
            last = y;
        }
        assert!(last > 0.9 && last <= 1.01, "bright white saturates near 1, got {last}");
    }

    #[test]
    fn srgb_round_trips_and_the_encoder_agrees_with_the_formula() {
        let encoder = SrgbEncoder::new();
        for level in 0..=255u8 {
            let c = f32::from(level) / 255.0;
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5);
            assert_eq!(encoder.encode(srgb_to_linear(c)), level);
        }
    }

    #[test]
    fn a_surface_facing_the_key_light_is_lit_more_than_one_facing_away() {
        let lighting = Lighting::scene();
        let material = Material::from_srgb([0.9, 0.35, 0.25], 0.6);
        let eye = Vec3::new(0.0, 2.0, 5.0);
        let towards = LIGHTS[0].from.normalize();
        let lit = lighting.shade(&material, Vec3::ZERO, towards, eye);
        let unlit = lighting.shade(&material, Vec3::ZERO, -towards, eye);
        assert!(lit.x > unlit.x + 0.2, "{lit} vs {unlit}");
        // Red stays the strongest channel of a red surface.
        assert!(lit.x > lit.y && lit.x > lit.z);
        assert!(unlit.x > 0.0, "the ambient light reaches sides facing away");
    }
}

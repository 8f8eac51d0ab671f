//! `FidelityProfile`: the renderer's quality knobs as data, and three presets LF1 < LF2 < HF.
//!
//! A profile changes how a scene is drawn, never the output size: the caller's buffer always has
//! the requested shape, so one network can see every fidelity. The presets are tuned so their
//! costs spread roughly 1 : 2 : 5 at 64 × 64 (measure with `ficl bench render`).

use serde::{Deserialize, Serialize};

/// How the internal image is resized to the output.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Upsample {
    /// Blocky pixels, like a low-resolution sensor.
    Nearest,
    /// Bilinear interpolation (smoother, slightly dearer).
    Bilinear,
}

/// How surfaces are lit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shading {
    /// Albedo only: every surface is one flat colour.
    Flat,
    /// Ambient + Lambert diffuse from the sun.
    Lit,
}

/// Rendering quality knobs. Fields missing from a deserialized table take the HF preset's values;
/// [`FidelityProfile::deserialize_over`] fills them from another base instead.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FidelityProfile {
    /// Internal resolution as a fraction of the output size, in (0, 1] (default HF: 1.0). The
    /// internal image is up-sampled to the output.
    pub resolution_scale: f32,
    /// Supersampling: `n × n` rays per internal pixel, 1..=4 (default 1).
    pub supersample: u32,
    /// Resize filter from internal to output resolution (default bilinear).
    pub upsample: Upsample,
    /// Nothing beyond this distance (world units) is drawn; the ground ends in sky (default 300).
    pub draw_distance: f32,
    /// Scene detail level: primitives whose detail range contains it are drawn (default 2).
    pub max_detail: u8,
    /// Flat or lit shading (default lit).
    pub shading: Shading,
    /// Cast shadow rays towards the sun; needs lit shading (default true).
    pub shadows: bool,
    /// Procedural noise texture on the ground (default true).
    pub ground_texture: bool,
    /// Per-surface brightness noise on primitives (foliage, bark) (default true).
    pub surface_noise: bool,
    /// Draw material patterns such as the cross on a vest (default true).
    pub surface_patterns: bool,
    /// Sky colour gradient from horizon to zenith; otherwise one flat colour (default true).
    pub sky_gradient: bool,
    /// Exponential fog density per world unit, ≥ 0 (default 0.006).
    pub fog_density: f32,
}

impl Default for FidelityProfile {
    fn default() -> Self {
        Self::hf()
    }
}

/// A profile field outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} must be {allowed} (got {got})")]
pub struct ProfileError {
    /// Full path of the field, e.g. `render.lf1.draw_distance`.
    pub field: String,
    pub allowed: &'static str,
    pub got: String,
}

impl FidelityProfile {
    /// Low fidelity 1: a third of the pixels (9/16 resolution: 36 × 36 for 64 × 64, nearest
    /// up-sampling, so blocky), flat
    /// colours, trees only (no undergrowth), short draw distance, no fog, no textures. Crude, but
    /// the red vest is still a clear red blob up close.
    pub fn lf1() -> Self {
        Self {
            resolution_scale: 0.5625,
            supersample: 1,
            upsample: Upsample::Nearest,
            draw_distance: 160.0,
            max_detail: 0,
            shading: Shading::Flat,
            shadows: false,
            ground_texture: false,
            surface_noise: false,
            surface_patterns: false,
            sky_gradient: false,
            fog_density: 0.0,
        }
    }

    /// Low fidelity 2: 11/16 resolution (44 × 44 for 64 × 64) with bilinear up-sampling, lit, textured ground, bushes and
    /// rocks, the vest's cross, light fog; no shadows.
    pub fn lf2() -> Self {
        Self {
            resolution_scale: 0.6875,
            supersample: 1,
            upsample: Upsample::Bilinear,
            draw_distance: 220.0,
            max_detail: 1,
            shading: Shading::Lit,
            shadows: false,
            ground_texture: true,
            surface_noise: false,
            surface_patterns: true,
            sky_gradient: true,
            fog_density: 0.008,
        }
    }

    /// High fidelity: full resolution, lit with sun shadows, the full scene detail (two-tier
    /// crowns, saplings, undergrowth), textured ground and foliage, sky gradient, fog.
    pub fn hf() -> Self {
        Self {
            resolution_scale: 1.0,
            supersample: 1,
            upsample: Upsample::Bilinear,
            draw_distance: 300.0,
            max_detail: 2,
            shading: Shading::Lit,
            shadows: true,
            ground_texture: true,
            surface_noise: true,
            surface_patterns: true,
            sky_gradient: true,
            fog_density: 0.006,
        }
    }

    /// Deserializes a (possibly partial) table over `base`: fields present override, missing ones
    /// keep `base`'s values, unknown ones are errors. For config structs embedding a preset:
    /// `#[serde(deserialize_with = "…")]` with a function calling this.
    pub fn deserialize_over<'de, D: serde::Deserializer<'de>>(
        base: Self,
        deserializer: D,
    ) -> Result<Self, D::Error> {
        let p = ProfilePatch::deserialize(deserializer)?;
        Ok(Self {
            resolution_scale: p.resolution_scale.unwrap_or(base.resolution_scale),
            supersample: p.supersample.unwrap_or(base.supersample),
            upsample: p.upsample.unwrap_or(base.upsample),
            draw_distance: p.draw_distance.unwrap_or(base.draw_distance),
            max_detail: p.max_detail.unwrap_or(base.max_detail),
            shading: p.shading.unwrap_or(base.shading),
            shadows: p.shadows.unwrap_or(base.shadows),
            ground_texture: p.ground_texture.unwrap_or(base.ground_texture),
            surface_noise: p.surface_noise.unwrap_or(base.surface_noise),
            surface_patterns: p.surface_patterns.unwrap_or(base.surface_patterns),
            sky_gradient: p.sky_gradient.unwrap_or(base.sky_gradient),
            fog_density: p.fog_density.unwrap_or(base.fog_density),
        })
    }

    /// Checks every field; `path` prefixes field names in errors (e.g. `"render.lf1"`).
    pub fn validate(&self, path: &str) -> Result<(), ProfileError> {
        let err = |name: &str, allowed: &'static str, got: String| ProfileError {
            field: if path.is_empty() {
                name.to_string()
            } else {
                format!("{path}.{name}")
            },
            allowed,
            got,
        };
        let s = self.resolution_scale;
        if !(s > 0.0 && s <= 1.0) {
            return Err(err("resolution_scale", "in (0, 1]", s.to_string()));
        }
        if !(1..=4).contains(&self.supersample) {
            return Err(err("supersample", "in 1..=4", self.supersample.to_string()));
        }
        let d = self.draw_distance;
        if !(d > 0.0 && d.is_finite()) {
            return Err(err("draw_distance", "finite and > 0", d.to_string()));
        }
        let f = self.fog_density;
        if !(f >= 0.0 && f.is_finite()) {
            return Err(err("fog_density", "finite and >= 0", f.to_string()));
        }
        if self.shadows && self.shading == Shading::Flat {
            return Err(err(
                "shadows",
                "false when shading = \"flat\"",
                "true".to_string(),
            ));
        }
        Ok(())
    }

    /// Internal render size for an output of `height × width` (at least 1 × 1).
    pub fn internal_size(&self, height: usize, width: usize) -> (usize, usize) {
        let s = if self.resolution_scale.is_finite() {
            self.resolution_scale.clamp(0.01, 1.0)
        } else {
            1.0
        };
        let f = |n: usize| ((n as f32 * s).round() as usize).clamp(1, n.max(1));
        (f(height), f(width))
    }
}

/// Every field of [`FidelityProfile`], optional: the shape of a partial override table.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfilePatch {
    resolution_scale: Option<f32>,
    supersample: Option<u32>,
    upsample: Option<Upsample>,
    draw_distance: Option<f32>,
    max_detail: Option<u8>,
    shading: Option<Shading>,
    shadows: Option<bool>,
    ground_texture: Option<bool>,
    surface_noise: Option<bool>,
    surface_patterns: Option<bool>,
    sky_gradient: Option<bool>,
    fog_density: Option<f32>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_ordered() {
        for (name, p) in [
            ("lf1", FidelityProfile::lf1()),
            ("lf2", FidelityProfile::lf2()),
            ("hf", FidelityProfile::hf()),
        ] {
            p.validate(name).unwrap();
        }
        assert!(FidelityProfile::lf1().max_detail < FidelityProfile::lf2().max_detail);
        assert!(FidelityProfile::lf2().resolution_scale < FidelityProfile::hf().resolution_scale);
    }

    #[test]
    fn validation_names_the_field_path_and_range() {
        let p = FidelityProfile {
            resolution_scale: 1.5,
            ..FidelityProfile::hf()
        };
        let e = p.validate("render.hf").unwrap_err();
        assert_eq!(
            e.to_string(),
            "render.hf.resolution_scale must be in (0, 1] (got 1.5)"
        );
        let p = FidelityProfile {
            shadows: true,
            ..FidelityProfile::lf1()
        };
        assert!(p
            .validate("x")
            .unwrap_err()
            .to_string()
            .starts_with("x.shadows"));
        let p = FidelityProfile {
            draw_distance: f32::NAN,
            ..FidelityProfile::hf()
        };
        assert!(p
            .validate("")
            .unwrap_err()
            .to_string()
            .starts_with("draw_distance"));
    }

    #[test]
    fn internal_size_scales_and_rounds() {
        assert_eq!(FidelityProfile::lf1().internal_size(64, 64), (36, 36));
        assert_eq!(FidelityProfile::lf2().internal_size(64, 64), (44, 44));
        assert_eq!(FidelityProfile::lf2().internal_size(256, 128), (176, 88));
        // 3 · 0.5625 = 1.69 rounds to 2; never below 1.
        assert_eq!(FidelityProfile::lf1().internal_size(1, 3), (1, 2));
    }

    #[test]
    fn toml_overrides_one_field_and_rejects_typos() {
        let p: FidelityProfile =
            toml::from_str("draw_distance = 50.0\nshading = \"flat\"\nshadows = false").unwrap();
        assert_eq!(p.draw_distance, 50.0);
        assert_eq!(p.shading, Shading::Flat);
        assert_eq!(p.max_detail, FidelityProfile::hf().max_detail);
        assert!(toml::from_str::<FidelityProfile>("draw_distanse = 5.0").is_err());
    }

    #[test]
    fn deserialize_over_keeps_the_base_for_missing_fields() {
        let de = toml::Deserializer::new("draw_distance = 50.0");
        let p = FidelityProfile::deserialize_over(FidelityProfile::lf1(), de).unwrap();
        assert_eq!(
            p,
            FidelityProfile {
                draw_distance: 50.0,
                ..FidelityProfile::lf1()
            }
        );
        let de = toml::Deserializer::new("shadowz = true");
        assert!(FidelityProfile::deserialize_over(FidelityProfile::lf1(), de).is_err());
    }
}

//! `ForestCamera`: the [`Camera`] the drone environment sees through — the forest of
//! [`scene`](crate::scene) drawn by ficl-render — and `RenderConfig`, its `[render]` table.
//!
//! One camera per environment: it owns its scene and renderer scratch, rebuilt in place on each
//! reset (no allocation once warm), so `VecEnv` renders its environments in parallel. The fidelity
//! index given at reset selects a profile by the curriculum's fidelity names (e.g. `["LF1",
//! "LF2", "HF"]`, or `["HF"]` for an HF-only curriculum). The image size comes from the caller
//! (the drone config's `[drone.image]`), so there is one source of truth for it.

use ficl_render::{Camera as View, FidelityProfile, Renderer, Scene};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::config::ConfigError;
use crate::scene::{build_forest, ForestConfig};

/// Camera and rendering settings. Embedded as the experiment's `[render]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderConfig {
    /// Horizontal (= vertical, for square images) field of view, degrees, in [10, 150]
    /// (default 60; ours: ±30° covers the goal spread of every difficulty from the start,
    /// ±18.4° at near, and keeps the worker ~7 px tall at 15 m in a 64 × 64 image).
    pub fov_deg: f32,
    /// Low fidelity 1 (default: `FidelityProfile::lf1`).
    pub lf1: FidelityProfile,
    /// Low fidelity 2 (default: `FidelityProfile::lf2`).
    pub lf2: FidelityProfile,
    /// High fidelity (default: `FidelityProfile::hf`).
    pub hf: FidelityProfile,
    /// Forest layout and ground height.
    pub forest: ForestConfig,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            fov_deg: 60.0,
            lf1: FidelityProfile::lf1(),
            lf2: FidelityProfile::lf2(),
            hf: FidelityProfile::hf(),
            forest: ForestConfig::default(),
        }
    }
}

/// The fidelity level names a `RenderConfig` defines, lowest first.
pub const FIDELITY_NAMES: [&str; 3] = ["LF1", "LF2", "HF"];

impl RenderConfig {
    /// Range checks; field paths start with `render.`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.fov_deg >= 10.0 && self.fov_deg <= 150.0) {
            return Err(ConfigError(format!(
                "render.fov_deg must be in [10, 150] (got {})",
                self.fov_deg
            )));
        }
        for (name, p) in [("lf1", &self.lf1), ("lf2", &self.lf2), ("hf", &self.hf)] {
            p.validate(&format!("render.{name}"))
                .map_err(|e| ConfigError(e.to_string()))?;
        }
        self.forest.validate("render.forest")
    }

    /// The profile named `name` (`LF1`, `LF2`, `HF`; case-insensitive).
    pub fn profile(&self, name: &str) -> Option<FidelityProfile> {
        match name.to_ascii_uppercase().as_str() {
            "LF1" => Some(self.lf1),
            "LF2" => Some(self.lf2),
            "HF" => Some(self.hf),
            _ => None,
        }
    }

    /// Profiles for a curriculum's fidelity names, in order: index `i` is fidelity index `i`.
    pub fn profiles_for<S: AsRef<str>>(
        &self,
        names: &[S],
    ) -> Result<Vec<FidelityProfile>, ConfigError> {
        if names.is_empty() {
            return Err(ConfigError("fidelity names must not be empty".to_string()));
        }
        names
            .iter()
            .map(|n| {
                self.profile(n.as_ref()).ok_or_else(|| {
                    ConfigError(format!(
                        "unknown fidelity level {:?} (expected one of LF1, LF2, HF)",
                        n.as_ref()
                    ))
                })
            })
            .collect()
    }
}

/// The drone's camera: the forest scene drawn by ficl-render.
#[derive(Clone, Debug)]
pub struct ForestCamera {
    height: usize,
    width: usize,
    fov_deg: f32,
    forest: ForestConfig,
    profiles: Vec<FidelityProfile>,
    fidelity: usize,
    scene: Scene,
    renderer: Renderer,
}

impl ForestCamera {
    /// A camera rendering `height × width` images; fidelity index `i` at reset draws with the
    /// profile named `fidelity_names[i]`. Validates `config`.
    pub fn new<S: AsRef<str>>(
        config: &RenderConfig,
        height: usize,
        width: usize,
        fidelity_names: &[S],
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        if height == 0 || width == 0 || height > 4096 || width > 4096 {
            return Err(ConfigError(format!(
                "image size must be in 1..=4096 per side (got {height}×{width})"
            )));
        }
        let profiles = config.profiles_for(fidelity_names)?;
        let mut scene = Scene::new(Default::default(), 8.0);
        scene.build();
        Ok(Self {
            height,
            width,
            fov_deg: config.fov_deg,
            forest: config.forest.clone(),
            profiles,
            fidelity: 0,
            scene,
            renderer: Renderer::new(),
        })
    }

    /// A [`CameraFactory`](crate::CameraFactory) handing each environment its own camera (clones
    /// of one validated prototype), for `DroneEnv::many`.
    pub fn factory<S: AsRef<str>>(
        config: &RenderConfig,
        height: usize,
        width: usize,
        fidelity_names: &[S],
    ) -> Result<impl Fn(usize) -> Box<dyn Camera> + Send + Sync + 'static, ConfigError> {
        let prototype = Self::new(config, height, width, fidelity_names)?;
        Ok(move |_index: usize| Box::new(prototype.clone()) as Box<dyn Camera>)
    }

    /// The profile the current episode renders with.
    pub fn profile(&self) -> &FidelityProfile {
        &self.profiles[self.fidelity]
    }

    /// The current episode's scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
}

impl Camera for ForestCamera {
    fn size(&self) -> (usize, usize) {
        (self.height, self.width)
    }

    /// Rebuilds the forest for `episode_seed` around `goal`. A fidelity index beyond the names
    /// given at construction uses the last (richest) one.
    fn reset(&mut self, episode_seed: u64, goal: [f32; 3], fidelity: usize) {
        debug_assert!(
            fidelity < self.profiles.len(),
            "fidelity index {fidelity} out of range"
        );
        self.fidelity = fidelity.min(self.profiles.len() - 1);
        build_forest(&mut self.scene, &self.forest, episode_seed, goal);
    }

    fn render(&mut self, position: [f32; 3], pitch: f32, yaw: f32, out: &mut [u8]) {
        let view = View {
            position,
            yaw,
            pitch,
            fov_x_deg: self.fov_deg,
        };
        let profile = self.profiles[self.fidelity];
        self.renderer
            .render(&self.scene, &view, &profile, self.height, self.width, out);
    }
}

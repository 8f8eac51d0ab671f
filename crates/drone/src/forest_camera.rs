//! `ForestCamera`: the [`Camera`] the drone environment sees through — the forest of
//! [`scene`](crate::scene) drawn by ficl-render — and `RenderConfig`, its `[render]` table.
//!
//! One camera per environment: it owns its scene and renderer scratch, rebuilt in place on each
//! reset (no allocation once warm), so `VecEnv` renders its environments in parallel. The fidelity
//! index given at reset selects a profile by the curriculum's fidelity names (e.g. `["LF1",
//! "LF2", "HF"]`, or `["HF"]` for an HF-only curriculum). The image size comes from the caller
//! (the drone config's `[drone.image]`), so there is one source of truth for it.

use ficl_core::env::{EnvError, ImagePlanes};
use ficl_render::{FidelityProfile, Pinhole, Planes, Renderer, Scene};
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::config::ConfigError;
use crate::levels::FidelityLevels;
use crate::scene::{build_forest_with, ForestConfig, Worker};

/// Camera and rendering settings. Embedded as the experiment's `[render]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RenderToml")]
pub struct RenderConfig {
    /// Horizontal (= vertical, for square images) field of view, degrees, in [10, 150]
    /// (default 60; ours: ±30° covers the goal spread of every difficulty from the start,
    /// ±18.4° at near, and keeps the worker ~7 px tall at 15 m in a 64 × 64 image).
    pub fov_deg: f32,
    /// The camera's fixed pitch on its mount, degrees, in [−90, 90], added to the drone's pitch
    /// when it renders (default 0: it looks along the body; negative looks down). Ours: a
    /// camera that looks at the ground without the policy first learning to pitch down.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub mount_pitch_deg: f32,
    /// The fidelity levels by name (`[render.levels.<name>]`, see [`FidelityLevels`]): LF1, LF2
    /// and HF ship; a partial table overrides only the fields it names; a new name adds a level.
    pub levels: FidelityLevels,
    /// Forest layout and ground height.
    pub forest: ForestConfig,
}

/// `[render]` as written: the current layout, and the old one (`[render.lf1]`, `[render.lf2]`,
/// `[render.hf]`) that run directories written before fidelity levels were data still hold.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RenderToml {
    fov_deg: Option<f32>,
    mount_pitch_deg: Option<f32>,
    levels: Option<FidelityLevels>,
    #[serde(default, deserialize_with = "lf1_over")]
    lf1: Option<FidelityProfile>,
    #[serde(default, deserialize_with = "lf2_over")]
    lf2: Option<FidelityProfile>,
    #[serde(default, deserialize_with = "hf_over")]
    hf: Option<FidelityProfile>,
    forest: Option<ForestConfig>,
}

impl TryFrom<RenderToml> for RenderConfig {
    type Error = String;
    fn try_from(t: RenderToml) -> Result<Self, String> {
        let d = RenderConfig::default();
        let legacy = [("LF1", t.lf1), ("LF2", t.lf2), ("HF", t.hf)];
        if t.levels.is_some() && legacy.iter().any(|(_, p)| p.is_some()) {
            return Err("render.lf1, render.lf2 and render.hf are the old names of \
                        render.levels.LF1, .LF2 and .HF: give the levels in one of the two forms"
                .into());
        }
        let mut levels = t.levels.unwrap_or(d.levels);
        for (name, p) in legacy {
            if let Some(p) = p {
                levels.set(name, p);
            }
        }
        Ok(RenderConfig {
            fov_deg: t.fov_deg.unwrap_or(d.fov_deg),
            mount_pitch_deg: t.mount_pitch_deg.unwrap_or(d.mount_pitch_deg),
            levels,
            forest: t.forest.unwrap_or(d.forest),
        })
    }
}

/// The one colour of a blanked camera (docs/method.md §8.5): the sky's horizon colour, as the renderer
/// quantises it, so a blank image looks like an empty view rather than a black screen.
pub fn blank_sky_rgb() -> [u8; 3] {
    ficl_render::Environment::default()
        .sky_horizon
        .map(|v| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            fov_deg: 60.0,
            mount_pitch_deg: 0.0,
            levels: FidelityLevels::default(),
            forest: ForestConfig::default(),
        }
    }
}

/// Resolved configs leave an untilted mount out, so those written before it existed stay as
/// they were.
fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

fn lf1_over<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<FidelityProfile>, D::Error> {
    FidelityProfile::deserialize_over(FidelityProfile::lf1(), d).map(Some)
}

fn lf2_over<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<FidelityProfile>, D::Error> {
    FidelityProfile::deserialize_over(FidelityProfile::lf2(), d).map(Some)
}

fn hf_over<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<FidelityProfile>, D::Error> {
    FidelityProfile::deserialize_over(FidelityProfile::hf(), d).map(Some)
}

impl RenderConfig {
    /// Range checks; field paths start with `render.`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.fov_deg >= 10.0 && self.fov_deg <= 150.0) {
            return Err(ConfigError::new(
                "render.fov_deg",
                format!("must be in [10, 150] (got {})", self.fov_deg),
            ));
        }
        if !(self.mount_pitch_deg >= -90.0 && self.mount_pitch_deg <= 90.0) {
            return Err(ConfigError::new(
                "render.mount_pitch_deg",
                format!("must be in [-90, 90] (got {})", self.mount_pitch_deg),
            ));
        }
        for (name, p) in self.levels.iter() {
            p.validate(&format!("render.levels.{name}")).map_err(|e| {
                ConfigError::new(e.field, format!("must be {} (got {})", e.allowed, e.got))
            })?;
        }
        self.forest.validate("render.forest")
    }

    /// The profile of fidelity level `name` (case-insensitive).
    pub fn profile(&self, name: &str) -> Option<FidelityProfile> {
        self.levels.get(name).copied()
    }

    /// The fidelity level names, in order (cheapest first for the shipped ones).
    pub fn level_names(&self) -> Vec<String> {
        self.levels.names()
    }

    /// Profiles for a curriculum's fidelity names, in order: index `i` is fidelity index `i`.
    pub fn profiles_for<S: AsRef<str>>(
        &self,
        names: &[S],
    ) -> Result<Vec<FidelityProfile>, ConfigError> {
        if names.is_empty() {
            return Err(ConfigError::new(
                "curriculum.fidelities",
                "must not be empty",
            ));
        }
        names
            .iter()
            .map(|n| {
                self.profile(n.as_ref()).ok_or_else(|| {
                    ConfigError::new(
                        "fidelity",
                        format!(
                            "must name a level (render.levels has {}), got {:?}",
                            self.level_names().join(", "),
                            n.as_ref()
                        ),
                    )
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
    /// `render.mount_pitch_deg`, radians.
    mount_pitch: f32,
    forest: ForestConfig,
    profiles: Vec<FidelityProfile>,
    fidelity: usize,
    /// Whether episodes' scenes hold the worker (default: drawn).
    worker: Worker,
    /// What the image carries after RGB (default nothing).
    planes: ImagePlanes,
    scene: Scene,
    renderer: Renderer,
    /// The depth plane as `f32`s, before it is written into the image bytes.
    depth: Vec<f32>,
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
            return Err(ConfigError::new(
                "drone.image",
                format!("must be in 1..=4096 pixels per side (got {height}×{width})"),
            ));
        }
        let profiles = config.profiles_for(fidelity_names)?;
        let mut scene = Scene::new(Default::default(), 8.0);
        scene.build();
        Ok(Self {
            height,
            width,
            fov_deg: config.fov_deg,
            mount_pitch: config.mount_pitch_deg.to_radians(),
            forest: config.forest.clone(),
            profiles,
            fidelity: 0,
            worker: Worker::Drawn,
            planes: ImagePlanes::RGB,
            scene,
            renderer: Renderer::new(),
            depth: Vec::new(),
        })
    }

    /// This camera, writing `planes` after RGB: depth as the renderer measures it, segmentation
    /// as the scene's classes ([`crate::scene::SEGMENTATION_CLASSES`]).
    pub fn with_planes(mut self, planes: ImagePlanes) -> Self {
        self.planes = planes;
        self
    }

    /// This camera, drawing the worker or not from the next reset on (the held-out
    /// evaluation's worker-removed condition).
    pub fn with_worker(mut self, worker: Worker) -> Self {
        self.worker = worker;
        self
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

    fn planes(&self) -> ImagePlanes {
        self.planes
    }

    /// Rebuilds the forest for `episode_seed` around `goal`. A fidelity index beyond the names
    /// given at construction is an error.
    fn reset(
        &mut self,
        episode_seed: u64,
        goal: [f32; 3],
        fidelity: usize,
    ) -> Result<(), EnvError> {
        if fidelity >= self.profiles.len() {
            return Err(EnvError::UnknownFidelity {
                fidelity,
                levels: self.profiles.len(),
            });
        }
        self.fidelity = fidelity;
        build_forest_with(
            &mut self.scene,
            &self.forest,
            episode_seed,
            goal,
            self.worker,
        );
        Ok(())
    }

    fn render(&mut self, position: [f32; 3], pitch: f32, yaw: f32, out: &mut [u8]) {
        // An untilted mount leaves the pitch untouched (not even −0.0 + 0.0).
        let pitch = if self.mount_pitch == 0.0 {
            pitch
        } else {
            pitch + self.mount_pitch
        };
        let view = Pinhole {
            position,
            yaw,
            pitch,
            fov_x_deg: self.fov_deg,
        };
        let profile = self.profiles[self.fidelity];
        let (h, w) = (self.height, self.width);
        if self.planes == ImagePlanes::RGB {
            self.renderer
                .render(&self.scene, &view, &profile, h, w, out);
            return;
        }
        let n = h * w;
        let (rgb, rest) = out.split_at_mut(n * 3);
        let (depth_bytes, labels) = rest.split_at_mut(4 * n * self.planes.depth as usize);
        self.depth
            .resize(if self.planes.depth { n } else { 0 }, 0.0);
        let planes = Planes {
            depth: self.planes.depth.then_some(&mut self.depth[..]),
            labels: self.planes.segmentation.then_some(labels),
        };
        self.renderer
            .render_planes(&self.scene, &view, &profile, h, w, rgb, planes);
        for (bytes, d) in depth_bytes.chunks_exact_mut(4).zip(&self.depth) {
            bytes.copy_from_slice(&d.to_le_bytes());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::WORKER_HEIGHT;
    use ficl_render::Shape;
    use proptest::prelude::*;

    const N: usize = 64;
    const GOAL: [f32; 3] = [45.0, 0.0, 0.0];

    /// FNV-1a over the bytes: a short fingerprint of an image.
    fn fingerprint(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        })
    }

    /// The shipped levels' images, pinned: the renderer is pure f32 arithmetic without
    /// platform-dependent kernels, so the same config gives the same bytes on any x86-64
    /// machine. A change to how levels are configured must not move a pixel.
    #[test]
    fn shipped_levels_render_byte_identical_images() {
        let want: [(&str, u64); 3] = [
            ("LF1", 5540642324664328195),
            ("LF2", 11996104354963008560),
            ("HF", 2064512219320473558),
        ];
        let mut got = Vec::new();
        for (name, _) in want {
            let mut cam = ForestCamera::new(&RenderConfig::default(), N, N, &[name]).unwrap();
            cam.reset(3, [40.0, 0.0, 0.0], 0).unwrap();
            let a = view(&mut cam, [25.0, 0.0, 2.0], -0.1, 0.0);
            let b = view(&mut cam, [10.0, 4.0, 6.0], -0.3, 0.2);
            got.push((name, fingerprint(&a) ^ fingerprint(&b).rotate_left(1)));
        }
        assert_eq!(got, want, "rendered fingerprints");
    }

    fn camera(size: usize) -> ForestCamera {
        let config = RenderConfig::default();
        ForestCamera::new(&config, size, size, &config.level_names()).unwrap()
    }

    fn view(cam: &mut ForestCamera, position: [f32; 3], pitch: f32, yaw: f32) -> Vec<u8> {
        let (h, w) = cam.size();
        let mut out = vec![0u8; h * w * 3];
        cam.render(position, pitch, yaw, &mut out);
        out
    }

    fn is_vest(p: &[u8]) -> bool {
        let (r, g, b) = (p[0] as u32, p[1] as u32, p[2] as u32);
        r >= 80 && 2 * r > 5 * g && 2 * r > 5 * b
    }

    /// Columns of vest-coloured pixels.
    fn vest_columns(image: &[u8], width: usize) -> Vec<usize> {
        image
            .chunks(3)
            .enumerate()
            .filter(|(_, p)| is_vest(p))
            .map(|(i, _)| i % width)
            .collect()
    }

    fn is_sky(p: &[u8]) -> bool {
        p[2] > p[1] && p[2] > p[0]
    }

    /// Number of rows from the top that are mostly sky: the horizon's row.
    fn horizon_row(image: &[u8], width: usize) -> usize {
        image
            .chunks(width * 3)
            .take_while(|row| row.chunks(3).filter(|p| is_sky(p)).count() * 2 > width)
            .count()
    }

    #[test]
    fn the_worker_is_visible_from_15_m_at_every_fidelity_and_absent_facing_away() {
        let mut cam = camera(N);
        for seed in [1, 2, 3] {
            for fidelity in 0..3 {
                cam.reset(seed, GOAL, fidelity).unwrap();
                let front = [GOAL[0] - 15.0, GOAL[1], 0.0];
                let facing = vest_columns(&view(&mut cam, front, 0.0, 0.0), N);
                assert!(
                    !facing.is_empty(),
                    "seed {seed} fidelity {fidelity}: no vest pixels"
                );
                let away = vest_columns(&view(&mut cam, front, 0.0, std::f32::consts::PI), N);
                assert!(
                    away.is_empty(),
                    "seed {seed} fidelity {fidelity}: vest seen facing away"
                );
            }
        }
    }

    #[test]
    fn pitching_up_moves_the_horizon_down() {
        let mut cam = camera(N);
        // From behind the forest looking away from it: the open plain, a clean horizon.
        let behind = [-100.0, 0.0, 0.0];
        for fidelity in 0..3 {
            cam.reset(5, GOAL, fidelity).unwrap();
            let rows: Vec<usize> = [-0.3, 0.0, 0.3]
                .iter()
                .map(|&p| horizon_row(&view(&mut cam, behind, p, std::f32::consts::PI), N))
                .collect();
            assert!(
                (31..=33).contains(&rows[1]),
                "fidelity {fidelity}: level horizon at row {}",
                rows[1]
            );
            assert!(
                rows[0] < rows[1] && rows[1] < rows[2],
                "fidelity {fidelity}: horizon rows {rows:?}"
            );
            // 0.3 rad of a 60° (1.047 rad) field over 64 rows is about 15 rows (tan mapping: more).
            assert!(rows[2] - rows[1] >= 10, "fidelity {fidelity}: {rows:?}");
        }
    }

    #[test]
    fn a_tilted_mount_sees_what_the_level_mount_sees_from_a_pitched_body() {
        let config = RenderConfig {
            mount_pitch_deg: -30.0,
            ..Default::default()
        };
        let mut tilted = ForestCamera::new(&config, N, N, &["LF1", "LF2", "HF"]).unwrap();
        let mut level = camera(N);
        let at = [GOAL[0] - 30.0, GOAL[1], 20.0];
        for fidelity in 0..3 {
            tilted.reset(5, GOAL, fidelity).unwrap();
            level.reset(5, GOAL, fidelity).unwrap();
            let down = view(&mut level, at, -30f32.to_radians(), 0.0);
            assert_eq!(view(&mut tilted, at, 0.0, 0.0), down, "fidelity {fidelity}");
            assert_ne!(view(&mut level, at, 0.0, 0.0), down, "fidelity {fidelity}");
        }
        let text = toml::to_string(&RenderConfig::default()).unwrap();
        assert!(!text.contains("mount_pitch_deg"), "{text}");
        let bad = RenderConfig {
            mount_pitch_deg: -100.0,
            ..Default::default()
        };
        assert_eq!(
            bad.validate().unwrap_err().to_string(),
            "config field render.mount_pitch_deg must be in [-90, 90] (got -100)"
        );
    }

    #[test]
    fn a_fidelity_index_beyond_the_levels_is_an_error_and_changes_nothing() {
        let mut cam = camera(N);
        cam.reset(1, GOAL, 0).unwrap();
        let before = view(&mut cam, [GOAL[0] - 15.0, GOAL[1], 0.0], 0.0, 0.0);
        assert_eq!(
            cam.reset(2, GOAL, 3),
            Err(EnvError::UnknownFidelity {
                fidelity: 3,
                levels: 3
            })
        );
        let after = view(&mut cam, [GOAL[0] - 15.0, GOAL[1], 0.0], 0.0, 0.0);
        assert_eq!(
            before, after,
            "the scene and the level are the episode's before"
        );
    }

    #[test]
    fn yawing_moves_the_worker_sideways() {
        let mut cam = camera(N);
        cam.reset(1, GOAL, 2).unwrap();
        let front = [GOAL[0] - 15.0, GOAL[1], 0.0];
        let mean = |c: Vec<usize>| c.iter().sum::<usize>() as f32 / c.len().max(1) as f32;
        let centre = mean(vest_columns(&view(&mut cam, front, 0.0, 0.0), N));
        // Turning left (yaw > 0) moves what is ahead to the right of the image.
        let left = mean(vest_columns(&view(&mut cam, front, 0.0, 0.2), N));
        let right = mean(vest_columns(&view(&mut cam, front, 0.0, -0.2), N));
        assert!((centre - 31.5).abs() < 3.0, "centred: {centre}");
        assert!(
            left > centre + 8.0 && right < centre - 8.0,
            "{right} < {centre} < {left}"
        );
    }

    #[test]
    fn same_seed_same_image_and_different_seed_different_trees() {
        let (mut a, mut b) = (camera(N), camera(N));
        a.reset(11, GOAL, 2).unwrap();
        b.reset(11, GOAL, 2).unwrap();
        let pose = ([0.0, 0.0, 0.0], 0.05, 0.1);
        let ia = view(&mut a, pose.0, pose.1, pose.2);
        assert_eq!(ia, view(&mut b, pose.0, pose.1, pose.2));
        b.reset(12, GOAL, 2).unwrap();
        let ic = view(&mut b, pose.0, pose.1, pose.2);
        let differing = ia
            .chunks(3)
            .zip(ic.chunks(3))
            .filter(|(x, y)| x != y)
            .count();
        assert!(differing > N * N / 10, "only {differing} pixels differ");
        // Re-rendering after another episode reproduces the first (no state leaks between resets).
        b.reset(11, GOAL, 2).unwrap();
        assert_eq!(ia, view(&mut b, pose.0, pose.1, pose.2));
    }

    #[test]
    fn fidelities_have_the_same_shape_and_lf1_differs_visibly_from_hf() {
        let mut cam = camera(N);
        let mut images = Vec::new();
        for fidelity in 0..3 {
            cam.reset(3, GOAL, fidelity).unwrap();
            assert_eq!(cam.size(), (N, N));
            images.push(view(&mut cam, [0.0, 0.0, 0.0], 0.0, 0.0));
        }
        let mad = |a: &[u8], b: &[u8]| {
            a.iter()
                .zip(b)
                .map(|(&x, &y)| (x as i32 - y as i32).unsigned_abs())
                .sum::<u32>() as f32
                / a.len() as f32
        };
        let lf1_hf = mad(&images[0], &images[2]);
        let lf2_hf = mad(&images[1], &images[2]);
        assert!(lf1_hf > 10.0, "LF1 vs HF mean abs difference {lf1_hf}");
        assert!(
            lf2_hf > 3.0 && lf2_hf < lf1_hf,
            "LF2 vs HF {lf2_hf}, LF1 vs HF {lf1_hf}"
        );
    }

    #[test]
    fn profiles_follow_the_curriculum_fidelity_names() {
        let cfg = RenderConfig::default();
        let mut cam = ForestCamera::new(&cfg, 8, 8, &["HF"]).unwrap();
        cam.reset(1, GOAL, 0).unwrap();
        assert_eq!(Some(*cam.profile()), cfg.profile("HF"));
        assert!(ForestCamera::new(&cfg, 8, 8, &["LF3"])
            .unwrap_err()
            .to_string()
            .contains("LF3"));
        assert!(ForestCamera::new(&cfg, 0, 8, &["HF"]).is_err());
        let factory = ForestCamera::factory(&cfg, 6, 5, &cfg.level_names()).unwrap();
        assert_eq!(factory(3).size(), (6, 5));
    }

    #[test]
    fn render_config_toml_overrides_and_validation() {
        let cfg: RenderConfig = toml::from_str(
            "fov_deg = 75.0\n[levels.lf1]\ndraw_distance = 90.0\n[forest]\nground_z = -2.0",
        )
        .unwrap();
        assert_eq!(cfg.fov_deg, 75.0);
        let lf1 = FidelityProfile {
            draw_distance: 90.0,
            ..FidelityProfile::lf1()
        };
        assert_eq!(cfg.profile("LF1"), Some(lf1));
        assert_eq!(cfg.profile("LF2"), Some(FidelityProfile::lf2()));
        assert_eq!(cfg.forest.ground_z, -2.0);
        cfg.validate().unwrap();
        // The old layout of run directories written before levels were data.
        let old: RenderConfig = toml::from_str("[lf1]\ndraw_distance = 90.0").unwrap();
        assert_eq!(old.profile("LF1"), Some(lf1));
        assert_eq!(old.level_names(), ["LF1", "LF2", "HF"]);
        let both = toml::from_str::<RenderConfig>("[lf1]\n[levels.LF2]").unwrap_err();
        assert!(both.to_string().contains("old names"), "{both}");
        // A config written out reads back the same.
        let back: RenderConfig = toml::from_str(&toml::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(back, cfg);
        assert!(toml::from_str::<RenderConfig>("fov = 75.0").is_err());
        let bad: RenderConfig = toml::from_str("[levels.HF]\nresolution_scale = 2.0").unwrap();
        assert_eq!(
            bad.validate().unwrap_err().to_string(),
            "config field render.levels.HF.resolution_scale must be in (0, 1] (got 2)"
        );
        let bad = RenderConfig {
            fov_deg: 200.0,
            ..RenderConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("config field render.fov_deg"));
    }

    #[test]
    fn a_fourth_level_is_config_only() {
        let cfg: RenderConfig =
            toml::from_str("[levels.MF]\nshadows = false\nresolution_scale = 0.8").unwrap();
        assert_eq!(cfg.level_names(), ["LF1", "LF2", "HF", "MF"]);
        let mut cam = ForestCamera::new(&cfg, 16, 16, &["LF1", "MF"]).unwrap();
        cam.reset(1, GOAL, 1).unwrap();
        assert!(!cam.profile().shadows);
        let e = ForestCamera::new(&cfg, 16, 16, &["XF"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "fidelity must name a level (render.levels has LF1, LF2, HF, MF), got \"XF\""
            ),
            "{e}"
        );
    }

    #[test]
    fn the_worker_is_as_tall_as_documented() {
        let mut cam = camera(8);
        cam.reset(1, GOAL, 0).unwrap();
        let top = cam.scene().primitives()[..5]
            .iter()
            .map(|p| p.bounds().1.z)
            .fold(f32::MIN, f32::max);
        assert!((top - cam.scene().environment.ground_z - WORKER_HEIGHT).abs() < 1e-5);
    }

    #[test]
    fn drone_envs_see_the_forest_through_their_own_cameras() {
        use crate::{DroneConfig, DroneEnv, OBS_LEN};
        use ficl_core::{env::Env, Task, TaskId};
        use rand::SeedableRng;
        let tasks: Vec<Task> = (0..3)
            .map(|f| Task {
                id: TaskId(f),
                difficulty: 0,
                fidelity: f,
            })
            .collect();
        let factory =
            ForestCamera::factory(&RenderConfig::default(), 24, 24, &["LF1", "LF2", "HF"]).unwrap();
        let mut envs = DroneEnv::many(&DroneConfig::default(), &tasks, 2, Some(&factory)).unwrap();
        let mut obs = [0.0f32; OBS_LEN];
        let mut images = Vec::new();
        for (i, env) in envs.iter_mut().enumerate() {
            let mut image = vec![0u8; 24 * 24 * 3];
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(i as u64);
            env.reset(TaskId(2), &mut rng, &mut obs, &mut image)
                .unwrap();
            assert!(
                image.chunks(3).all(|p| p != [0, 0, 0]),
                "a rendered view, not a black frame"
            );
            let before = image.clone();
            // Yaw hard for a few steps: the view must change.
            for _ in 0..10 {
                env.step(&[0.0, 0.0, 0.0, 0.0, 1.0], &mut obs, &mut image)
                    .unwrap();
            }
            assert_ne!(before, image);
            images.push(before);
        }
        assert_ne!(
            images[0], images[1],
            "different episode seeds, different forests"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        /// Any pose — inside trees, under the ground, beyond the pitch limit, far away — renders
        /// a full image without panicking; no pixel is black, which is what a NaN would quantise
        /// to (every surface has ambient light and a non-black albedo).
        #[test]
        fn random_poses_render_without_garbage(
            seed in 0u64..1000,
            fidelity in 0usize..3,
            x in -150.0f32..350.0, y in -200.0f32..200.0, z in -8.0f32..30.0,
            pitch in -3.0f32..3.0, yaw in -10.0f32..10.0,
            inside in proptest::option::of(0usize..400),
        ) {
            let mut cam = camera(16);
            cam.reset(seed, [45.0, 10.0, 0.0], fidelity).unwrap();
            // Optionally put the camera inside a primitive (a trunk, a crown, the worker).
            let position = match inside {
                Some(k) => {
                    let prims = cam.scene().primitives();
                    let p = &prims[k % prims.len()];
                    match p.shape {
                        Shape::Sphere { center, .. } => center,
                        Shape::Cylinder { base, height, .. } | Shape::Cone { base, height, .. } => {
                            [base[0], base[1], base[2] + 0.3 * height]
                        }
                        Shape::Box { min, max } => std::array::from_fn(|i| 0.5 * (min[i] + max[i])),
                    }
                }
                None => [x, y, z],
            };
            let image = view(&mut cam, position, pitch, yaw);
            prop_assert_eq!(image.len(), 16 * 16 * 3);
            prop_assert!(image.chunks(3).all(|p| p != [0, 0, 0]), "black pixel at {:?}", position);
        }
    }
}

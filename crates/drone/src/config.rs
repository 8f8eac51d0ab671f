//! `DroneConfig`: every constant of the drone scenario, with the thesis' values as defaults.
//!
//! Grouped by meaning (dynamics, reward, episode, difficulty levels, image) so that the experiment
//! crate can embed it as a `[drone]` TOML table; unknown fields are errors. Each field documents
//! its unit, default and source (docs/method.md §7: thesis eq. 4.1–4.14, tables 4.1–4.4; "(ours)" marks
//! choices the thesis leaves open). [`DroneConfig::validate`] checks ranges and names the field by
//! its table path. This file holds data only; the physics lives in `dynamics`.

use ficl_core::env::ImagePlanes;
use serde::{Deserialize, Serialize};

/// All parameters of the drone scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DroneConfig {
    /// Decision interval k (action repeat): physics steps of Δt per policy decision, ≥ 1
    /// (default 1: the thesis, one decision per Δt; ours). A decision applies its action for k
    /// steps, its reward is the sum of theirs, and the camera renders once, after the last.
    /// Dynamics, reward and `Tmax` (in physics steps) do not depend on it; an episode that
    /// reaches the goal or `Tmax` mid-decision ends there.
    pub decision_interval: u32,
    pub dynamics: DynamicsConfig,
    pub reward: RewardConfig,
    pub episode: EpisodeConfig,
    /// Difficulty levels, easiest first (default: thesis tables 4.2–4.4: near, mid, far). Users may
    /// add levels; tasks refer to them by index. A `[[difficulties]]` list replaces the default.
    pub difficulties: Vec<DifficultyLevel>,
    pub image: ImageConfig,
    /// What the camera writes per pixel (default `["rgb"]`; ours): RGB always, depth and
    /// segmentation planes after it when named (see `ficl_core::env::ObsSpec` for the layout,
    /// [`crate::SEGMENTATION_CLASSES`] for the classes). The policy network reads RGB only.
    #[serde(skip_serializing_if = "is_rgb_only")]
    pub observations: Vec<Observation>,
}

/// One output of the drone's camera (`drone.observations`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observation {
    /// Colour, `u8` × 3 per pixel.
    Rgb,
    /// Metres along the pixel's ray to its first hit, `f32` (`ficl_render::DEPTH_FAR` where the
    /// ray meets nothing within the level's draw distance).
    Depth,
    /// The class of what the pixel's ray hit first, `u8` (`crate::SEGMENTATION_CLASSES`).
    Segmentation,
}

/// Resolved configs leave the default camera output out, so those written before it existed
/// stay as they were.
fn is_rgb_only(o: &[Observation]) -> bool {
    o == [Observation::Rgb]
}

/// Rigid-body constants and integration step (thesis table 4.1, eq. 4.3–4.11).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicsConfig {
    /// Integration step Δt, seconds (default 1/30; table 4.1).
    pub dt: f64,
    /// Air density ρ, kg/m³ (default 1.204; table 4.1).
    pub air_density: f64,
    /// Drag coefficient C_d, dimensionless (default 0.8; table 4.1).
    pub drag_coefficient: f64,
    /// Reference area A, m² (default 0.2·0.2 = 0.04; table 4.1).
    pub area: f64,
    /// Mass m, kg (default 1; table 4.1).
    pub mass: f64,
    /// Maximum thrust λ_max per local axis, N (default 30; table 4.1).
    pub max_thrust: f64,
    /// Maximum pitch and yaw rate r_max, rad/s (default π/2; table 4.1).
    pub max_rate: f64,
    /// Pitch is clamped to [−pitch_limit, pitch_limit], rad (default π/2: a camera gimbal; ours).
    pub pitch_limit: f64,
}

/// Reward and goal termination (thesis eq. 4.13–4.14).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// γ_d, reward per unit of distance gained toward the goal, 1/m (default 0.0001; eq. 4.13).
    pub distance_weight: f64,
    /// γ_g, one-off reward on reaching the goal, dimensionless (default 0.1; eq. 4.13).
    pub goal_bonus: f64,
    /// ε_g, goal radius: the episode terminates when the drone–goal distance is ≤ this, m
    /// (default 8; eq. 4.14).
    pub goal_radius: f64,
}

/// Episode randomisation and time limit (thesis §4.2, eq. 4.1, 4.14).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Time limit factor: `Tmax = ceil(factor · d0)` steps, `d0` the start distance in m
    /// (default 6.4 steps/m; eq. 4.14; the rounding is ours, see `episode::time_limit`).
    pub time_limit_factor: f64,
    /// Observation offsets s_x, s_y, s_z ~ U[−range, range] per axis per episode, m (default 30;
    /// eq. 4.1).
    pub offset_range: f64,
}

/// One difficulty level: where the goal is drawn (thesis tables 4.2–4.4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DifficultyLevel {
    /// Name used on the command line and in reports (e.g. "near").
    pub name: String,
    /// Mean goal position (x, y, z), m. The drone starts at the origin.
    pub goal_mean: [f64; 3],
    /// Half-width of the uniform goal spread per axis, m: goal = mean + U[−spread, spread].
    pub goal_spread: [f64; 3],
}

/// Camera image size (thesis §4: 256×256 RGB; smaller sizes for CPU training are ours). Every
/// fidelity level renders this same size, so one network sees them all.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImageConfig {
    /// Image height, pixels (default 256; thesis).
    pub height: usize,
    /// Image width, pixels (default 256; thesis).
    pub width: usize,
}

impl Default for DroneConfig {
    fn default() -> Self {
        Self {
            decision_interval: 1,
            dynamics: DynamicsConfig::default(),
            reward: RewardConfig::default(),
            episode: EpisodeConfig::default(),
            difficulties: default_difficulties(),
            image: ImageConfig::default(),
            observations: vec![Observation::Rgb],
        }
    }
}

impl Default for DynamicsConfig {
    fn default() -> Self {
        Self {
            dt: 1.0 / 30.0,
            air_density: 1.204,
            drag_coefficient: 0.8,
            area: 0.04, // 0.2 m · 0.2 m
            mass: 1.0,
            max_thrust: 30.0,
            max_rate: std::f64::consts::FRAC_PI_2,
            pitch_limit: std::f64::consts::FRAC_PI_2,
        }
    }
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            distance_weight: 0.0001,
            goal_bonus: 0.1,
            goal_radius: 8.0,
        }
    }
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            time_limit_factor: 6.4,
            offset_range: 30.0,
        }
    }
}

impl Default for ImageConfig {
    fn default() -> Self {
        Self {
            height: 256,
            width: 256,
        }
    }
}

/// The thesis difficulty table (tables 4.2–4.4).
pub fn default_difficulties() -> Vec<DifficultyLevel> {
    let level = |name: &str, x: f64, spread_y: f64| DifficultyLevel {
        name: name.to_string(),
        goal_mean: [x, 0.0, 0.0],
        goal_spread: [5.0, spread_y, 0.0],
    };
    vec![
        level("near", 45.0, 15.0),
        level("mid", 105.0, 30.0),
        level("far", 235.0, 45.0),
    ]
}

/// A config value out of its allowed range, naming the field by its table path: ficl-core's,
/// the one shape of a config error in every crate.
pub use ficl_core::ConfigError;

impl DroneConfig {
    /// The camera planes `observations` asks for after RGB.
    pub fn planes(&self) -> ImagePlanes {
        ImagePlanes {
            depth: self.observations.contains(&Observation::Depth),
            segmentation: self.observations.contains(&Observation::Segmentation),
        }
    }

    /// Check every field's range. Field paths are relative to the `[drone]` table.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !self.observations.contains(&Observation::Rgb) {
            return Err(ConfigError::new(
                "drone.observations",
                format!(
                    "must include \"rgb\" (the image always starts with it; \
                 allowed: \"rgb\", \"depth\", \"segmentation\"), got {:?}",
                    self.observations
                ),
            ));
        }
        for (i, o) in self.observations.iter().enumerate() {
            if self.observations[..i].contains(o) {
                return Err(ConfigError::new(
                    "drone.observations",
                    format!("names {o:?} twice (got {:?})", self.observations),
                ));
            }
        }
        if self.decision_interval == 0 {
            return Err(ConfigError::new(
                "drone.decision_interval",
                "must be ≥ 1 physics step per decision (got 0)",
            ));
        }
        let d = &self.dynamics;
        positive("drone.dynamics.dt", d.dt)?;
        non_negative("drone.dynamics.air_density", d.air_density)?;
        non_negative("drone.dynamics.drag_coefficient", d.drag_coefficient)?;
        non_negative("drone.dynamics.area", d.area)?;
        positive("drone.dynamics.mass", d.mass)?;
        positive("drone.dynamics.max_thrust", d.max_thrust)?;
        non_negative("drone.dynamics.max_rate", d.max_rate)?;
        if !(d.pitch_limit >= 0.0 && d.pitch_limit <= std::f64::consts::FRAC_PI_2) {
            return Err(ConfigError::new(
                "drone.dynamics.pitch_limit",
                format!("must be in [0, π/2] (got {})", d.pitch_limit),
            ));
        }
        let r = &self.reward;
        finite("drone.reward.distance_weight", r.distance_weight)?;
        finite("drone.reward.goal_bonus", r.goal_bonus)?;
        non_negative("drone.reward.goal_radius", r.goal_radius)?;
        positive(
            "drone.episode.time_limit_factor",
            self.episode.time_limit_factor,
        )?;
        non_negative("drone.episode.offset_range", self.episode.offset_range)?;
        if self.difficulties.is_empty() {
            return Err(ConfigError::new(
                "drone.difficulties",
                "must list at least one level (got none)",
            ));
        }
        for (i, level) in self.difficulties.iter().enumerate() {
            if level.name.is_empty() {
                return Err(ConfigError::new(
                    format!("drone.difficulties[{i}].name"),
                    "must not be empty".to_string(),
                ));
            }
            if self.difficulties[..i].iter().any(|l| l.name == level.name) {
                return Err(ConfigError::new(
                    format!("drone.difficulties[{i}].name"),
                    format!("must be unique (got {:?} twice)", level.name),
                ));
            }
            for axis in 0..3 {
                finite(
                    &format!("drone.difficulties[{i}].goal_mean[{axis}]"),
                    level.goal_mean[axis],
                )?;
                non_negative(
                    &format!("drone.difficulties[{i}].goal_spread[{axis}]"),
                    level.goal_spread[axis],
                )?;
            }
        }
        if self.image.height == 0 || self.image.width == 0 {
            return Err(ConfigError::new(
                "drone.image",
                format!(
                    "height and width must be ≥ 1 (got {}×{})",
                    self.image.height, self.image.width
                ),
            ));
        }
        Ok(())
    }

    /// Index of the difficulty level called `name`.
    pub fn difficulty_index(&self, name: &str) -> Option<usize> {
        self.difficulties.iter().position(|l| l.name == name)
    }
}

fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(field, format!("must be finite (got {v})")))
    }
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, format!("must be > 0 (got {v})")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(field, format!("must be ≥ 0 (got {v})")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_thesis_values_and_valid() {
        let c = DroneConfig::default();
        c.validate().unwrap();
        assert_eq!(c.decision_interval, 1);
        assert_eq!(c.dynamics.dt, 1.0 / 30.0);
        assert_eq!(c.dynamics.area, 0.04);
        assert_eq!(c.dynamics.max_thrust, 30.0);
        assert_eq!(c.reward.goal_radius, 8.0);
        assert_eq!(c.episode.time_limit_factor, 6.4);
        let names: Vec<_> = c.difficulties.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["near", "mid", "far"]);
        assert_eq!(c.difficulties[2].goal_mean, [235.0, 0.0, 0.0]);
        assert_eq!(c.difficulties[2].goal_spread, [5.0, 45.0, 0.0]);
        assert_eq!(c.difficulty_index("mid"), Some(1));
        assert_eq!(c.difficulty_index("nope"), None);
    }

    #[test]
    fn empty_toml_gives_defaults_and_levels_can_be_added() {
        let c: DroneConfig = toml::from_str("").unwrap();
        assert_eq!(c, DroneConfig::default());
        let c: DroneConfig = toml::from_str(
            r#"
            [reward]
            goal_radius = 4.0
            [[difficulties]]
            name = "tiny"
            goal_mean = [20.0, 0.0, 0.0]
            goal_spread = [0.0, 0.0, 0.0]
            "#,
        )
        .unwrap();
        c.validate().unwrap();
        assert_eq!(c.reward.goal_radius, 4.0);
        assert_eq!(c.reward.goal_bonus, 0.1);
        assert_eq!(c.difficulties.len(), 1);
        assert_eq!(c.difficulties[0].name, "tiny");
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let err = toml::from_str::<DroneConfig>("[dynamics]\nmas = 2.0\n").unwrap_err();
        assert!(err.to_string().contains("unknown field `mas`"), "{err}");
    }

    #[test]
    fn validation_names_the_field_and_range() {
        let mut c = DroneConfig::default();
        c.dynamics.mass = -1.0;
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "config field drone.dynamics.mass must be > 0 (got -1)"
        );
        let mut c = DroneConfig::default();
        c.difficulties[1].goal_spread[1] = -3.0;
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "config field drone.difficulties[1].goal_spread[1] must be ≥ 0 (got -3)"
        );
        let mut c = DroneConfig::default();
        c.difficulties[2].name = "near".into();
        assert!(c.validate().unwrap_err().to_string().contains("unique"));
        let c = DroneConfig {
            decision_interval: 0,
            ..DroneConfig::default()
        };
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("drone.decision_interval"));
        let mut c = DroneConfig::default();
        c.dynamics.pitch_limit = 2.0;
        assert!(c.validate().is_err());
    }
}

//! Scenario presets: the environments the project studies, by name, with what belongs to the
//! environment of the project's student — `thesis` and `seeing` — so that a user gets the
//! environment of a study without a checkout (`ficl.make_vec(scenario="seeing")`, a config's
//! `base = "scenario:seeing"`).
//!
//! A preset is a list of TOML layers merged table by table (tables key by key, other values
//! replaced), the files of `configs/scenario/` compiled into the binary. It holds `[drone]` and
//! `[render]` tables only: no curriculum, teacher or learner. Tests in the experiment crate check
//! that each preset is the environment of the study it names (configs/hf-noncl.toml for
//! `thesis`, the seeing campaign's arms for `seeing`).

use crate::config::ConfigError;

const STUDENT_ENV: &str = include_str!("../../../configs/scenario/student-env.toml");
const SEEING_TASK: &str = include_str!("../../../configs/scenario/seeing.toml");
const MOUNTED_CAMERA: &str = include_str!("../../../configs/scenario/mounted-camera.toml");

/// One named environment.
#[derive(Clone, Copy, Debug)]
pub struct ScenarioPreset {
    pub name: &'static str,
    /// One line: what the environment is.
    pub about: &'static str,
    /// TOML documents merged in order.
    layers: &'static [&'static str],
}

/// The shipped presets.
pub const SCENARIOS: &[ScenarioPreset] = &[
    ScenarioPreset {
        name: "thesis",
        about: "the thesis task (level camera, worker within ±5 m of the told target's x) with \
                the project's student's decision interval 4 and 64 × 64 images",
        layers: &[STUDENT_ENV],
    },
    ScenarioPreset {
        name: "seeing",
        about: "the seeing task: a search 40 m up with ±150 m target noise, a 100° camera \
                mounted 30° down and the worker's signal panel (the seeing campaign's \
                environment), decision interval 4, 64 × 64 images",
        layers: &[STUDENT_ENV, SEEING_TASK, MOUNTED_CAMERA],
    },
];

/// The preset named `name`, or an error listing the names.
pub fn preset(name: &str) -> Result<&'static ScenarioPreset, ConfigError> {
    SCENARIOS.iter().find(|p| p.name == name).ok_or_else(|| {
        let names: Vec<&str> = SCENARIOS.iter().map(|p| p.name).collect();
        ConfigError::new(
            "scenario",
            format!("must be one of {} (got {name:?})", names.join(", ")),
        )
    })
}

impl ScenarioPreset {
    /// The merged `[drone]` and `[render]` tables.
    pub fn tables(&self) -> toml::Table {
        let mut merged = toml::Table::new();
        for layer in self.layers {
            let doc: toml::Table = toml::from_str(layer)
                .unwrap_or_else(|e| panic!("the {} preset's TOML is invalid: {e}", self.name));
            merge(&mut merged, doc);
        }
        merged
    }
}

/// Merges `over` into `dst`: tables key by key, anything else replaced whole (arrays too, so a
/// layer's `[[drone.difficulties]]` replaces the list, as in the config loader).
pub fn merge(dst: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (dst.get_mut(&key), value) {
            (Some(toml::Value::Table(d)), toml::Value::Table(o)) => merge(d, o),
            (_, v) => {
                dst.insert(key, v);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DroneConfig, RenderConfig};

    fn parse(name: &str) -> (DroneConfig, RenderConfig) {
        let mut t = preset(name).unwrap().tables();
        assert!(t.keys().all(|k| k == "drone" || k == "render"), "{t:?}");
        let drone = t
            .remove("drone")
            .map_or(Ok(DroneConfig::default()), |v| v.try_into());
        let render = t
            .remove("render")
            .map_or(Ok(RenderConfig::default()), |v| v.try_into());
        (drone.unwrap(), render.unwrap())
    }

    #[test]
    fn every_preset_parses_and_carries_the_students_environment() {
        for p in SCENARIOS {
            let (drone, render) = parse(p.name);
            drone.validate().unwrap();
            render.validate().unwrap();
            assert_eq!(drone.decision_interval, 4, "{}", p.name);
            assert_eq!((drone.image.height, drone.image.width), (64, 64));
        }
        let (thesis_drone, thesis_render) = parse("thesis");
        assert_eq!(thesis_render, RenderConfig::default());
        assert_eq!(
            thesis_drone.difficulties,
            DroneConfig::default().difficulties
        );
        let (seeing_drone, seeing_render) = parse("seeing");
        assert_eq!(seeing_render.fov_deg, 100.0);
        assert_eq!(seeing_render.mount_pitch_deg, -30.0);
        assert_eq!(seeing_render.forest.ground_z, -40.0);
        assert_eq!(seeing_drone.episode.offset_range, 150.0);
        assert_eq!(
            seeing_drone.difficulties[2].goal_spread,
            [150.0, 150.0, 0.0]
        );
    }

    #[test]
    fn an_unknown_scenario_lists_the_names() {
        let e = preset("seing").unwrap_err().to_string();
        assert_eq!(
            e,
            "config field scenario must be one of thesis, seeing (got \"seing\")"
        );
    }
}

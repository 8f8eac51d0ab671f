//! How an outer iteration is made (docs/method.md §8.1): the two schedules and the defaults of their
//! parameters, defined once for the run config's `[run]` table (ficl-experiment's runner) and the
//! teacher bench's `[schedule]` table (ficl-teacher-lab's model of the runner), so that the
//! bench cannot drift from what a run does.
//!
//! Only names and defaults live here; collecting an iteration is the runner's (with real
//! environments) or the lab's (with a synthetic student).

use serde::{Deserialize, Serialize};

/// Environments stepped together (`num_envs`) when a config does not say.
pub const DEFAULT_NUM_ENVS: usize = 8;

/// Iteration schedule: once an iteration holds this many environment steps no new episode
/// starts (`min_steps_per_iteration`) when a config does not say.
pub const DEFAULT_MIN_STEPS_PER_ITERATION: u64 = 2048;

/// Episode schedule: steps every environment takes per iteration (`rollout_steps`) when a config
/// does not say; an iteration is `num_envs · rollout_steps` steps (8 · 128 = 1024).
pub const DEFAULT_ROLLOUT_STEPS: u64 = 128;

/// The values of `run.schedule` and of a bench entry's `schedule`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    /// One task per outer iteration, drawn by the teacher; the iteration holds whole episodes
    /// of it (thesis §3.3, docs/method.md §3). The run config's default.
    #[default]
    Iteration,
    /// Every environment draws its own task at each reset; an iteration is a fixed number of
    /// steps, episodes run on across iterations (docs/method.md §8.1).
    Episode,
}

impl Schedule {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Iteration => "iteration",
            Self::Episode => "episode",
        }
    }

    /// The knob that only the *other* schedule uses, by the schedule's config name
    /// (`"iteration"` → `rollout_steps`); `None` for a name that is no schedule.
    pub fn unused_knob(name: &str) -> Option<&'static str> {
        match name {
            "iteration" => Some("rollout_steps"),
            "episode" => Some("min_steps_per_iteration"),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde() {
        #[derive(Deserialize)]
        struct T {
            s: Schedule,
        }
        for (s, other) in [
            (Schedule::Iteration, "rollout_steps"),
            (Schedule::Episode, "min_steps_per_iteration"),
        ] {
            let t: T = toml::from_str(&format!("s = \"{}\"", s.as_str())).unwrap();
            assert_eq!(t.s, s);
            assert_eq!(Schedule::unused_knob(s.as_str()), Some(other));
        }
        assert_eq!(Schedule::unused_knob("epsiode"), None);
    }
}

//! The curriculum: every (difficulty, fidelity) pair of two lists of level names, and its target.
//!
//! Task ids are **fidelity-major**: `id = fidelity_index * n_difficulties + difficulty_index`, so
//! for the FICL 3×3 curriculum ids 0–2 are LF1 near/mid/far, 3–5 LF2, 6–8 HF (thesis table 4.2).
//! The target task is the last difficulty at the last fidelity unless the config names another.
//! The curriculum knows only names: what a difficulty or a fidelity *means* is the environment's
//! business. [`ConfigError`], the error of every config check in this crate, lives here too.

use serde::{Deserialize, Serialize};

use crate::task::{Task, TaskId};

/// A config value outside its allowed range, naming the field by its table path.
///
/// Displays as `config field teacher.alpha must be in (0, 1] (got 1.5)`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("config field {field} {problem}")]
pub struct ConfigError {
    /// Table path of the field, e.g. `teacher.alpha`.
    pub field: String,
    /// What is wrong and what is allowed, e.g. `must be in (0, 1] (got 1.5)`.
    pub problem: String,
}

impl ConfigError {
    pub fn new(field: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            problem: problem.into(),
        }
    }
}

/// The target task by level names: `target = { difficulty = "far", fidelity = "HF" }`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetConfig {
    pub difficulty: String,
    pub fidelity: String,
}

/// The `[curriculum]` table.
///
/// ```toml
/// [curriculum]
/// difficulties = ["near", "mid", "far"]
/// fidelities = ["LF1", "LF2", "HF"]
/// # target = { difficulty = "far", fidelity = "HF" }   # the default
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurriculumConfig {
    /// Difficulty level names, easiest first (at least one, unique).
    pub difficulties: Vec<String>,
    /// Fidelity level names, cheapest first by convention (at least one, unique). The teacher
    /// never needs to know which is "high": fidelities matter to it only through their costs.
    pub fidelities: Vec<String>,
    /// The task evaluation runs on; default: last difficulty at the last fidelity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetConfig>,
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

impl CurriculumConfig {
    /// FICL (docs/method.md §4): {near, mid, far} × {LF1, LF2, HF}, 9 tasks, target far/HF = id 8.
    pub fn ficl() -> Self {
        Self {
            difficulties: names(&["near", "mid", "far"]),
            fidelities: names(&["LF1", "LF2", "HF"]),
            target: None,
        }
    }

    /// HF TSCL (docs/method.md §4): {near, mid, far} × {HF}, 3 tasks, target far/HF = id 2.
    pub fn hf_tscl() -> Self {
        Self {
            difficulties: names(&["near", "mid", "far"]),
            fidelities: names(&["HF"]),
            target: None,
        }
    }

    /// HF non-CL (docs/method.md §4): {far} × {HF}, one task whose id *within this curriculum* is 0.
    pub fn hf_noncl() -> Self {
        Self {
            difficulties: names(&["far"]),
            fidelities: names(&["HF"]),
            target: None,
        }
    }
}

/// Difficulty × fidelity names → tasks with fidelity-major ids, plus the target task.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Curriculum {
    difficulties: Vec<String>,
    fidelities: Vec<String>,
    target: TaskId,
}

fn check_names(field: &str, list: &[String]) -> Result<(), ConfigError> {
    if list.is_empty() {
        return Err(ConfigError::new(
            field,
            "must name at least one level (got [])",
        ));
    }
    for (i, name) in list.iter().enumerate() {
        if name.trim().is_empty() {
            return Err(ConfigError::new(
                format!("{field}[{i}]"),
                "must be a non-empty name",
            ));
        }
        if list[..i].contains(name) {
            return Err(ConfigError::new(
                field,
                format!("must not repeat a name (\"{name}\" appears twice)"),
            ));
        }
    }
    Ok(())
}

impl Curriculum {
    /// Checks the names (non-empty, unique) and resolves the target by name.
    pub fn from_config(config: &CurriculumConfig) -> Result<Self, ConfigError> {
        check_names("curriculum.difficulties", &config.difficulties)?;
        check_names("curriculum.fidelities", &config.fidelities)?;
        let n_d = config.difficulties.len();
        let target = match &config.target {
            None => TaskId(config.fidelities.len() * n_d - 1),
            Some(t) => {
                let d = config
                    .difficulties
                    .iter()
                    .position(|n| *n == t.difficulty)
                    .ok_or_else(|| {
                        ConfigError::new(
                            "curriculum.target.difficulty",
                            format!(
                                "must be one of {:?} (got \"{}\")",
                                config.difficulties, t.difficulty
                            ),
                        )
                    })?;
                let f = config
                    .fidelities
                    .iter()
                    .position(|n| *n == t.fidelity)
                    .ok_or_else(|| {
                        ConfigError::new(
                            "curriculum.target.fidelity",
                            format!(
                                "must be one of {:?} (got \"{}\")",
                                config.fidelities, t.fidelity
                            ),
                        )
                    })?;
                TaskId(f * n_d + d)
            }
        };
        Ok(Self {
            difficulties: config.difficulties.clone(),
            fidelities: config.fidelities.clone(),
            target,
        })
    }

    /// Number of tasks, `n_difficulties * n_fidelities`.
    pub fn len(&self) -> usize {
        self.difficulties.len() * self.fidelities.len()
    }

    /// Always false: a curriculum has at least one task.
    pub fn is_empty(&self) -> bool {
        false
    }

    pub fn n_difficulties(&self) -> usize {
        self.difficulties.len()
    }

    pub fn n_fidelities(&self) -> usize {
        self.fidelities.len()
    }

    pub fn difficulties(&self) -> &[String] {
        &self.difficulties
    }

    pub fn fidelities(&self) -> &[String] {
        &self.fidelities
    }

    /// The task evaluation runs on.
    pub fn target(&self) -> TaskId {
        self.target
    }

    /// The id of (difficulty index, fidelity index); `None` if either is out of range.
    pub fn id(&self, difficulty: usize, fidelity: usize) -> Option<TaskId> {
        (difficulty < self.n_difficulties() && fidelity < self.n_fidelities())
            .then(|| TaskId(fidelity * self.n_difficulties() + difficulty))
    }

    /// The task with this id; `None` if out of range.
    pub fn task(&self, id: TaskId) -> Option<Task> {
        (id.0 < self.len()).then(|| Task {
            id,
            difficulty: id.0 % self.n_difficulties(),
            fidelity: id.0 / self.n_difficulties(),
        })
    }

    /// All tasks in id order.
    pub fn tasks(&self) -> impl Iterator<Item = Task> + '_ {
        (0..self.len()).filter_map(|i| self.task(TaskId(i)))
    }

    /// `"<difficulty>/<fidelity>"`, e.g. `far/HF`; `None` if out of range.
    pub fn label(&self, id: TaskId) -> Option<String> {
        self.task(id).map(|t| {
            format!(
                "{}/{}",
                self.difficulties[t.difficulty], self.fidelities[t.fidelity]
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_fidelity_major_and_target_defaults_to_last() {
        let c = Curriculum::from_config(&CurriculumConfig::ficl()).unwrap();
        assert_eq!(c.len(), 9);
        assert_eq!(c.target(), TaskId(8));
        // Thesis table 4.2: 0–2 LF1 near/mid/far, 3–5 LF2, 6–8 HF.
        assert_eq!(c.label(TaskId(0)).unwrap(), "near/LF1");
        assert_eq!(c.label(TaskId(2)).unwrap(), "far/LF1");
        assert_eq!(c.label(TaskId(4)).unwrap(), "mid/LF2");
        assert_eq!(c.label(TaskId(6)).unwrap(), "near/HF");
        let t = c.task(TaskId(5)).unwrap();
        assert_eq!((t.difficulty, t.fidelity), (2, 1));
        assert_eq!(c.id(2, 1), Some(TaskId(5)));
        assert_eq!(c.id(3, 0), None);
        assert_eq!(c.task(TaskId(9)), None);
        let ids: Vec<usize> = c.tasks().map(|t| t.id.0).collect();
        assert_eq!(ids, (0..9).collect::<Vec<_>>());
    }

    #[test]
    fn method_curricula() {
        let hf = Curriculum::from_config(&CurriculumConfig::hf_tscl()).unwrap();
        assert_eq!(hf.len(), 3);
        assert_eq!(hf.label(hf.target()).unwrap(), "far/HF");
        assert_eq!(hf.target(), TaskId(2));
        let non = Curriculum::from_config(&CurriculumConfig::hf_noncl()).unwrap();
        assert_eq!(non.len(), 1);
        assert_eq!(non.target(), TaskId(0));
        assert_eq!(non.label(TaskId(0)).unwrap(), "far/HF");
    }

    #[test]
    fn target_by_name_and_toml() {
        let cfg: CurriculumConfig = toml::from_str(
            r#"difficulties = ["near", "mid", "far"]
               fidelities = ["LF1", "LF2", "HF"]
               target = { difficulty = "mid", fidelity = "LF2" }"#,
        )
        .unwrap();
        assert_eq!(Curriculum::from_config(&cfg).unwrap().target(), TaskId(4));
    }

    #[test]
    fn bad_configs_name_the_field() {
        let mut cfg = CurriculumConfig::ficl();
        cfg.target = Some(TargetConfig {
            difficulty: "far".into(),
            fidelity: "XF".into(),
        });
        let e = Curriculum::from_config(&cfg).unwrap_err();
        assert_eq!(e.field, "curriculum.target.fidelity");
        assert!(e.to_string().contains("got \"XF\""), "{e}");

        let mut cfg = CurriculumConfig::ficl();
        cfg.difficulties.clear();
        let e = Curriculum::from_config(&cfg).unwrap_err();
        assert_eq!(e.field, "curriculum.difficulties");

        let mut cfg = CurriculumConfig::ficl();
        cfg.fidelities = names(&["HF", "HF"]);
        let e = Curriculum::from_config(&cfg).unwrap_err();
        assert!(e.to_string().contains("appears twice"), "{e}");

        let e = toml::from_str::<CurriculumConfig>(
            "difficulties = [\"a\"]\nfidelities = [\"b\"]\ntargets = 1",
        )
        .unwrap_err();
        assert!(e.to_string().contains("unknown field `targets`"), "{e}");
    }
}

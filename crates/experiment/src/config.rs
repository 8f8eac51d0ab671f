//! The experiment configuration: one TOML document per run, `[run]` plus the other crates' tables.
//!
//! `ExperimentConfig` is what a run directory's `config.toml` holds, fully resolved. The `[run]`
//! table is defined here (method label, seed, budget, evaluation schedule, rollout size, optional
//! fixed cost table); `[curriculum]` and `[teacher]` are ficl-core's, `[drone]` and `[render]`
//! ficl-drone's (the latter holding ficl-render's fidelity profiles), `[network]` and `[ppo]` ficl-agent's. Every struct
//! denies unknown fields, so a typo is an error naming the field. `CompareConfig` is the other
//! document kind: a list of method configs, seeds and an override table applied to each.
//!
//! Loading files, `base = "…"` inheritance and `--set` overrides live in `load`; this file only
//! says what a valid document is.

use std::collections::BTreeMap;

use anyhow::{bail, Result};
use ficl_agent::{ComputeDevice, NetworkConfig, PpoConfig};
use ficl_core::curriculum::{Curriculum, CurriculumConfig};
use ficl_core::teacher::TeacherConfig;
use ficl_drone::{DroneConfig, RenderConfig};
use serde::{Deserialize, Serialize};

/// One training run, fully described.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// The outer loop: method label, seed, budget, evaluation, rollouts.
    pub run: RunConfig,
    /// Difficulty × fidelity names and the target task (ficl-core). Required: it is what makes
    /// a method.
    pub curriculum: CurriculumConfig,
    /// The curriculum teacher (ficl-core); defaults to FICL's cost-aware window teacher.
    #[serde(default)]
    pub teacher: TeacherConfig,
    /// The drone scenario (ficl-drone): dynamics, reward, episodes, difficulty levels, image size.
    #[serde(default)]
    pub drone: DroneConfig,
    /// Camera field of view, fidelity profiles and forest layout (ficl-drone / ficl-render).
    #[serde(default)]
    pub render: RenderConfig,
    /// Actor-critic network sizes (ficl-agent).
    #[serde(default)]
    pub network: NetworkConfig,
    /// PPO hyperparameters (ficl-agent).
    #[serde(default)]
    pub ppo: PpoConfig,
}

impl ExperimentConfig {
    /// Every table's range checks plus the cross-table ones: curriculum names known to the
    /// drone and the renderer, the teacher fitting the curriculum, the fixed cost table covering
    /// every fidelity. Errors name the field with its table path.
    pub fn validate(&self) -> Result<()> {
        self.run.validate()?;
        let curriculum = Curriculum::from_config(&self.curriculum)?;
        self.teacher.validate(curriculum.len())?;
        self.drone.validate()?;
        self.render.validate()?;
        self.network.validate()?;
        self.ppo.validate()?;
        for (i, name) in self.curriculum.difficulties.iter().enumerate() {
            if self.drone.difficulty_index(name).is_none() {
                let known: Vec<&str> = self
                    .drone
                    .difficulties
                    .iter()
                    .map(|d| d.name.as_str())
                    .collect();
                bail!(
                    "curriculum.difficulties[{i}] = {name:?} is not a drone difficulty level (drone.difficulties has {})",
                    known.join(", ")
                );
            }
        }
        for (i, name) in self.curriculum.fidelities.iter().enumerate() {
            if self.render.profile(name).is_none() {
                bail!(
                    "curriculum.fidelities[{i}] = {name:?} is not a fidelity level (render.levels has {})",
                    self.render.level_names().join(", ")
                );
            }
            if let Some(fc) = &self.run.cost_table() {
                if !fc.sample_s_per_step.contains_key(name) {
                    bail!(
                        "the {} cost table has no entry for fidelity {name:?} (run.fixed_cost.sample_s_per_step)",
                        self.run.regime_name()
                    );
                }
            }
        }
        Ok(())
    }
}

/// `[run]`: everything the outer loop itself needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Method label used in run-directory names and reports, e.g. `"ficl"`, `"hf-tscl"`,
    /// `"hf-noncl"`. Letters, digits, `-` and `_` only.
    pub method: String,
    /// Master seed: teacher sampling, policy sampling and environment seeds derive from it.
    /// Default 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// When the run stops: the first limit reached. At least one must be set.
    #[serde(default)]
    pub budget: Budget,
    /// Evaluate on the target task every this many outer iterations (SPEC §5 `E`), plus once
    /// before training (iteration 0) and once at the end. Default 5.
    #[serde(default = "default_eval_every")]
    pub eval_every: i64,
    /// Also evaluate whenever the cumulative training seconds cross a multiple of this (an
    /// evaluation schedule on the cost axis, the same for every method whatever its iteration
    /// lengths). Default: none, only `eval_every`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_every_train_s: Option<f64>,
    /// Also evaluate whenever the env steps cross a multiple of this (a cost-free cadence,
    /// the same under every cost regime, so a run can be re-costed). Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_every_env_steps: Option<i64>,
    /// Deterministic evaluation episodes on the target task (SPEC §5 `W`). Default 10.
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: i64,
    /// After training, evaluate the `best_return` and `last` checkpoints on this many held-out
    /// episodes of the target task, each in three conditions (camera on, blanked, worker
    /// removed; `heldout.csv`, issue 21); 0 skips it. Default 100.
    #[serde(default = "default_heldout_episodes")]
    pub heldout_episodes: i64,
    /// Parallel environments of the VecEnv (also used for evaluation). Default 8.
    #[serde(default = "default_num_envs")]
    pub num_envs: i64,
    /// How an outer iteration is made (SPEC §8.1): `iteration` (the thesis schedule: one task per
    /// iteration, whole episodes) or `episode` (every environment draws its own task at each
    /// reset; an iteration is `rollout_steps` steps of every environment). Default `iteration`.
    #[serde(default)]
    pub schedule: Schedule,
    /// Iteration schedule: once this many environment steps are collected, no new episode
    /// starts, and the iteration ends when the last running one does (so it holds only whole
    /// episodes, at least one per environment). Default 2048.
    #[serde(default = "default_min_steps")]
    pub min_steps_per_iteration: i64,
    /// Episode schedule: steps every environment takes per outer iteration, so an iteration is
    /// `num_envs · rollout_steps` samples. Default 128.
    #[serde(default = "default_rollout_steps")]
    pub rollout_steps: i64,
    /// Worker threads for stepping/rendering environments; 0 = one per core. Default 0.
    #[serde(default)]
    pub threads: i64,
    /// What a sampled step and an update cost (SPEC §8.3): `measured` (the wall clock, the
    /// default) or `thesis` (the thesis' sampling costs per fidelity and this project's stated
    /// update cost, [`FixedCost::thesis`]). For another modelled table, set `fixed_cost`.
    #[serde(default)]
    pub cost_regime: CostRegime,
    /// Replace measured costs by this table (deterministic runs and tests); not together with
    /// `cost_regime = "thesis"`. Default: none.
    #[serde(default)]
    pub fixed_cost: Option<FixedCost>,
    /// What the teacher is told a step of a task costs: `sampling` (the thesis' s(a):
    /// simulation, rendering, inference; the default) or `sampling_and_update` (plus the
    /// iteration's update time per sample: the whole wall-clock cost of a trained sample).
    #[serde(default)]
    pub teacher_cost: TeacherCost,
    /// Draw progress bars on a terminal. Default true.
    #[serde(default = "default_true")]
    pub progress: bool,
    /// Where the network runs: `cpu` (default), `cuda` or `wgpu` (those need ficl-agent's cargo
    /// feature of the same name).
    #[serde(default)]
    pub device: ComputeDevice,
}

/// The values of `run.cost_regime`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostRegime {
    /// The wall clock of the machine that runs it (or `run.fixed_cost` when set).
    #[default]
    Measured,
    /// [`FixedCost::thesis`]: a simulator as slow as the thesis' (sampling dominates).
    Thesis,
}

impl CostRegime {
    /// The name reports print for a run of this regime: `measured`, `thesis`, or `fixed` (a
    /// `measured` run with a custom `run.fixed_cost` table).
    pub fn name(self, has_fixed_cost: bool) -> &'static str {
        match (self, has_fixed_cost) {
            (CostRegime::Thesis, _) => "thesis",
            (CostRegime::Measured, true) => "fixed",
            (CostRegime::Measured, false) => "measured",
        }
    }
}

/// The values of `run.teacher_cost`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TeacherCost {
    /// Sampling seconds per step of the task (thesis eq. 3.2's s(a)).
    #[default]
    Sampling,
    /// Sampling seconds per step plus the iteration's update seconds per sample.
    SamplingAndUpdate,
}

/// The values of `run.schedule`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Schedule {
    /// One task per outer iteration, drawn by the teacher; the iteration holds whole episodes
    /// of it (thesis §3.3, SPEC §3).
    #[default]
    Iteration,
    /// Every environment draws its own task at each reset; an iteration is a fixed number of
    /// steps, episodes run on across iterations (SPEC §8.1).
    Episode,
}

impl Schedule {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Iteration => "iteration",
            Self::Episode => "episode",
        }
    }
}

/// `[run.budget]`: the limits of a run; it stops when the first one is reached.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Budget {
    /// Outer iterations.
    pub iterations: Option<i64>,
    /// Environment steps used for training (evaluation steps not counted).
    pub env_steps: Option<i64>,
    /// Training seconds: sampling (simulation + rendering + inference) plus PPO updates,
    /// evaluation excluded. The natural budget for comparing methods on cost.
    pub train_seconds: Option<f64>,
}

/// How much of a run's budget is spent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spent {
    pub iterations: u64,
    pub env_steps: u64,
    pub train_seconds: f64,
}

impl Budget {
    /// The first limit reached, as the run's stop reason, or `None` while every limit is open.
    pub fn exhausted(&self, spent: &Spent) -> Option<&'static str> {
        if self
            .iterations
            .is_some_and(|n| spent.iterations >= n as u64)
        {
            Some("budget: iterations")
        } else if self.env_steps.is_some_and(|n| spent.env_steps >= n as u64) {
            Some("budget: env_steps")
        } else if self.train_seconds.is_some_and(|t| spent.train_seconds >= t) {
            Some("budget: train_seconds")
        } else {
            None
        }
    }

    /// Fraction of the budget spent, in `[0, 1]`: that of the limit nearest to being reached.
    pub fn fraction(&self, spent: &Spent) -> f64 {
        let parts = [
            self.iterations.map(|n| spent.iterations as f64 / n as f64),
            self.env_steps.map(|n| spent.env_steps as f64 / n as f64),
            self.train_seconds.map(|t| spent.train_seconds / t),
        ];
        parts
            .into_iter()
            .flatten()
            .fold(0.0, f64::max)
            .clamp(0.0, 1.0)
    }

    /// The limit a progress bar counts: iterations, else env steps, else training seconds, as
    /// (length, position, unit).
    pub fn progress(&self, spent: &Spent) -> (u64, u64, &'static str) {
        if let Some(n) = self.iterations {
            (n as u64, spent.iterations, "it")
        } else if let Some(n) = self.env_steps {
            (n as u64, spent.env_steps, "steps")
        } else {
            let t = self.train_seconds.unwrap_or(1.0);
            (t.ceil() as u64, spent.train_seconds as u64, "train s")
        }
    }
}

/// `[run.fixed_cost]`: a modelled clock instead of the wall clock. With it, every logged time
/// (`cost_per_step`, `cum_sample_s`, `cum_train_s`, `steps_per_s`) and the time budget are
/// computed from step counts, so a run is bit-for-bit reproducible.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FixedCost {
    /// Seconds per environment step, by fidelity name (e.g. `{ LF1 = 0.007, HF = 0.035 }`).
    /// Every fidelity of the curriculum must be listed; extra names are allowed so that one
    /// table serves all methods.
    pub sample_s_per_step: BTreeMap<String, f64>,
    /// Modelled PPO update seconds per training sample. Default 0.
    #[serde(default)]
    pub update_s_per_step: f64,
}

impl FixedCost {
    /// The `thesis` cost regime: the thesis' sampling costs per step (LF1 0.007, LF2 0.015,
    /// HF 0.035 s, SPEC §7) and an update cost of 1.25 ms per trained sample (the thesis states
    /// no learner cost; docs/cost-regimes.md gives the measurement behind the figure). Sampling
    /// then dominates, as it did in the thesis and as it does not with this fast renderer.
    pub fn thesis() -> FixedCost {
        let sample = [("LF1", 0.007), ("LF2", 0.015), ("HF", 0.035)];
        FixedCost {
            sample_s_per_step: sample.iter().map(|&(f, c)| (f.to_string(), c)).collect(),
            update_s_per_step: 0.00125,
        }
    }
}

impl RunConfig {
    /// The modelled cost table of the run, if its costs are modelled: `fixed_cost`, or the
    /// table of its `cost_regime`.
    pub fn cost_table(&self) -> Option<FixedCost> {
        match self.cost_regime {
            CostRegime::Thesis => Some(FixedCost::thesis()),
            CostRegime::Measured => self.fixed_cost.clone(),
        }
    }

    /// The regime's name as reports print it: `measured`, `thesis`, or `fixed` (a custom table).
    pub fn regime_name(&self) -> &'static str {
        self.cost_regime.name(self.fixed_cost.is_some())
    }
}

fn default_seed() -> u64 {
    1
}
fn default_eval_every() -> i64 {
    5
}
fn default_eval_episodes() -> i64 {
    10
}
fn default_heldout_episodes() -> i64 {
    100
}
fn default_num_envs() -> i64 {
    8
}
fn default_min_steps() -> i64 {
    2048
}
fn default_rollout_steps() -> i64 {
    128
}
fn default_true() -> bool {
    true
}

impl RunConfig {
    /// Checks ranges; errors name the field with its table path and the allowed range.
    pub fn validate(&self) -> Result<()> {
        if self.method.is_empty()
            || !self
                .method
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            bail!(
                "run.method must be non-empty and use only letters, digits, '-' and '_' (got {:?})",
                self.method
            );
        }
        let b = &self.budget;
        if b.iterations.is_none() && b.env_steps.is_none() && b.train_seconds.is_none() {
            bail!(
                "run.budget needs at least one of iterations, env_steps, train_seconds \
                 (e.g. --set run.budget.iterations=100)"
            );
        }
        if let Some(v) = b.iterations {
            positive_int("run.budget.iterations", v)?;
        }
        if let Some(v) = b.env_steps {
            positive_int("run.budget.env_steps", v)?;
        }
        if let Some(v) = b.train_seconds {
            if !(v.is_finite() && v > 0.0) {
                bail!("run.budget.train_seconds must be finite and > 0 (got {v})");
            }
        }
        positive_int("run.eval_every", self.eval_every)?;
        if let Some(t) = self.eval_every_train_s {
            if !(t.is_finite() && t > 0.0) {
                bail!("run.eval_every_train_s must be finite and > 0 (got {t})");
            }
        }
        if let Some(n) = self.eval_every_env_steps {
            positive_int("run.eval_every_env_steps", n)?;
        }
        positive_int("run.eval_episodes", self.eval_episodes)?;
        if self.heldout_episodes < 0 {
            bail!(
                "run.heldout_episodes must be >= 0 (0 skips the held-out evaluation) (got {})",
                self.heldout_episodes
            );
        }
        positive_int("run.num_envs", self.num_envs)?;
        positive_int("run.min_steps_per_iteration", self.min_steps_per_iteration)?;
        positive_int("run.rollout_steps", self.rollout_steps)?;
        if self.threads < 0 {
            bail!(
                "run.threads must be >= 0 (0 = one per core) (got {})",
                self.threads
            );
        }
        if self.cost_regime == CostRegime::Thesis && self.fixed_cost.is_some() {
            bail!("run.cost_regime = \"thesis\" and run.fixed_cost are both set; use one");
        }
        if let Some(fc) = &self.fixed_cost {
            for (name, &c) in &fc.sample_s_per_step {
                if !(c.is_finite() && c > 0.0) {
                    bail!(
                        "run.fixed_cost.sample_s_per_step.{name} must be finite and > 0 (got {c})"
                    );
                }
            }
            let u = fc.update_s_per_step;
            if !(u.is_finite() && u >= 0.0) {
                bail!("run.fixed_cost.update_s_per_step must be finite and >= 0 (got {u})");
            }
        }
        Ok(())
    }
}

fn positive_int(field: &str, v: i64) -> Result<()> {
    if v <= 0 {
        bail!("{field} must be >= 1 (got {v})");
    }
    Ok(())
}

/// A compare document: which method configs to run, with which seeds, and what to override in
/// each (so that one file sizes the whole comparison).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareConfig {
    pub compare: CompareSection,
    /// Merged over every method's config (after its `base` chain, before `--set`): any table of
    /// an `ExperimentConfig`, e.g. `[override.run.budget]`.
    #[serde(default, rename = "override")]
    pub overrides: toml::Table,
    /// How `ficl compare --launcher slurm` asks for resources (`[slurm]`).
    #[serde(default)]
    pub slurm: SlurmSection,
}

/// `[slurm]`: the resources of one array task (one run) of `ficl compare --launcher slurm`;
/// `ficl compare --slurm-*` flags override them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlurmSection {
    /// `--partition`; none: the cluster's default partition.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub partition: Option<String>,
    /// `--time` per task, Slurm's format (`HH:MM:SS`, `D-HH:MM:SS`). Default 02:00:00.
    pub time: String,
    /// `--cpus-per-task`. Default 2.
    pub cpus_per_task: u32,
    /// `--mem` per task (e.g. `8G`). Default 8G.
    pub mem: String,
    /// Extra lines for the script's header, each written as `#SBATCH <line>` (e.g.
    /// `"--gres=gpu:1"`, `"--account=myproject"`).
    pub extra: Vec<String>,
}

impl Default for SlurmSection {
    fn default() -> Self {
        SlurmSection {
            partition: None,
            time: "02:00:00".into(),
            cpus_per_task: 2,
            mem: "8G".into(),
            extra: Vec::new(),
        }
    }
}

/// `[compare]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSection {
    /// Name of the comparison: the output folder and the `<config-name>` of its run directories.
    pub name: String,
    /// Method configs, paths relative to the compare file. Their `run.method` labels must differ.
    pub methods: Vec<String>,
    /// Seeds every method runs with. Default `[1, 2, 3]`.
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// After training, evaluate each run's `best_return` checkpoint on every task of the full
    /// curriculum with this many episodes per task (the generalisation matrix); 0 skips it.
    /// Default 0.
    #[serde(default)]
    pub generalisation_episodes: i64,
    /// After training, evaluate each run's best_return and final policies on the target task
    /// with the camera and with it blanked, this many episodes each (vision reliance, SPEC
    /// §8.5, `vision.csv`); 0 skips it. Default 0.
    #[serde(default)]
    pub vision_episodes: i64,
    /// Cost regimes under which every cost-blind run (HF TSCL, HF non-CL on steps budgets) is
    /// also written re-costed (`ficl recost`), labelled `<method>-<regime>` (a `-measured`
    /// suffix replaced), instead of being run again. Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recost: Vec<CostRegime>,
}

fn default_seeds() -> Vec<u64> {
    vec![1, 2, 3]
}

impl CompareSection {
    pub fn validate(&self) -> Result<()> {
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            bail!(
                "compare.name must be non-empty and use only letters, digits, '-' and '_' (got {:?})",
                self.name
            );
        }
        if self.methods.is_empty() {
            bail!("compare.methods must list at least one method config");
        }
        if self.seeds.is_empty() {
            bail!("compare.seeds must list at least one seed");
        }
        if self.vision_episodes < 0 {
            bail!(
                "compare.vision_episodes must be >= 0 (got {})",
                self.vision_episodes
            );
        }
        if self.generalisation_episodes < 0 {
            bail!(
                "compare.generalisation_episodes must be >= 0 (got {})",
                self.generalisation_episodes
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(budget: Budget) -> RunConfig {
        RunConfig {
            method: "ficl".into(),
            seed: 1,
            budget,
            eval_every: 5,
            eval_every_train_s: None,
            eval_every_env_steps: None,
            eval_episodes: 10,
            heldout_episodes: 100,
            num_envs: 8,
            schedule: Schedule::Iteration,
            min_steps_per_iteration: 2048,
            rollout_steps: 128,
            threads: 0,
            cost_regime: CostRegime::Measured,
            fixed_cost: None,
            teacher_cost: TeacherCost::Sampling,
            progress: true,
            device: ComputeDevice::Cpu,
        }
    }

    #[test]
    fn budget_is_required_and_positive() {
        let err = run(Budget::default()).validate().unwrap_err().to_string();
        assert!(err.contains("run.budget needs at least one"), "{err}");
        let b = Budget {
            iterations: Some(-3),
            ..Budget::default()
        };
        let err = run(b).validate().unwrap_err().to_string();
        assert_eq!(err, "run.budget.iterations must be >= 1 (got -3)");
        let b = Budget {
            train_seconds: Some(-1.0),
            ..Budget::default()
        };
        let err = run(b).validate().unwrap_err().to_string();
        assert_eq!(
            err,
            "run.budget.train_seconds must be finite and > 0 (got -1)"
        );
        let b = Budget {
            env_steps: Some(10),
            ..Budget::default()
        };
        run(b).validate().unwrap();
    }

    #[test]
    fn budget_spent_by_hand() {
        let b = Budget {
            iterations: Some(10),
            env_steps: Some(1000),
            train_seconds: None,
        };
        let spent = |iterations, env_steps| Spent {
            iterations,
            env_steps,
            train_seconds: 99.0,
        };
        assert_eq!(b.fraction(&spent(2, 500)), 0.5);
        assert_eq!(b.fraction(&spent(4, 100)), 0.4);
        assert_eq!(b.exhausted(&spent(9, 999)), None);
        assert_eq!(b.exhausted(&spent(9, 1000)), Some("budget: env_steps"));
        assert_eq!(b.exhausted(&spent(10, 0)), Some("budget: iterations"));
        assert_eq!(b.fraction(&spent(20, 0)), 1.0);
        assert_eq!(b.progress(&spent(3, 7)), (10, 3, "it"));
        let t = Budget {
            train_seconds: Some(2.5),
            ..Budget::default()
        };
        assert_eq!(t.exhausted(&spent(0, 0)), Some("budget: train_seconds"));
        assert_eq!(t.progress(&spent(0, 0)), (3, 99, "train s"));
    }

    #[test]
    fn schedule_names_its_values() {
        let err = toml::from_str::<RunConfig>("method = \"x\"\nschedule = \"epsiode\"")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`iteration`") && err.contains("`episode`"),
            "{err}"
        );
    }

    #[test]
    fn method_label_is_checked() {
        let mut r = run(Budget {
            iterations: Some(1),
            ..Budget::default()
        });
        r.method = "a b".into();
        assert!(r
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("run.method"));
    }
}

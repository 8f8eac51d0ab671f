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
//!
//! The folder is everything between a file and a validated config: [`load`] (files, `base`
//! inheritance, `--set`, errors naming the field), [`sweep`] (methods × variants of `--set`s)
//! and [`provenance`] (`ficl config show`: each value with the layer it came from).
pub mod load;
pub mod provenance;
pub mod sweep;

use std::collections::BTreeMap;

use anyhow::{bail, Result};
use ficl_agent::{ComputeDevice, NetworkConfig, PpoConfig};
use ficl_core::curriculum::{Curriculum, CurriculumConfig};
use ficl_core::schedule::{
    DEFAULT_MIN_STEPS_PER_ITERATION, DEFAULT_NUM_ENVS, DEFAULT_ROLLOUT_STEPS,
};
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
    /// The text of a run directory's `config.toml`: every field, the schedule's own knob at its
    /// effective value (`RunConfig::resolve`).
    pub fn resolved_toml(&self) -> Result<String> {
        let mut resolved = self.clone();
        resolved.run.resolve();
        Ok(toml::to_string(&resolved)?)
    }

    /// Every table's range checks plus the cross-table ones: curriculum names known to the
    /// drone and the renderer, the teacher fitting the curriculum, the fixed cost table covering
    /// every fidelity. Errors name the field with its table path.
    pub fn validate(&self) -> Result<()> {
        self.run.validate()?;
        let curriculum = Curriculum::from_config(&self.curriculum)?;
        self.teacher.validate(curriculum.len())?;
        if self.teacher.cost.fixed.is_some() {
            bail!(
                "teacher.cost.fixed: in a training run the teacher is told the costs of the run's \
                 cost regime; set run.cost_regime = {{ sample_s_per_step = {{ LF1 = …, HF = … }} }} \
                 instead (teacher.cost.fixed is for `ficl teacher replay`)"
            );
        }
        self.drone.validate()?;
        if self.drone.planes() != ficl_core::env::ImagePlanes::RGB {
            bail!(
                "drone.observations must be [\"rgb\"] in a training run (got {:?}): the policy \
                 network reads RGB images only; depth and segmentation are for the environment's \
                 users (Python, `ficl render --observations`)",
                self.drone.observations
            );
        }
        self.render.validate()?;
        self.network.validate()?;
        self.ppo.validate()?;
        ficl_drone::scenario::check_level_names(
            &self.curriculum.difficulties,
            &self.curriculum.fidelities,
            &self.drone,
            &self.render,
        )?;
        for name in &self.curriculum.fidelities {
            if let Some(fc) = &self.run.cost_table() {
                if !fc.sample_s_per_step.contains_key(name) {
                    bail!(
                        "the {} cost table has no entry for fidelity {name:?} (run.cost_regime.sample_s_per_step)",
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
    /// Evaluate on the target task every this many outer iterations (docs/method.md §5 `E`), plus once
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
    /// Deterministic evaluation episodes on the target task (docs/method.md §5 `W`). Default 10.
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: i64,
    /// After training, evaluate the `best_return` and `last` checkpoints on this many held-out
    /// episodes of the target task, each in three conditions (camera on, blanked, worker
    /// removed; `heldout.csv`); 0 skips it. Default 100.
    #[serde(default = "default_heldout_episodes")]
    pub heldout_episodes: i64,
    /// The blind-trained control (docs/method.md §9.3): training and the periodic evaluations see every
    /// image blanked to the sky's colour, so the student can only learn from the vector
    /// observation; the held-out evaluation still plays all three conditions. Default false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub blind_training: bool,
    /// Start the student from this checkpoint file (a run's `checkpoints/*.ckpt`, path relative
    /// to the working directory) instead of fresh weights: its parameters, optimiser state and
    /// normaliser statistics, as saved. Everything else starts fresh: the teacher, the counters,
    /// the budget and the learning-rate schedule. This is a staged curriculum by hand (train on
    /// one task, then go on on another) or fine-tuning; the network and observations must match
    /// the checkpoint's. Only when the run starts; `--resume` continues from the run's own
    /// checkpoint. Default: none (fresh weights).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init_checkpoint: Option<String>,
    /// Parallel environments of the VecEnv (also used for evaluation). Default 8.
    #[serde(default = "default_num_envs")]
    pub num_envs: i64,
    /// How an outer iteration is made (docs/method.md §8.1): `iteration` (the thesis schedule: one task per
    /// iteration, whole episodes) or `episode` (every environment draws its own task at each
    /// reset; an iteration is `rollout_steps` steps of every environment). Default `iteration`.
    #[serde(default)]
    pub schedule: Schedule,
    /// Iteration schedule only: once this many environment steps are collected, no new
    /// episode starts, and the iteration ends when the last running one does (so it holds only
    /// whole episodes, at least one per environment). Default 2048. Setting it under the episode
    /// schedule is an error (it would do nothing); the resolved config writes it only under the
    /// iteration schedule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_steps_per_iteration: Option<i64>,
    /// Episode schedule only: steps every environment takes per outer iteration, so an
    /// iteration is `num_envs · rollout_steps` samples. Default 128. Setting it under the
    /// iteration schedule is an error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rollout_steps: Option<i64>,
    /// Worker threads for stepping/rendering environments; 0 = one per core. Default 0.
    #[serde(default)]
    pub threads: i64,
    /// What a sampled step and an update cost (docs/method.md §8.3), the one fixed-cost mechanism:
    /// `"measured"` (the wall clock, the default), `"thesis"` (the thesis' sampling costs per
    /// fidelity and this project's stated update cost, [`FixedCost::thesis`]), or a table
    /// `{ sample_s_per_step = { LF1 = …, HF = … }, update_s_per_step = … }` (another modelled
    /// clock: deterministic runs and tests). The teacher is told the same costs.
    #[serde(default)]
    pub cost_regime: CostRegime,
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

/// The values of `run.cost_regime`: a named regime or a modelled cost table.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum CostRegime {
    /// The wall clock of the machine that runs it.
    #[default]
    Measured,
    /// [`FixedCost::thesis`]: a simulator as slow as the thesis' (sampling dominates).
    Thesis,
    /// A modelled clock from the config's own table (reports call it `fixed`).
    Table(FixedCost),
}

impl CostRegime {
    /// The name reports print for a run of this regime: `measured`, `thesis`, or `fixed` (a
    /// custom table).
    pub fn name(&self) -> &'static str {
        match self {
            CostRegime::Measured => "measured",
            CostRegime::Thesis => "thesis",
            CostRegime::Table(_) => "fixed",
        }
    }

    /// The modelled cost table, if the costs are modelled.
    pub fn table(&self) -> Option<FixedCost> {
        match self {
            CostRegime::Measured => None,
            CostRegime::Thesis => Some(FixedCost::thesis()),
            CostRegime::Table(t) => Some(t.clone()),
        }
    }
}

const COST_REGIME_VALUES: &str = "\"measured\", \"thesis\", or a table \
     { sample_s_per_step = { LF1 = …, HF = … }, update_s_per_step = … }";

impl Serialize for CostRegime {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            CostRegime::Table(t) => t.serialize(s),
            named => s.serialize_str(named.name()),
        }
    }
}

impl<'de> Deserialize<'de> for CostRegime {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) => match s.as_str() {
                "measured" => Ok(CostRegime::Measured),
                "thesis" => Ok(CostRegime::Thesis),
                other => Err(D::Error::custom(format!(
                    "unknown cost regime {other:?}; expected {COST_REGIME_VALUES}"
                ))),
            },
            toml::Value::Table(t) => FixedCost::deserialize(toml::Value::Table(t))
                .map(CostRegime::Table)
                .map_err(|e| D::Error::custom(format!("cost table: {}", e.message()))),
            other => Err(D::Error::custom(format!(
                "expected {COST_REGIME_VALUES} (got {})",
                other.type_str()
            ))),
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

/// The values of `run.schedule`: defined with the defaults of its knobs in ficl-core, which the
/// teacher bench's model of the runner shares.
pub use ficl_core::schedule::Schedule;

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
    /// Also stop after the first periodic evaluation (`run.eval_episodes` fresh episodes of the
    /// target task, including the one before training) whose success rate is at least this, in
    /// (0, 1]: a stage of a curriculum by hand that ends when the student has learned it. Not a
    /// limit on its own: one of the others must be set. The evaluation is a selection, so the
    /// held-out evaluation after training, not this one, says how good the run is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_success: Option<f64>,
    /// With `eval_success`: the success rate compared with it is the mean over the last this
    /// many periodic evaluations (none before there are that many). Default 1: the last one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eval_success_window: Option<i64>,
}

/// How much of a run's budget is spent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spent {
    pub iterations: u64,
    pub env_steps: u64,
    pub train_seconds: f64,
}

impl Budget {
    /// A budget of `n` environment steps only.
    pub fn env_steps(n: i64) -> Budget {
        Budget {
            env_steps: Some(n),
            ..Budget::default()
        }
    }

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

    /// `"budget: eval_success"` when the mean success rate of the last
    /// [`Self::eval_success_window`] periodic evaluations (`eval_successes`, oldest first)
    /// reached [`Self::eval_success`], else `None`.
    pub fn success_reached(&self, eval_successes: &[f64]) -> Option<&'static str> {
        let goal = self.eval_success?;
        let window = self.eval_success_window.unwrap_or(1).max(1) as usize;
        let last = eval_successes.get(eval_successes.len().checked_sub(window)?..)?;
        let mean = last.iter().sum::<f64>() / window as f64;
        (mean >= goal).then_some("budget: eval_success")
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

/// A modelled cost table (`run.cost_regime = { … }`, or the `thesis` regime's): a modelled
/// clock instead of the wall clock. With it, every logged time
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
    /// HF 0.035 s, docs/method.md §7) and an update cost of 1.25 ms per trained sample (the thesis states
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
    /// The modelled cost table of the run, if its costs are modelled.
    pub fn cost_table(&self) -> Option<FixedCost> {
        self.cost_regime.table()
    }

    /// The regime's name as reports print it: `measured`, `thesis`, or `fixed` (a custom table).
    pub fn regime_name(&self) -> &'static str {
        self.cost_regime.name()
    }

    /// Iteration schedule: the steps after which no new episode starts (default 2048).
    pub fn min_steps_per_iteration(&self) -> u64 {
        self.min_steps_per_iteration
            .map_or(DEFAULT_MIN_STEPS_PER_ITERATION, |v| v.max(1) as u64)
    }

    /// Episode schedule: the steps of every environment per iteration (default 128).
    pub fn rollout_steps(&self) -> u64 {
        self.rollout_steps
            .map_or(DEFAULT_ROLLOUT_STEPS, |v| v.max(1) as u64)
    }

    /// Writes the effective value of the schedule's own knob (its default when unset), so a
    /// resolved `config.toml` says what the run did.
    pub fn resolve(&mut self) {
        match self.schedule {
            Schedule::Iteration => {
                self.min_steps_per_iteration = Some(self.min_steps_per_iteration() as i64)
            }
            Schedule::Episode => self.rollout_steps = Some(self.rollout_steps() as i64),
        }
    }

    /// Drops the knob the schedule does not use: resolved configs written before such knobs
    /// were refused hold both, and still load.
    pub fn drop_dead_knob(&mut self) {
        match self.schedule {
            Schedule::Iteration => self.rollout_steps = None,
            Schedule::Episode => self.min_steps_per_iteration = None,
        }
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
    DEFAULT_NUM_ENVS as i64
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
                .all(|c| c.is_ascii_alphanumeric() || "-_.=+".contains(c))
        {
            // '.', '=' and '+' for sweep variants' labels (`hf-noncl+gamma=0.995`).
            bail!(
                "run.method must be non-empty and use only letters, digits and - _ . = + (got {:?})",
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
        if let Some(v) = b.eval_success {
            if !(v > 0.0 && v <= 1.0) {
                bail!("run.budget.eval_success must be a success rate in (0, 1] (got {v})");
            }
        }
        if let Some(w) = b.eval_success_window {
            positive_int("run.budget.eval_success_window", w)?;
            if b.eval_success.is_none() {
                bail!("run.budget.eval_success_window needs run.budget.eval_success");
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
        let (set, used_by) = match self.schedule {
            Schedule::Iteration => (self.rollout_steps.is_some(), "episode"),
            Schedule::Episode => (self.min_steps_per_iteration.is_some(), "iteration"),
        };
        if let (true, Some(field)) = (set, Schedule::unused_knob(self.schedule.as_str())) {
            bail!(
                "run.{field} does nothing under run.schedule = \"{}\" (it is only used by the {used_by} schedule); remove it, or set run.schedule = \"{used_by}\"",
                self.schedule.as_str()
            );
        }
        if let Some(v) = self.min_steps_per_iteration {
            positive_int("run.min_steps_per_iteration", v)?;
        }
        if let Some(v) = self.rollout_steps {
            positive_int("run.rollout_steps", v)?;
        }
        if self
            .init_checkpoint
            .as_deref()
            .is_some_and(|p| p.trim().is_empty())
        {
            bail!("run.init_checkpoint must be a checkpoint file's path (got an empty string)");
        }
        if self.threads < 0 {
            bail!(
                "run.threads must be >= 0 (0 = one per core) (got {})",
                self.threads
            );
        }
        if let CostRegime::Table(fc) = &self.cost_regime {
            for (name, &c) in &fc.sample_s_per_step {
                if !(c.is_finite() && c > 0.0) {
                    bail!(
                        "run.cost_regime.sample_s_per_step.{name} must be finite and > 0 (got {c})"
                    );
                }
            }
            let u = fc.update_s_per_step;
            if !(u.is_finite() && u >= 0.0) {
                bail!("run.cost_regime.update_s_per_step must be finite and >= 0 (got {u})");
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
    /// What the report measures against (`[report]`), declared before the runs are made.
    #[serde(default)]
    pub report: ReportSection,
    /// Variants of every method (`[sweep]`, see `crate::config::sweep`).
    #[serde(default)]
    pub sweep: crate::config::sweep::SweepSection,
}

/// `[report]`: the thresholds and sections of a comparison's report (the run-directory crate's,
/// since `compare.json` records them).
pub use ficl_run_dir::layout::ReportSection;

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
    /// The checkpoint the generalisation matrix evaluates: `"best_return"` (default) or
    /// `"last"` (the final policy, not one selected by a periodic evaluation).
    #[serde(default = "default_generalisation_checkpoint")]
    pub generalisation_checkpoint: String,
    /// After training, evaluate each run's best_return and final policies on the target task
    /// with the camera and with it blanked, this many episodes each (vision reliance,
    /// docs/method.md §8.5, `vision.csv`); 0 skips it. Default 0.
    #[serde(default)]
    pub vision_episodes: i64,
    /// Cost regimes under which every cost-blind run (HF TSCL, HF non-CL on steps budgets) is
    /// also written re-costed (`ficl recost`), labelled `<method>-<regime>` (a `-measured`
    /// suffix replaced), instead of being run again. Default none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub recost: Vec<CostRegime>,
}

fn default_generalisation_checkpoint() -> String {
    "best_return".into()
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
        if !["best_return", "last"].contains(&self.generalisation_checkpoint.as_str()) {
            bail!(
                "compare.generalisation_checkpoint must be one of best_return, last (got {:?})",
                self.generalisation_checkpoint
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
            blind_training: false,
            init_checkpoint: None,
            num_envs: 8,
            schedule: Schedule::Iteration,
            min_steps_per_iteration: None,
            rollout_steps: None,
            threads: 0,
            cost_regime: CostRegime::Measured,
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
    fn an_empty_init_checkpoint_is_an_error_naming_the_field() {
        let steps = || Budget {
            env_steps: Some(10),
            ..Budget::default()
        };
        let mut r = run(steps());
        r.init_checkpoint = Some("  ".into());
        let err = r.validate().unwrap_err().to_string();
        assert!(err.starts_with("run.init_checkpoint must be"), "{err}");
        r.init_checkpoint = Some("runs/a/checkpoints/last.ckpt".into());
        r.validate().unwrap();
    }

    #[test]
    fn budget_spent_by_hand() {
        let b = Budget {
            iterations: Some(10),
            env_steps: Some(1000),
            train_seconds: None,
            eval_success: None,
            eval_success_window: None,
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
        let goal = Budget {
            eval_success: Some(0.9),
            ..t
        };
        assert_eq!(goal.success_reached(&[]), None, "no evaluation yet");
        assert_eq!(goal.success_reached(&[1.0, 0.875]), None);
        assert_eq!(
            goal.success_reached(&[0.90625]),
            Some("budget: eval_success")
        );
        assert_eq!(Budget::default().success_reached(&[1.0]), None);
        // A trailing window of 3: (0.8 + 1.0 + 0.9) / 3 = 0.9 reaches 0.9; two are too few.
        let trailing = Budget {
            eval_success_window: Some(3),
            ..goal.clone()
        };
        assert_eq!(trailing.success_reached(&[1.0, 1.0]), None);
        assert_eq!(trailing.success_reached(&[0.0, 0.8, 0.875, 0.9]), None);
        assert_eq!(
            trailing.success_reached(&[0.0, 0.8, 1.0, 0.9]),
            Some("budget: eval_success")
        );
    }

    #[test]
    fn eval_success_is_a_rate_and_not_a_budget_alone() {
        let err = run(Budget {
            eval_success: Some(0.9),
            ..Budget::default()
        })
        .validate()
        .unwrap_err()
        .to_string();
        assert!(err.contains("run.budget needs at least one"), "{err}");
        for bad in [0.0, -0.5, 1.5, f64::NAN] {
            let err = run(Budget {
                env_steps: Some(10),
                eval_success: Some(bad),
                ..Budget::default()
            })
            .validate()
            .unwrap_err()
            .to_string();
            assert!(
                err.starts_with("run.budget.eval_success must be a success rate in (0, 1]"),
                "{err}"
            );
        }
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

//! The curriculum teachers: which task the student trains on next.
//!
//! Every teacher sits behind the object-safe [`Teacher`] trait and is chosen by the `[teacher]`
//! config table ([`TeacherConfig`], built by [`build_teacher`]):
//!
//! | `kind` | learning-progress signal | source |
//! | --- | --- | --- |
//! | `window` | least-squares slope over the task's last `window` (iteration, return) pairs | docs/method.md §3, thesis eq. 2.15–2.17 / 3.1–3.2 |
//! | `online` | change of return since the task was last trained | Matiisen et al. "Online" |
//! | `naive` | keeps a task for `window` iterations, slope over that batch | Matiisen et al. "Naive" |
//! | `learning_progress` | fast EMA − slow EMA of the task's return (rates `lp_fast`, `lp_slow`) | Kanitscheider et al. 2021; Portelas et al. 2019 |
//! | `sampling` | draws one of each task's last `window` rewards, picks the largest (Thompson-like) | Matiisen et al. "Sampling" |
//! | `uniform` | none: every task equally likely | baseline |
//! | `fixed` | none: always `task` (default the target) | the non-CL baseline |
//! | `gated` | a chain of `stages` (task ids) taken in order; a stage ends when its trailing success reaches `gate_success` or after `stage_cap` decisions | multi-fidelity / low-to-high transfer RL |
//!
//! The first four are one generic [`QValueTeacher`] over a [`ProgressSignal`] (`q_value.rs`):
//! the meta-reward is `r = β·|progress|`, or `β·|progress| / s(a)` with `cost_aware = true`
//! (FICL, thesis eq. 3.2), where `s(a)` comes from the teacher's [`CostTracker`];
//! `signed = true` drops the absolute value (then forgetting is *not* attractive); then
//! `Q ← αr + (1−α)Q`. They sample with a Boltzmann (`policy = "boltzmann"`, temperature τ) or
//! ε-greedy policy, and share three options (docs/method.md §8.2), all off by default so that the
//! defaults are docs/method.md §3 exactly:
//!
//! | option | meaning |
//! | --- | --- |
//! | `floor = f` | mix the policy with uniform: `p ← (1 − f)·p + f/N`, no task below `f/N` |
//! | `temperature_scale = "running"` | Boltzmann over `Q / S`, `S` the largest \|Q\| so far: τ without units |
//! | `progress_z = z` | slope-based kinds (`window`, `naive`): progress `sign(c)·max(0, \|c\| − z·se(c))` |
//!
//! Teachers see task ids, iterations, returns and costs — never the environment — and do no IO.
//! The one exception in kind, not in principle, is `gated`: it also asks for the success rate of
//! periodic evaluations of one task ([`Teacher::gate_task`], [`Teacher::observe_gate`]), still
//! as numbers about a task id.
//! A teacher's state is a function of the outcomes it observed (and of its sampling RNG), so a
//! run resumes by replaying them. The tools to study them — synthetic students, the two schedules
//! on such a student, the teacher bench, and the golden files that pin these teachers — are the
//! `ficl-teacher-lab` crate.

mod baseline;
mod gated;
mod learning_progress;
mod naive;
mod online;
mod policy;
mod q_value;
mod reward;
mod sampling;
mod window;

pub use baseline::{FixedTeacher, UniformTeacher};
pub use gated::GatedTeacher;
pub use learning_progress::{LearningProgress, LearningProgressTeacher};
pub use naive::{NaiveBatch, NaiveTeacher};
pub use online::{OnlineTeacher, ReturnChange};
pub use policy::{sample_index, softmax, with_floor, Policy, TemperatureScale};
pub use q_value::{ProgressSignal, QOptions, QValueTeacher};
pub use reward::{least_squares_fit, least_squares_slope, MetaReward, Progress};
pub use sampling::SamplingTeacher;
pub use window::{WindowSlope, WindowTeacher};

use rand::RngCore;
use serde::{Deserialize, Serialize};

pub use crate::cost::{CostConfig, CostTracker};
pub use crate::curriculum::{ConfigError, Curriculum};
use crate::task::TaskId;

/// What the runner reports after one outer iteration on one task.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The task trained on.
    pub task: TaskId,
    /// Outer-iteration index (the x-axis of the learning-curve slope).
    pub iteration: u64,
    /// Mean episodic return over the iteration's complete episodes.
    pub mean_return: f64,
    /// Measured sampling cost in this iteration: seconds per environment step.
    pub cost: f64,
}

/// A periodic evaluation of the task a teacher asked for ([`Teacher::gate_task`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GateObservation {
    /// The task evaluated.
    pub task: TaskId,
    /// Fraction of the evaluation's episodes that reached the goal.
    pub success: f64,
    /// Decisions (environment steps) trained so far in the run.
    pub decisions: u64,
}

/// Why an [`Outcome`] is not fit to feed a teacher.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OutcomeError {
    #[error("task {task} is out of range (the curriculum has {n_tasks} tasks, ids 0..={})", n_tasks.saturating_sub(1))]
    TaskOutOfRange { task: usize, n_tasks: usize },
    #[error("mean_return must be finite (got {0})")]
    Return(f64),
    #[error("cost must be finite and > 0 seconds per step (got {0})")]
    Cost(f64),
}

impl Outcome {
    /// Checks the task id against a curriculum of `n_tasks` and the numbers for finiteness.
    /// Teachers skip invalid outcomes silently, so callers should check here first.
    pub fn validate(&self, n_tasks: usize) -> Result<(), OutcomeError> {
        if self.task.0 >= n_tasks {
            return Err(OutcomeError::TaskOutOfRange {
                task: self.task.0,
                n_tasks,
            });
        }
        if !self.mean_return.is_finite() {
            return Err(OutcomeError::Return(self.mean_return));
        }
        if !(self.cost.is_finite() && self.cost > 0.0) {
            return Err(OutcomeError::Cost(self.cost));
        }
        Ok(())
    }
}

/// A curriculum teacher. Object-safe: the runner holds a `Box<dyn Teacher + Send>`.
pub trait Teacher {
    /// Short name of the kind, as in the config (`window`, `online`, …).
    fn name(&self) -> &'static str;
    /// Number of tasks it chooses among.
    fn n_tasks(&self) -> usize;
    /// Picks the task of the next iteration, drawn from [`Teacher::probabilities`].
    fn sample(&mut self, rng: &mut dyn RngCore) -> TaskId;
    /// Folds in an iteration's result (its cost goes to the cost tracker first). Outcomes that
    /// fail [`Outcome::validate`] are ignored.
    fn observe(&mut self, outcome: &Outcome);
    /// The distribution the next [`Teacher::sample`] draws from, over all task ids.
    fn probabilities(&self) -> Vec<f64>;
    /// The teacher's value per task (Q for the Q-value teachers; see each teacher's docs).
    fn q_values(&self) -> Vec<f64>;
    /// The current sampling cost per task (seconds per step), see [`CostTracker::cost`].
    fn costs(&self) -> Vec<f64>;
    /// The task whose periodic success this teacher decides by, if any (`gated`: its current
    /// stage); the caller evaluates it at every periodic evaluation and reports the result to
    /// [`Teacher::observe_gate`].
    fn gate_task(&self) -> Option<TaskId> {
        None
    }
    /// Folds in an evaluation of [`Teacher::gate_task`]; the other teachers ignore it.
    fn observe_gate(&mut self, _observation: &GateObservation) {}
}

/// The values of `teacher.kind`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TeacherKind {
    /// TSCL Window with the moving average (docs/method.md §3); FICL with `cost_aware = true`.
    #[default]
    Window,
    Online,
    Naive,
    /// Absolute learning progress: |fast EMA − slow EMA| of the return.
    LearningProgress,
    Sampling,
    Uniform,
    Fixed,
    /// A chain of tasks, each until its periodic success reaches a level (or a cap).
    Gated,
}

impl TeacherKind {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Window => "window",
            Self::Online => "online",
            Self::Naive => "naive",
            Self::LearningProgress => "learning_progress",
            Self::Sampling => "sampling",
            Self::Uniform => "uniform",
            Self::Fixed => "fixed",
            Self::Gated => "gated",
        }
    }

    /// The generic Q-value teacher's kinds (they take `alpha`, `policy` and the options).
    pub fn is_q_value(self) -> bool {
        matches!(
            self,
            Self::Window | Self::Online | Self::Naive | Self::LearningProgress
        )
    }

    /// The kinds whose progress is a least-squares slope (they take `progress_z`).
    pub fn is_slope_based(self) -> bool {
        matches!(self, Self::Window | Self::Naive)
    }
}

/// The values of `teacher.policy` (Q-value teachers: window, online, naive, learning_progress).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyKind {
    /// `P(a) ∝ exp(Q(a)/τ)` (eq. 2.17), τ = `temperature`.
    #[default]
    Boltzmann,
    /// With probability ε a uniform task, else the best Q (ties split evenly).
    EpsilonGreedy,
}

/// The `[teacher]` table. Every field has a default (a plain TSCL-window FICL teacher).
///
/// ```toml
/// [teacher]
/// kind = "window"        # window | online | naive | learning_progress | sampling | uniform | fixed | gated
/// cost_aware = true      # FICL; false = plain TSCL
/// alpha = 0.1
/// beta = 1.0
/// window = 10
/// temperature = 0.01
/// policy = "boltzmann"   # or "epsilon_greedy" with epsilon = 0.1
/// cost = { fixed = [1, 1, 1, 2, 2, 2, 5, 5, 5] }   # default: measured, smoothing 0.1
/// # docs/method.md §8.2 options, off by default (docs/method.md §3 exactly):
/// floor = 0.0                      # exploration floor: no task below floor/N
/// temperature_scale = "absolute"   # or "running": τ relative to the largest |Q| so far
/// progress_z = 0.0                 # window, naive: slope shrunk by z standard errors
/// lp_fast = 0.4                    # learning_progress: fast and slow EMA rates
/// lp_slow = 0.1
/// # gated only: task ids in order, the success level, trailing evaluations, decisions cap
/// # stages = [0, 6, 1, 7, 2, 8]
/// # gate_success = 0.8
/// # gate_window = 3
/// # stage_cap = 150000
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeacherConfig {
    /// Which teacher (default `window`).
    pub kind: TeacherKind,
    /// Divide the meta-reward by the task's sampling cost (FICL, eq. 3.2; default true).
    pub cost_aware: bool,
    /// Q-value learning rate α in (0, 1] (eq. 2.15; default 0.1).
    pub alpha: f64,
    /// Meta-reward scale β > 0 (eq. 2.16; default 1.0).
    pub beta: f64,
    /// Buffer length k ≥ 2: the window of the slope (window), the batch length (naive), the
    /// reward buffer (sampling). Default 10.
    pub window: usize,
    /// Boltzmann temperature τ > 0 (eq. 2.17; default 0.01).
    pub temperature: f64,
    /// Sampling policy of the Q-value teachers (default boltzmann).
    pub policy: PolicyKind,
    /// ε in [0, 1] of the ε-greedy policy (default 0.1).
    pub epsilon: f64,
    /// Use the signed progress instead of its absolute value (default false: forgetting, a
    /// negative slope, is attractive too).
    pub signed: bool,
    /// Task id of the `fixed` teacher (default: the curriculum's target). Only for `fixed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub task: Option<usize>,
    /// Sampling costs: measured moving average (default) or a fixed table.
    pub cost: CostConfig,
    /// Exploration floor f in [0, 1] of the Q-value teachers: the policy's distribution is mixed
    /// with uniform, `p ← (1 − f)·p + f/N`, so no task is below f/N (docs/method.md §8.2; default 0, off).
    pub floor: f64,
    /// What τ is measured in (Boltzmann policy of the Q-value teachers): `absolute`, Q's own
    /// units (docs/method.md §3, default), or `running`, relative to the largest |Q| held so far.
    pub temperature_scale: TemperatureScale,
    /// z ≥ 0 of the noise-aware progress of the slope-based kinds (window, naive): the slope c
    /// becomes `sign(c)·max(0, |c| − z·se(c))`, se the slope's standard error (docs/method.md §8.2;
    /// default 0, off; needs window ≥ 3).
    pub progress_z: f64,
    /// Rate of the fast return average of `learning_progress`, in (0, 1] (default 0.4: about
    /// the last 2–3 outcomes).
    pub lp_fast: f64,
    /// Rate of the slow return average of `learning_progress`, in (0, 1) and < `lp_fast`
    /// (default 0.1: about the last 10 outcomes). Both defaults won on the teacher bench
    /// (`docs/teacher-bench.md`) among 0.1–0.5 and 0.02–0.1.
    pub lp_slow: f64,
    /// `gated`: the chain's task ids, in order (the last one never ends).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<usize>,
    /// `gated`: the trailing mean success in (0, 1] that ends a stage (default 0.8).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gate_success: Option<f64>,
    /// `gated`: how many of the stage's last periodic evaluations the mean is over (default 3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gate_window: Option<usize>,
    /// `gated`: decisions after which a stage ends whatever its success (default: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stage_cap: Option<u64>,
}

/// Default `teacher.gate_success`.
pub const DEFAULT_GATE_SUCCESS: f64 = 0.8;
/// Default `teacher.gate_window`.
pub const DEFAULT_GATE_WINDOW: usize = 3;

/// Default `teacher.lp_fast`.
pub const DEFAULT_LP_FAST: f64 = 0.4;
/// Default `teacher.lp_slow`.
pub const DEFAULT_LP_SLOW: f64 = 0.1;

impl Default for TeacherConfig {
    fn default() -> Self {
        Self {
            kind: TeacherKind::Window,
            cost_aware: true,
            alpha: 0.1,
            beta: 1.0,
            window: 10,
            temperature: 0.01,
            policy: PolicyKind::Boltzmann,
            epsilon: 0.1,
            signed: false,
            task: None,
            cost: CostConfig::default(),
            floor: 0.0,
            temperature_scale: TemperatureScale::Absolute,
            progress_z: 0.0,
            lp_fast: DEFAULT_LP_FAST,
            lp_slow: DEFAULT_LP_SLOW,
            stages: Vec::new(),
            gate_success: None,
            gate_window: None,
            stage_cap: None,
        }
    }
}

impl TeacherConfig {
    /// Checks every range for a curriculum of `n_tasks` tasks.
    pub fn validate(&self, n_tasks: usize) -> Result<(), ConfigError> {
        let bad = |field: &str, problem: String| Err(ConfigError::new(field, problem));
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad(
                "teacher.alpha",
                format!("must be in (0, 1] (got {})", self.alpha),
            );
        }
        if !(self.beta.is_finite() && self.beta > 0.0) {
            return bad(
                "teacher.beta",
                format!("must be finite and > 0 (got {})", self.beta),
            );
        }
        if self.window < 2 {
            return bad(
                "teacher.window",
                format!("must be >= 2 (got {})", self.window),
            );
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return bad(
                "teacher.temperature",
                format!("must be finite and > 0 (got {})", self.temperature),
            );
        }
        if !(0.0..=1.0).contains(&self.epsilon) {
            return bad(
                "teacher.epsilon",
                format!("must be in [0, 1] (got {})", self.epsilon),
            );
        }
        self.validate_options()?;
        self.validate_gate(n_tasks)?;
        if let Some(t) = self.task {
            if self.kind != TeacherKind::Fixed {
                return bad(
                    "teacher.task",
                    format!(
                        "is only used by kind = \"fixed\" (kind is \"{}\")",
                        self.kind.as_str()
                    ),
                );
            }
            if t >= n_tasks {
                return bad(
                    "teacher.task",
                    format!(
                        "must be a task id in 0..={} (got {t})",
                        n_tasks.saturating_sub(1)
                    ),
                );
            }
        }
        self.cost.validate("teacher.cost", n_tasks)
    }

    /// The docs/method.md §8.2 options and the learning-progress rates: ranges, and only where they act.
    fn validate_options(&self) -> Result<(), ConfigError> {
        let bad = |field: &str, problem: String| Err(ConfigError::new(field, problem));
        let kind = self.kind.as_str();
        if !(0.0..=1.0).contains(&self.floor) {
            return bad(
                "teacher.floor",
                format!("must be in [0, 1] (got {})", self.floor),
            );
        }
        if !(self.progress_z.is_finite() && self.progress_z >= 0.0) {
            return bad(
                "teacher.progress_z",
                format!("must be finite and >= 0 (got {})", self.progress_z),
            );
        }
        if !(self.lp_fast > 0.0 && self.lp_fast <= 1.0) {
            return bad(
                "teacher.lp_fast",
                format!("must be in (0, 1] (got {})", self.lp_fast),
            );
        }
        if !(self.lp_slow > 0.0 && self.lp_slow < self.lp_fast) {
            return bad(
                "teacher.lp_slow",
                format!(
                    "must be in (0, teacher.lp_fast = {}) (got {})",
                    self.lp_fast, self.lp_slow
                ),
            );
        }
        let q_kinds = "the Q-value kinds window, online, naive, learning_progress";
        if self.floor > 0.0 && !self.kind.is_q_value() {
            return bad(
                "teacher.floor",
                format!("is only used by {q_kinds} (kind is \"{kind}\")"),
            );
        }
        if self.temperature_scale != TemperatureScale::Absolute {
            if !self.kind.is_q_value() {
                return bad(
                    "teacher.temperature_scale",
                    format!("is only used by {q_kinds} (kind is \"{kind}\")"),
                );
            }
            if self.policy != PolicyKind::Boltzmann {
                return bad(
                    "teacher.temperature_scale",
                    "is only used by policy = \"boltzmann\" (policy is \"epsilon_greedy\")".into(),
                );
            }
        }
        if self.progress_z > 0.0 {
            if !self.kind.is_slope_based() {
                return bad(
                    "teacher.progress_z",
                    format!(
                        "is only used by the slope-based kinds window and naive (kind is \"{kind}\")"
                    ),
                );
            }
            if self.window < 3 {
                return bad(
                    "teacher.progress_z",
                    format!(
                        "needs teacher.window >= 3: a slope's standard error needs 3 points (window is {})",
                        self.window
                    ),
                );
            }
        }
        let lp_default = self.lp_fast == DEFAULT_LP_FAST && self.lp_slow == DEFAULT_LP_SLOW;
        if !lp_default && self.kind != TeacherKind::LearningProgress {
            return bad(
                "teacher.lp_fast",
                format!(
                    "and teacher.lp_slow are only used by kind = \"learning_progress\" (kind is \"{kind}\")"
                ),
            );
        }
        Ok(())
    }

    /// The `gated` fields: required, in range, and only with `kind = "gated"`.
    fn validate_gate(&self, n_tasks: usize) -> Result<(), ConfigError> {
        let bad = |field: &str, problem: String| Err(ConfigError::new(field, problem));
        let set = [
            ("teacher.stages", !self.stages.is_empty()),
            ("teacher.gate_success", self.gate_success.is_some()),
            ("teacher.gate_window", self.gate_window.is_some()),
            ("teacher.stage_cap", self.stage_cap.is_some()),
        ];
        if self.kind != TeacherKind::Gated {
            if let Some((field, _)) = set.iter().find(|(_, on)| *on) {
                return bad(
                    field,
                    format!(
                        "is only used by kind = \"gated\" (kind is \"{}\")",
                        self.kind.as_str()
                    ),
                );
            }
            return Ok(());
        }
        if self.stages.is_empty() {
            return bad(
                "teacher.stages",
                "must list the chain's task ids in order (kind = \"gated\")".into(),
            );
        }
        if let Some(&t) = self.stages.iter().find(|&&t| t >= n_tasks) {
            return bad(
                "teacher.stages",
                format!(
                    "must hold task ids in 0..={} (got {t})",
                    n_tasks.saturating_sub(1)
                ),
            );
        }
        if let Some(v) = self.gate_success {
            if !(v > 0.0 && v <= 1.0) {
                return bad(
                    "teacher.gate_success",
                    format!("must be a success rate in (0, 1] (got {v})"),
                );
            }
        }
        if self.gate_window == Some(0) {
            return bad("teacher.gate_window", "must be >= 1 (got 0)".into());
        }
        if self.stage_cap == Some(0) {
            return bad("teacher.stage_cap", "must be >= 1 decision (got 0)".into());
        }
        Ok(())
    }

    fn options(&self) -> QOptions {
        QOptions {
            floor: self.floor,
            temperature_scale: self.temperature_scale,
            progress_z: self.progress_z,
        }
    }

    fn policy(&self) -> Policy {
        match self.policy {
            PolicyKind::Boltzmann => Policy::Boltzmann {
                temperature: self.temperature,
            },
            PolicyKind::EpsilonGreedy => Policy::EpsilonGreedy {
                epsilon: self.epsilon,
            },
        }
    }

    fn meta_reward(&self) -> MetaReward {
        MetaReward {
            beta: self.beta,
            cost_aware: self.cost_aware,
            signed: self.signed,
        }
    }
}

/// Validates `config` against `curriculum` and builds the teacher it names.
pub fn build_teacher(
    config: &TeacherConfig,
    curriculum: &Curriculum,
) -> Result<Box<dyn Teacher + Send>, ConfigError> {
    let n = curriculum.len();
    config.validate(n)?;
    let costs = CostTracker::from_config(&config.cost, "teacher.cost", n)?;
    let (policy, meta, options) = (config.policy(), config.meta_reward(), config.options());
    let (alpha, window) = (config.alpha, config.window);
    Ok(match config.kind {
        TeacherKind::Window => Box::new(
            WindowTeacher::new(n, window, alpha, meta, policy, costs).with_options(options),
        ),
        TeacherKind::Online => {
            Box::new(OnlineTeacher::new(n, alpha, meta, policy, costs).with_options(options))
        }
        TeacherKind::Naive => {
            Box::new(NaiveTeacher::new(n, window, alpha, meta, policy, costs).with_options(options))
        }
        TeacherKind::LearningProgress => {
            let signal = LearningProgress::new(n, config.lp_fast, config.lp_slow);
            Box::new(
                LearningProgressTeacher::from_signal(signal, n, alpha, meta, policy, costs)
                    .with_options(options),
            )
        }
        TeacherKind::Sampling => Box::new(SamplingTeacher::new(n, window, meta, costs)),
        TeacherKind::Uniform => Box::new(UniformTeacher::new(n, costs)),
        TeacherKind::Fixed => Box::new(FixedTeacher::new(
            n,
            config.task.map(TaskId).unwrap_or(curriculum.target()),
            costs,
        )),
        TeacherKind::Gated => Box::new(GatedTeacher::new(
            n,
            config.stages.iter().copied().map(TaskId).collect(),
            config.gate_success.unwrap_or(DEFAULT_GATE_SUCCESS),
            config.gate_window.unwrap_or(DEFAULT_GATE_WINDOW),
            config.stage_cap.unwrap_or(u64::MAX),
            costs,
        )),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curriculum::CurriculumConfig;
    use rand::SeedableRng;

    fn ficl() -> Curriculum {
        Curriculum::from_config(&CurriculumConfig::ficl()).unwrap()
    }

    fn parse(s: &str) -> Result<TeacherConfig, toml::de::Error> {
        toml::from_str(s)
    }

    #[test]
    fn every_kind_builds_and_starts_uniform_or_fixed() {
        for kind in ["window", "online", "naive", "sampling", "uniform"] {
            let cfg = parse(&format!("kind = \"{kind}\"")).unwrap();
            let t = build_teacher(&cfg, &ficl()).unwrap();
            assert_eq!(t.name(), kind);
            assert_eq!(t.probabilities(), vec![1.0 / 9.0; 9], "{kind}");
            assert_eq!(t.q_values(), vec![0.0; 9], "{kind}");
        }
        let mut t = build_teacher(&parse("kind = \"fixed\"").unwrap(), &ficl()).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        assert_eq!(
            t.sample(&mut rng),
            TaskId(8),
            "fixed defaults to the target"
        );
        let t = build_teacher(&parse("kind = \"fixed\"\ntask = 3").unwrap(), &ficl()).unwrap();
        assert_eq!(t.probabilities()[3], 1.0);
    }

    #[test]
    fn bad_configs_name_field_and_range() {
        let cases = [
            (
                "alpha = 1.5",
                "config field teacher.alpha must be in (0, 1] (got 1.5)",
            ),
            (
                "alpha = 0.0",
                "config field teacher.alpha must be in (0, 1] (got 0)",
            ),
            (
                "beta = -1.0",
                "config field teacher.beta must be finite and > 0 (got -1)",
            ),
            (
                "window = 1",
                "config field teacher.window must be >= 2 (got 1)",
            ),
            (
                "temperature = 0.0",
                "config field teacher.temperature must be finite and > 0 (got 0)",
            ),
            (
                "epsilon = 2.0",
                "config field teacher.epsilon must be in [0, 1] (got 2)",
            ),
            (
                "kind = \"fixed\"\ntask = 9",
                "config field teacher.task must be a task id in 0..=8 (got 9)",
            ),
            (
                "task = 2",
                "config field teacher.task is only used by kind = \"fixed\" (kind is \"window\")",
            ),
            (
                "cost = { fixed = [1.0, 2.0] }",
                "config field teacher.cost.fixed must have 9 entries, one per task id (got 2)",
            ),
        ];
        for (toml, want) in cases {
            let cfg = parse(toml).unwrap();
            let err = build_teacher(&cfg, &ficl()).err().expect(toml);
            assert_eq!(err.to_string(), want);
        }
        let e = parse("kind = \"bandit\"").unwrap_err().to_string();
        assert!(
            e.contains("window") && e.contains("sampling") && e.contains("fixed"),
            "allowed values listed: {e}"
        );
        let e = parse("temprature = 1.0").unwrap_err().to_string();
        assert!(e.contains("unknown field `temprature`"), "{e}");
    }

    #[test]
    fn new_options_name_field_and_range() {
        let cases = [
            (
                "floor = 1.5",
                "config field teacher.floor must be in [0, 1] (got 1.5)",
            ),
            (
                "kind = \"sampling\"\nfloor = 0.1",
                "config field teacher.floor is only used by the Q-value kinds window, online, naive, learning_progress (kind is \"sampling\")",
            ),
            (
                "temperature_scale = \"running\"\npolicy = \"epsilon_greedy\"",
                "config field teacher.temperature_scale is only used by policy = \"boltzmann\" (policy is \"epsilon_greedy\")",
            ),
            (
                "kind = \"uniform\"\ntemperature_scale = \"running\"",
                "config field teacher.temperature_scale is only used by the Q-value kinds window, online, naive, learning_progress (kind is \"uniform\")",
            ),
            (
                "progress_z = -1.0",
                "config field teacher.progress_z must be finite and >= 0 (got -1)",
            ),
            (
                "kind = \"online\"\nprogress_z = 1.0",
                "config field teacher.progress_z is only used by the slope-based kinds window and naive (kind is \"online\")",
            ),
            (
                "window = 2\nprogress_z = 1.0",
                "config field teacher.progress_z needs teacher.window >= 3: a slope's standard error needs 3 points (window is 2)",
            ),
            (
                "kind = \"learning_progress\"\nlp_fast = 1.5",
                "config field teacher.lp_fast must be in (0, 1] (got 1.5)",
            ),
            (
                "kind = \"learning_progress\"\nlp_fast = 0.1\nlp_slow = 0.1",
                "config field teacher.lp_slow must be in (0, teacher.lp_fast = 0.1) (got 0.1)",
            ),
            (
                "lp_slow = 0.05",
                "config field teacher.lp_fast and teacher.lp_slow are only used by kind = \"learning_progress\" (kind is \"window\")",
            ),
        ];
        for (toml, want) in cases {
            let cfg = parse(toml).unwrap();
            let err = build_teacher(&cfg, &ficl()).err().expect(toml);
            assert_eq!(err.to_string(), want);
        }
        let e = parse("temperature_scale = \"relative\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("absolute") && e.contains("running"), "{e}");
        // Every option where it acts builds.
        for toml in [
            "floor = 0.2\ntemperature_scale = \"running\"\nprogress_z = 1.0",
            "kind = \"naive\"\nprogress_z = 2.0\nfloor = 1.0",
            "kind = \"learning_progress\"\nlp_fast = 1.0\nlp_slow = 0.5\nfloor = 0.1",
            "kind = \"online\"\npolicy = \"epsilon_greedy\"\nfloor = 0.5",
        ] {
            let t = build_teacher(&parse(toml).unwrap(), &ficl()).expect(toml);
            for p in t.probabilities() {
                assert!((p - 1.0 / 9.0).abs() < 1e-15, "{toml}");
            }
        }
    }

    #[test]
    fn learning_progress_kind_builds() {
        let cfg = parse("kind = \"learning_progress\"\ncost_aware = false\nalpha = 1.0").unwrap();
        let mut t = build_teacher(&cfg, &ficl()).unwrap();
        assert_eq!(t.name(), "learning_progress");
        let o = |iteration, mean_return| Outcome {
            task: TaskId(4),
            iteration,
            mean_return,
            cost: 0.01,
        };
        t.observe(&o(0, 1.0));
        t.observe(&o(1, 2.0));
        // Default rates 0.4 and 0.1: f = 1.4, s = 1.1, Q = |f − s| (α = 1, β = 1).
        assert!((t.q_values()[4] - 0.3).abs() < 1e-15, "{:?}", t.q_values());
    }

    #[test]
    fn outcome_validation() {
        let ok = Outcome {
            task: TaskId(8),
            iteration: 0,
            mean_return: 0.0,
            cost: 0.01,
        };
        assert!(ok.validate(9).is_ok());
        let e = Outcome {
            task: TaskId(9),
            ..ok
        }
        .validate(9)
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "task 9 is out of range (the curriculum has 9 tasks, ids 0..=8)"
        );
        assert!(Outcome { cost: 0.0, ..ok }.validate(9).is_err());
        assert!(Outcome {
            mean_return: f64::NAN,
            ..ok
        }
        .validate(9)
        .is_err());
    }

    #[test]
    fn config_round_trips_through_toml() {
        let cfg = parse(
            "kind = \"naive\"\npolicy = \"epsilon_greedy\"\ncost = { fixed = [1,1,1,2,2,2,5,5,5] }",
        )
        .unwrap();
        let back: TeacherConfig = toml::from_str(&toml::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(back, cfg);
    }
}

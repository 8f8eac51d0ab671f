//! `ficl teacher bench`: every teacher named in a config, each over many seeds of one synthetic
//! student, scored on collapse and on the cost to learn the target task.
//!
//! A bench config holds a *world* curriculum (every difficulty × fidelity), one synthetic student
//! on it (`[student]`, `[episodes]`), the vectorised environment's shape (`[schedule]`), a list
//! of `[[entry]]`s — a name, a `[entry.teacher]` table (a `TeacherConfig`), optionally the subset
//! of the world's `fidelities` it chooses among (HF TSCL: `["HF"]`) and the `schedule` it runs
//! on — and the cost model: either a top-level cost `budget` per run with `student.costs` and
//! `episodes.update_cost`, or a list of `[[regime]]`s (docs/method.md §8.3), each with its name, `costs`
//! per fidelity, `update_cost` and `budget`, every entry then running under every regime. Every
//! entry runs on the same seeds `seed, seed + 1, …` (see `schedule.rs` for what a seed fixes).
//! Per run (definitions, also in `docs/teacher-bench.md`):
//!
//! - **collapse**: in the last quarter of the run's iterations (`⌈n/4⌉`, at least one), one task
//!   holds ≥ `metrics.collapse_share` of the teacher's decisions (samples) while that task's
//!   noise-free return changes by less than `metrics.flat_change` over that quarter (from the end
//!   of the iteration before it to the end of the run; returns are in [0, 1]).
//! - **cost to target**: the run's cumulative cost at the end of the first iteration after which
//!   the target's noise-free return is ≥ `metrics.target_fraction` of its asymptote (1); runs
//!   that never get there count as the `budget`.
//!
//! Per entry: the collapse rate over seeds, the median and interquartile range (q75 − q25,
//! linear interpolation between order statistics) of the cost to target, the share of seeds that
//! reached the target, the mean final target return, and the mean number of iterations and of
//! teacher observations. Runs are spread over rayon's threads and collected in order, so the
//! numbers do not depend on the thread count. This module does no IO: it returns rows, CSV text
//! and a table.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::schedule::{self, EpisodeConfig, RunSpec, Schedule, ScheduleConfig, Trace};
use crate::synthetic::{StudentConfig, SyntheticStudent};
use ficl_core::curriculum::{ConfigError, Curriculum, CurriculumConfig, TargetConfig};
use ficl_core::task::TaskId;
use ficl_core::teacher::{build_teacher, TeacherConfig};

/// The `[metrics]` table: the thresholds of the definitions above.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Share of the last quarter's decisions that one task must hold to collapse, in (0, 1]
    /// (default 0.8).
    pub collapse_share: f64,
    /// A task's return is flat when it changes by less than this over the last quarter, in
    /// (0, 1] (default 0.02, returns in [0, 1]).
    pub flat_change: f64,
    /// The target is learnt at this fraction of its asymptote, in (0, 1) (default 0.9).
    pub target_fraction: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self {
            collapse_share: 0.8,
            flat_change: 0.02,
            target_fraction: 0.9,
        }
    }
}

/// One `[[regime]]`: what a step costs (docs/method.md §8.3) and the budget that goes with it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegimeConfig {
    /// Row label (no commas, quotes or line breaks).
    pub name: String,
    /// Rollout cost per step per fidelity (replaces `student.costs`).
    pub costs: Vec<f64>,
    /// Update cost per step trained (replaces `episodes.update_cost`; default 0).
    #[serde(default)]
    pub update_cost: f64,
    /// Cost per run, finite and > 0.
    pub budget: f64,
}

/// One `[[entry]]`: a teacher and where it runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchEntry {
    /// Row name in the output (unique; no commas, quotes or line breaks).
    pub name: String,
    /// The world fidelities this teacher chooses among (default: all). Must hold the target's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fidelities: Option<Vec<String>>,
    /// The schedule it runs on (default: `schedule.kind`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Schedule>,
    /// What cost per step the teacher is told: `sampling` (default, the thesis' s(a)) or
    /// `sampling_and_update` (plus the regime's update cost per sample), as `run.teacher_cost`.
    #[serde(default)]
    pub teacher_cost: BenchTeacherCost,
    pub teacher: TeacherConfig,
}

/// The values of an entry's `teacher_cost`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchTeacherCost {
    #[default]
    Sampling,
    SamplingAndUpdate,
}

/// A `ficl teacher bench` config file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchConfig {
    /// First seed (default 0); seed index `s` runs on `seed + s`.
    #[serde(default)]
    pub seed: u64,
    /// Seeds per entry when the command line gives none (default 100).
    #[serde(default = "default_seeds")]
    pub seeds: u64,
    /// Cost per run (Σ steps · (cost per step + update cost)), finite and > 0; only without
    /// `[[regime]]`s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<f64>,
    /// Iterations per run at most, ≥ 1 (default 100 000; a guard, the budget ends runs).
    #[serde(default = "default_max_iterations")]
    pub max_iterations: u64,
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// The world: every task the student has.
    pub curriculum: CurriculumConfig,
    #[serde(default)]
    pub schedule: ScheduleConfig,
    pub student: StudentConfig,
    pub episodes: EpisodeConfig,
    #[serde(rename = "entry")]
    pub entries: Vec<BenchEntry>,
    /// Cost regimes (default: one, from `budget`, `student.costs`, `episodes.update_cost`).
    #[serde(default, rename = "regime", skip_serializing_if = "Vec::is_empty")]
    pub regimes: Vec<RegimeConfig>,
}

fn default_seeds() -> u64 {
    100
}

fn default_max_iterations() -> u64 {
    100_000
}

/// One output row: an entry's scores over its seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchRow {
    pub teacher: String,
    /// The regime's name ("" without `[[regime]]`s).
    pub regime: String,
    pub budget: f64,
    pub schedule: Schedule,
    pub tasks: usize,
    pub seeds: u64,
    pub collapse_rate: f64,
    pub cost_to_target_median: f64,
    pub cost_to_target_iqr: f64,
    pub reached_rate: f64,
    pub final_target_return_mean: f64,
    pub iterations_mean: f64,
    pub observations_mean: f64,
}

/// One run's scores.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunScore {
    pub collapsed: bool,
    pub cost_to_target: f64,
    pub reached: bool,
    pub final_target_return: f64,
    pub iterations: usize,
    pub observations: u64,
}

/// An entry resolved against the world: its curriculum and its tasks' world ids.
struct Resolved<'a> {
    entry: &'a BenchEntry,
    curriculum: Curriculum,
    tasks: Vec<TaskId>,
    kind: Schedule,
}

/// A regime resolved: its student (with the regime's costs) and episodes (its update cost).
struct Regime {
    name: String,
    budget: f64,
    student: SyntheticStudent,
    episodes: EpisodeConfig,
}

fn entry_err(i: usize, field: &str, problem: String) -> ConfigError {
    ConfigError::new(format!("entry[{i}].{field}"), problem)
}

fn check_budget(field: &str, budget: f64) -> Result<(), ConfigError> {
    if budget.is_finite() && budget > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("must be finite and > 0 (got {budget})"),
        ))
    }
}

/// A name that is safe as a CSV cell and a table cell.
fn check_label(field: &str, name: &str) -> Result<(), ConfigError> {
    if name.is_empty() || name.contains([',', '"', '|', '\n', '\r']) {
        return Err(ConfigError::new(
            field,
            format!("must be non-empty without commas, quotes, bars or line breaks (got {name:?})"),
        ));
    }
    Ok(())
}

impl BenchConfig {
    /// The regimes to run under, each validated with its student.
    fn regimes(&self, world: &Curriculum) -> Result<Vec<Regime>, ConfigError> {
        if self.regimes.is_empty() {
            let Some(budget) = self.budget else {
                return Err(ConfigError::new(
                    "budget",
                    "is missing: set it, or list [[regime]]s with a budget each",
                ));
            };
            check_budget("budget", budget)?;
            self.episodes.validate(world.n_difficulties())?;
            return Ok(vec![Regime {
                name: String::new(),
                budget,
                student: SyntheticStudent::new(&self.student, world)?,
                episodes: self.episodes.clone(),
            }]);
        }
        if self.budget.is_some() {
            return Err(ConfigError::new(
                "budget",
                "is set by each [[regime]]; leave the top-level one out",
            ));
        }
        if !self.student.costs.is_empty() {
            return Err(ConfigError::new(
                "student.costs",
                "is set by each [[regime]]; leave it out",
            ));
        }
        let mut out = Vec::with_capacity(self.regimes.len());
        for (i, r) in self.regimes.iter().enumerate() {
            let field = |f: &str| format!("regime[{i}].{f}");
            check_label(&field("name"), &r.name)?;
            if let Some(j) = self.regimes[..i].iter().position(|o| o.name == r.name) {
                return Err(ConfigError::new(
                    field("name"),
                    format!("must be unique (\"{}\" is also regime[{j}]'s)", r.name),
                ));
            }
            check_budget(&field("budget"), r.budget)?;
            let student = StudentConfig {
                costs: r.costs.clone(),
                ..self.student.clone()
            };
            let episodes = EpisodeConfig {
                update_cost: r.update_cost,
                ..self.episodes.clone()
            };
            let rename = |e: ConfigError| {
                let f = e.field.replace("student.costs", "costs");
                let f = f.replace("episodes.update_cost", "update_cost");
                if f == e.field {
                    e
                } else {
                    ConfigError::new(field(&f), e.problem)
                }
            };
            episodes.validate(world.n_difficulties()).map_err(rename)?;
            out.push(Regime {
                name: r.name.clone(),
                budget: r.budget,
                student: SyntheticStudent::new(&student, world).map_err(rename)?,
                episodes,
            });
        }
        Ok(out)
    }

    /// Checks every table and entry; returns the world, the regimes and the resolved entries.
    fn resolve(&self) -> Result<(Curriculum, Vec<Regime>, Vec<Resolved<'_>>), ConfigError> {
        if self.max_iterations == 0 {
            return Err(ConfigError::new("max_iterations", "must be >= 1 (got 0)"));
        }
        let m = &self.metrics;
        let ranges = [
            (
                "collapse_share",
                m.collapse_share,
                m.collapse_share > 0.0 && m.collapse_share <= 1.0,
                "in (0, 1]",
            ),
            (
                "flat_change",
                m.flat_change,
                m.flat_change > 0.0 && m.flat_change <= 1.0,
                "in (0, 1]",
            ),
            (
                "target_fraction",
                m.target_fraction,
                m.target_fraction > 0.0 && m.target_fraction < 1.0,
                "in (0, 1)",
            ),
        ];
        for (field, got, ok, range) in ranges {
            if !ok {
                return Err(ConfigError::new(
                    format!("metrics.{field}"),
                    format!("must be {range} (got {got})"),
                ));
            }
        }
        let world = Curriculum::from_config(&self.curriculum)?;
        let regimes = self.regimes(&world)?;
        self.schedule.validate()?;
        if self.entries.is_empty() {
            return Err(ConfigError::new(
                "entry",
                "must list at least one [[entry]]",
            ));
        }
        let target = world.task(world.target()).expect("target in range");
        let target_names = TargetConfig {
            difficulty: world.difficulties()[target.difficulty].clone(),
            fidelity: world.fidelities()[target.fidelity].clone(),
        };
        let mut resolved = Vec::with_capacity(self.entries.len());
        for (i, entry) in self.entries.iter().enumerate() {
            let name = &entry.name;
            check_label(&format!("entry[{i}].name"), name)?;
            if let Some(j) = self.entries[..i].iter().position(|e| e.name == *name) {
                return Err(entry_err(
                    i,
                    "name",
                    format!("must be unique (\"{name}\" is also entry[{j}]'s)"),
                ));
            }
            let fidelities = entry
                .fidelities
                .clone()
                .unwrap_or_else(|| world.fidelities().to_vec());
            let mut world_fidelity = Vec::with_capacity(fidelities.len());
            for f in &fidelities {
                let Some(k) = world.fidelities().iter().position(|w| w == f) else {
                    return Err(entry_err(
                        i,
                        "fidelities",
                        format!(
                            "must name fidelities of the curriculum {:?} (got \"{f}\")",
                            world.fidelities()
                        ),
                    ));
                };
                world_fidelity.push(k);
            }
            if !fidelities.contains(&target_names.fidelity) {
                return Err(entry_err(
                    i,
                    "fidelities",
                    format!(
                        "must contain the target's fidelity \"{}\" (got {fidelities:?})",
                        target_names.fidelity
                    ),
                ));
            }
            let curriculum = Curriculum::from_config(&CurriculumConfig {
                difficulties: self.curriculum.difficulties.clone(),
                fidelities,
                target: Some(target_names.clone()),
            })
            .map_err(|e| entry_err(i, &e.field, e.problem))?;
            build_teacher(&entry.teacher, &curriculum)
                .map_err(|e| entry_err(i, &e.field, e.problem))?;
            let n_d = world.n_difficulties();
            let tasks = curriculum
                .tasks()
                .map(|t| TaskId(world_fidelity[t.fidelity] * n_d + t.difficulty))
                .collect();
            resolved.push(Resolved {
                entry,
                curriculum,
                tasks,
                kind: entry.schedule.unwrap_or(self.schedule.kind),
            });
        }
        Ok((world, regimes, resolved))
    }
}

/// Scores one run (see the module docs for the definitions).
pub fn score(trace: &Trace, metrics: &MetricsConfig, budget: f64) -> RunScore {
    let its = &trace.iterations;
    let n = its.len();
    let reached_at = its
        .iter()
        .find(|r| r.target_return >= metrics.target_fraction)
        .map(|r| r.cost);
    let quarter = n.div_ceil(4).max(1).min(n);
    let start = n - quarter;
    let mut decisions = vec![0u64; trace.initial_returns.len()];
    for r in &its[start..] {
        for (d, &k) in decisions.iter_mut().zip(&r.decisions) {
            *d += u64::from(k);
        }
    }
    let total: u64 = decisions.iter().sum();
    let collapsed = total > 0 && {
        let (top, &most) = decisions
            .iter()
            .enumerate()
            .rev()
            .max_by_key(|(_, d)| **d)
            .expect("at least one task");
        let before = match start {
            0 => trace.initial_returns[top],
            s => its[s - 1].returns[top],
        };
        let change = (its[n - 1].returns[top] - before).abs();
        most as f64 >= metrics.collapse_share * total as f64 && change < metrics.flat_change
    };
    RunScore {
        collapsed,
        cost_to_target: reached_at.unwrap_or(budget),
        reached: reached_at.is_some(),
        final_target_return: its.last().map_or(0.0, |r| r.target_return),
        iterations: n,
        observations: its.iter().map(|r| u64::from(r.observations)).sum(),
    }
}

/// The `p`-quantile of `sorted` (ascending, non-empty), interpolating linearly between order
/// statistics: `h = (n − 1)p`, `x[⌊h⌋] + (h − ⌊h⌋)(x[⌊h⌋+1] − x[⌊h⌋])`.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Runs every entry over `seeds` seeds (the config's `seeds` when `None`).
pub fn bench(config: &BenchConfig, seeds: Option<u64>) -> Result<Vec<BenchRow>, ConfigError> {
    let seeds = seeds.unwrap_or(config.seeds);
    if seeds == 0 {
        return Err(ConfigError::new("seeds", "must be >= 1 (got 0)"));
    }
    let (world, regimes, entries) = config.resolve()?;
    let jobs: Vec<(usize, usize, u64)> = (0..regimes.len())
        .flat_map(|g| (0..entries.len()).flat_map(move |e| (0..seeds).map(move |s| (g, e, s))))
        .collect();
    let scores: Vec<RunScore> = jobs
        .par_iter()
        .map(|&(g, e, s)| {
            let (regime, r) = (&regimes[g], &entries[e]);
            let spec = RunSpec {
                world: &world,
                student: &regime.student,
                episodes: &regime.episodes,
                schedule: &config.schedule,
                kind: r.kind,
                budget: regime.budget,
                max_iterations: config.max_iterations,
                teacher_sees_update: r.entry.teacher_cost == BenchTeacherCost::SamplingAndUpdate,
            };
            let mut teacher =
                build_teacher(&r.entry.teacher, &r.curriculum).expect("validated in resolve");
            let seed = config.seed.wrapping_add(s);
            let trace = schedule::run(&spec, teacher.as_mut(), &r.tasks, seed);
            score(&trace, &config.metrics, regime.budget)
        })
        .collect();
    let mut chunks = scores.chunks(seeds as usize);
    Ok(regimes
        .iter()
        .flat_map(|g| entries.iter().map(move |r| (g, r)))
        .map(|(g, r)| row(g, r, chunks.next().expect("one chunk per row")))
        .collect())
}

fn row(regime: &Regime, r: &Resolved, runs: &[RunScore]) -> BenchRow {
    let n = runs.len() as f64;
    let mean = |f: &dyn Fn(&RunScore) -> f64| runs.iter().map(f).sum::<f64>() / n;
    let mut costs: Vec<f64> = runs.iter().map(|s| s.cost_to_target).collect();
    costs.sort_by(f64::total_cmp);
    BenchRow {
        teacher: r.entry.name.clone(),
        regime: regime.name.clone(),
        budget: regime.budget,
        schedule: r.kind,
        tasks: r.tasks.len(),
        seeds: runs.len() as u64,
        collapse_rate: mean(&|s| f64::from(u8::from(s.collapsed))),
        cost_to_target_median: quantile(&costs, 0.5),
        cost_to_target_iqr: quantile(&costs, 0.75) - quantile(&costs, 0.25),
        reached_rate: mean(&|s| f64::from(u8::from(s.reached))),
        final_target_return_mean: mean(&|s| s.final_target_return),
        iterations_mean: mean(&|s| s.iterations as f64),
        observations_mean: mean(&|s| s.observations as f64),
    }
}

/// The CSV header of [`csv`].
pub const CSV_HEADER: &str = "teacher,seeds,collapse_rate,cost_to_target_median,cost_to_target_iqr,final_target_return_mean,reached_rate,regime,budget,schedule,tasks,iterations_mean,observations_mean";

/// The rows as CSV text (header, then one line per row; full precision).
pub fn csv(rows: &[BenchRow]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.teacher,
            r.seeds,
            r.collapse_rate,
            r.cost_to_target_median,
            r.cost_to_target_iqr,
            r.final_target_return_mean,
            r.reached_rate,
            r.regime,
            r.budget,
            r.schedule.as_str(),
            r.tasks,
            r.iterations_mean,
            r.observations_mean
        ));
    }
    out
}

/// `x` with 4 significant digits (no exponent), whatever the regime's cost units.
fn significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The rows as a Markdown table, rounded for reading; costs also as a share of the budget.
pub fn table(rows: &[BenchRow]) -> String {
    let mut out = String::from(
        "| regime | teacher | schedule | tasks | seeds | collapse | cost to target (median) | ÷ budget | IQR | reached | final target return | iterations | observations |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {:.2} | {} | {:.3} | {} | {:.2} | {:.3} | {:.0} | {:.0} |\n",
            r.regime,
            r.teacher,
            r.schedule.as_str(),
            r.tasks,
            r.seeds,
            r.collapse_rate,
            significant(r.cost_to_target_median),
            r.cost_to_target_median / r.budget,
            significant(r.cost_to_target_iqr),
            r.reached_rate,
            r.final_target_return_mean,
            r.iterations_mean,
            r.observations_mean
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schedule::IterationRecord;

    fn record(cost: f64, decisions: Vec<u32>, returns: Vec<f64>, target: f64) -> IterationRecord {
        IterationRecord {
            cost,
            decisions,
            observations: 1,
            returns,
            target_return: target,
        }
    }

    #[test]
    fn quantiles_by_hand() {
        let x = [1.0, 2.0, 4.0, 8.0, 16.0];
        assert_eq!(quantile(&x, 0.5), 4.0);
        // h = 4·0.25 = 1 → 2; h = 3 → 8.
        assert_eq!(quantile(&x, 0.25), 2.0);
        assert_eq!(quantile(&x, 0.75), 8.0);
        // 4 values: h = 3·0.25 = 0.75 → 1 + 0.75·(2 − 1).
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 10.0], 0.25), 1.75);
        assert_eq!(quantile(&[7.0], 0.9), 7.0);
    }

    #[test]
    fn four_significant_digits() {
        assert_eq!(significant(4567.89), "4568");
        assert_eq!(significant(123.456), "123.5");
        assert_eq!(significant(0.012345), "0.01235");
        assert_eq!(significant(0.0), "0");
    }

    #[test]
    fn score_by_hand() {
        let metrics = MetricsConfig::default();
        // 8 iterations, 2 tasks; the last quarter is iterations 6 and 7.
        let mut its: Vec<IterationRecord> = (0..8)
            .map(|i| {
                record(
                    10.0 * (i + 1) as f64,
                    vec![5, 5],
                    vec![0.5, 0.5],
                    0.1 * i as f64,
                )
            })
            .collect();
        its[6].decisions = vec![9, 1];
        its[7].decisions = vec![8, 2];
        let score_of = |its: &[IterationRecord]| {
            let trace = Trace {
                initial_returns: vec![0.0, 0.0],
                iterations: its.to_vec(),
            };
            score(&trace, &metrics, 1000.0)
        };
        // Task 0 holds 17 of 20 = 85% and its return is flat (0.5 → 0.5): collapse. The target
        // never reaches 0.9 (at most 0.7): the budget.
        let s = score_of(&its);
        assert!(s.collapsed);
        assert_eq!((s.cost_to_target, s.reached), (1000.0, false));
        assert_eq!((s.iterations, s.observations), (8, 8));
        assert!((s.final_target_return - 0.7).abs() < 1e-15);
        // Task 0 rising by 0.02 over the quarter (from the end of iteration 5): not flat.
        its[7].returns[0] = 0.52;
        assert!(!score_of(&its).collapsed);
        // 75% is below the 80% share: no collapse either.
        its[7].returns[0] = 0.5;
        its[7].decisions = vec![6, 4];
        assert!(!score_of(&its).collapsed);
        // The target reaches 0.9 at iteration 5 (cost 60).
        its[5].target_return = 0.95;
        let s = score_of(&its);
        assert_eq!((s.cost_to_target, s.reached), (60.0, true));
    }

    const SHIPPED: &str = include_str!("../../../configs/teacher/bench.toml");

    fn shipped() -> BenchConfig {
        toml::from_str(SHIPPED).unwrap()
    }

    fn field_of(config: &BenchConfig) -> String {
        bench(config, Some(1)).unwrap_err().to_string()
    }

    #[test]
    fn bad_bench_configs_name_the_field() {
        let mut c = shipped();
        c.entries[1].teacher.alpha = 1.5;
        assert_eq!(
            field_of(&c),
            "config field entry[1].teacher.alpha must be in (0, 1] (got 1.5)"
        );
        let mut c = shipped();
        c.entries[2].name = "uniform".into();
        assert_eq!(
            field_of(&c),
            "config field entry[2].name must be unique (\"uniform\" is also entry[0]'s)"
        );
        let mut c = shipped();
        c.entries[0].name = "a,b".into();
        assert!(field_of(&c).starts_with("config field entry[0].name must be non-empty"));
        let mut c = shipped();
        c.entries[3].fidelities = Some(vec!["LF1".into()]);
        assert_eq!(
            field_of(&c),
            "config field entry[3].fidelities must contain the target's fidelity \"HF\" (got [\"LF1\"])"
        );
        let mut c = shipped();
        c.entries[3].fidelities = Some(vec!["XF".into()]);
        assert!(field_of(&c).contains("entry[3].fidelities must name fidelities of the curriculum"));
        let mut c = shipped();
        c.regimes[1].costs = vec![1.0, 2.0];
        assert_eq!(
            field_of(&c),
            "config field regime[1].costs must have 3 entries, one per fidelity level (got 2)"
        );
        let mut c = shipped();
        c.regimes[0].costs[2] = -1.0;
        assert_eq!(
            field_of(&c),
            "config field regime[0].costs[2] must be finite and > 0 (got -1)"
        );
        let mut c = shipped();
        c.regimes[0].update_cost = f64::NAN;
        assert_eq!(
            field_of(&c),
            "config field regime[0].update_cost must be finite and >= 0 (got NaN)"
        );
        let mut c = shipped();
        c.regimes[1].budget = 0.0;
        assert_eq!(
            field_of(&c),
            "config field regime[1].budget must be finite and > 0 (got 0)"
        );
        let mut c = shipped();
        c.budget = Some(5.0);
        assert!(field_of(&c).starts_with("config field budget is set by each [[regime]]"));
        let mut c = shipped();
        c.regimes.clear();
        assert!(field_of(&c).starts_with("config field budget is missing"));
        let mut c = shipped();
        c.episodes.noise = vec![0.1];
        assert_eq!(
            field_of(&c),
            "config field episodes.noise must have 3 entries, one per difficulty (got 1)"
        );
        let mut c = shipped();
        c.episodes.steps[1] = 0;
        assert_eq!(
            field_of(&c),
            "config field episodes.steps[1] must be >= 1 (got 0)"
        );
        let mut c = shipped();
        c.metrics.target_fraction = 1.0;
        assert_eq!(
            field_of(&c),
            "config field metrics.target_fraction must be in (0, 1) (got 1)"
        );
        let mut c = shipped();
        c.student.prerequisite = 0.0;
        assert_eq!(
            field_of(&c),
            "config field student.prerequisite must be in (0, 1] (got 0)"
        );
        let c = shipped();
        assert_eq!(
            bench(&c, Some(0)).unwrap_err().to_string(),
            "config field seeds must be >= 1 (got 0)"
        );
        let e = toml::from_str::<BenchConfig>(&SHIPPED.replace("rollout_steps", "rollout_stpes"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `rollout_stpes`"), "{e}");
    }

    /// The same rows on 1 thread as on 3, and from one call to the next.
    #[test]
    fn rows_do_not_depend_on_threads() {
        let c = shipped();
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| bench(&c, Some(3)).unwrap())
        };
        let one = on(1);
        assert_eq!(one, on(3));
        assert_eq!(one.len(), c.regimes.len() * c.entries.len());
        let text = csv(&one);
        assert_eq!(text.lines().next().unwrap(), CSV_HEADER);
        assert_eq!(text.lines().count(), 1 + one.len());
        let first: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        assert_eq!((first[0], first[1], first[7]), ("uniform", "3", "thesis"));
        assert!(table(&one)
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("| thesis | uniform | episode | 9 | 3 |"));
    }

    /// The bench's headline claims (docs/teacher-bench.md) on 20 seeds: under the measured
    /// regime's costs the thesis teacher (absolute τ) collapses in most runs, and the
    /// learning-progress teacher with the running temperature and the floor does not; under the
    /// thesis costs it reaches the target more cheaply than the thesis method and than HF TSCL.
    #[test]
    fn shipped_bench_config_runs() {
        let rows = bench(&shipped(), Some(20)).unwrap();
        let get = |regime: &str, teacher: &str| {
            rows.iter()
                .find(|r| r.regime == regime && r.teacher == teacher)
                .unwrap_or_else(|| panic!("{regime}/{teacher}"))
                .clone()
        };
        for r in &rows {
            assert!(r.cost_to_target_median > 0.0 && r.cost_to_target_median <= r.budget);
            assert!((0.0..=1.0).contains(&r.collapse_rate), "{r:?}");
        }
        assert!(get("measured", "ficl-thesis-teacher").collapse_rate > 0.5);
        assert_eq!(get("measured", "lp+running0.1+floor0.1").collapse_rate, 0.0);
        let lp = get("thesis", "lp+running0.1+floor0.1").cost_to_target_median;
        assert!(lp < get("thesis", "ficl-thesis").cost_to_target_median);
        assert!(lp < get("thesis", "hf-tscl").cost_to_target_median);
    }
}

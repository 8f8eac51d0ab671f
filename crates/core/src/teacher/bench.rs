//! `ficl teacher bench`: every teacher named in a config, each over many seeds of one synthetic
//! student, scored on collapse and on the cost to learn the target task.
//!
//! A bench config holds a *world* curriculum (every difficulty × fidelity), one synthetic student
//! on it (`[student]`, `[episodes]`), the vectorised environment's shape (`[schedule]`), a cost
//! `budget` per run, and a list of `[[entry]]`s: a name, a `[entry.teacher]` table (a
//! `TeacherConfig`), optionally the subset of the world's `fidelities` it chooses among (HF TSCL:
//! `["HF"]`) and the `schedule` it runs on. Every entry runs on the same seeds
//! `seed, seed + 1, …` (see `schedule.rs` for what a seed fixes). Per run (definitions, also in
//! `docs/teacher-bench.md`):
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

use super::schedule::{self, EpisodeConfig, RunSpec, ScheduleConfig, ScheduleKind, Trace};
use super::synthetic::{StudentConfig, SyntheticStudent};
use super::{build_teacher, TeacherConfig};
use crate::curriculum::{ConfigError, Curriculum, CurriculumConfig, TargetConfig};
use crate::task::TaskId;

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
    pub schedule: Option<ScheduleKind>,
    pub teacher: TeacherConfig,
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
    /// Cost per run (Σ steps · (cost per step + update cost)), finite and > 0.
    pub budget: f64,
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
    pub schedule: ScheduleKind,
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
    kind: ScheduleKind,
}

fn entry_err(i: usize, field: &str, problem: String) -> ConfigError {
    ConfigError::new(format!("entry[{i}].{field}"), problem)
}

impl BenchConfig {
    /// Checks every table and entry; returns the world and the resolved entries.
    fn resolve(&self) -> Result<(Curriculum, SyntheticStudent, Vec<Resolved<'_>>), ConfigError> {
        if !(self.budget.is_finite() && self.budget > 0.0) {
            return Err(ConfigError::new(
                "budget",
                format!("must be finite and > 0 (got {})", self.budget),
            ));
        }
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
        let student = SyntheticStudent::new(&self.student, &world)?;
        self.schedule.validate()?;
        self.episodes.validate(world.n_difficulties())?;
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
            if name.is_empty() || name.contains([',', '"', '\n', '\r']) {
                return Err(entry_err(
                    i,
                    "name",
                    format!(
                        "must be non-empty without commas, quotes or line breaks (got {name:?})"
                    ),
                ));
            }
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
        Ok((world, student, resolved))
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
    let (world, student, entries) = config.resolve()?;
    let jobs: Vec<(usize, u64)> = (0..entries.len())
        .flat_map(|e| (0..seeds).map(move |s| (e, s)))
        .collect();
    let scores: Vec<RunScore> = jobs
        .par_iter()
        .map(|&(e, s)| {
            let r = &entries[e];
            let spec = RunSpec {
                world: &world,
                student: &student,
                episodes: &config.episodes,
                schedule: &config.schedule,
                kind: r.kind,
                budget: config.budget,
                max_iterations: config.max_iterations,
            };
            let mut teacher =
                build_teacher(&r.entry.teacher, &r.curriculum).expect("validated in resolve");
            let trace = schedule::run(
                &spec,
                teacher.as_mut(),
                &r.tasks,
                config.seed.wrapping_add(s),
            );
            score(&trace, &config.metrics, config.budget)
        })
        .collect();
    Ok(entries
        .iter()
        .zip(scores.chunks(seeds as usize))
        .map(|(r, runs)| row(r, runs))
        .collect())
}

fn row(r: &Resolved, runs: &[RunScore]) -> BenchRow {
    let n = runs.len() as f64;
    let mean = |f: &dyn Fn(&RunScore) -> f64| runs.iter().map(f).sum::<f64>() / n;
    let mut costs: Vec<f64> = runs.iter().map(|s| s.cost_to_target).collect();
    costs.sort_by(f64::total_cmp);
    BenchRow {
        teacher: r.entry.name.clone(),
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
pub const CSV_HEADER: &str = "teacher,seeds,collapse_rate,cost_to_target_median,cost_to_target_iqr,final_target_return_mean,reached_rate,schedule,tasks,iterations_mean,observations_mean";

/// The rows as CSV text (header, then one line per row; full precision).
pub fn csv(rows: &[BenchRow]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            r.teacher,
            r.seeds,
            r.collapse_rate,
            r.cost_to_target_median,
            r.cost_to_target_iqr,
            r.final_target_return_mean,
            r.reached_rate,
            r.schedule.as_str(),
            r.tasks,
            r.iterations_mean,
            r.observations_mean
        ));
    }
    out
}

/// The rows as a Markdown table, rounded for reading.
pub fn table(rows: &[BenchRow]) -> String {
    let mut out = String::from(
        "| teacher | schedule | tasks | seeds | collapse | cost to target (median) | IQR | reached | final target return | iterations | observations |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {:.2} | {:.0} | {:.0} | {:.2} | {:.3} | {:.0} | {:.0} |\n",
            r.teacher,
            r.schedule.as_str(),
            r.tasks,
            r.seeds,
            r.collapse_rate,
            r.cost_to_target_median,
            r.cost_to_target_iqr,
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
    use crate::teacher::schedule::IterationRecord;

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
        let trace = Trace {
            initial_returns: vec![0.0, 0.0],
            iterations: its.clone(),
        };
        // Task 0 holds 17 of 20 = 85% and its return is flat (0.5 → 0.5): collapse. The target
        // never reaches 0.9 (at most 0.7): the budget.
        let s = score(&trace, &metrics, 1000.0);
        assert!(s.collapsed);
        assert_eq!((s.cost_to_target, s.reached), (1000.0, false));
        assert_eq!((s.iterations, s.observations), (8, 8));
        assert!((s.final_target_return - 0.7).abs() < 1e-15);
        // Task 0 rising by 0.02 over the quarter (from the end of iteration 5): not flat.
        its[7].returns[0] = 0.52;
        let s = score(
            &Trace {
                iterations: its.clone(),
                ..trace.clone()
            },
            &metrics,
            1000.0,
        );
        assert!(!s.collapsed);
        // 75% is below the 80% share: no collapse either.
        its[7].returns[0] = 0.5;
        its[7].decisions = vec![6, 4];
        let s = score(
            &Trace {
                iterations: its.clone(),
                ..trace.clone()
            },
            &metrics,
            1000.0,
        );
        assert!(!s.collapsed);
        // The target reaches 0.9 at iteration 5 (cost 60).
        its[5].target_return = 0.95;
        let s = score(
            &Trace {
                iterations: its,
                ..trace
            },
            &metrics,
            1000.0,
        );
        assert_eq!((s.cost_to_target, s.reached), (60.0, true));
    }
}

//! The comparison report: `report.md` plus PNG figures, rebuilt from run directories alone.
//!
//! `build_report(dir)` finds every run directory under `dir` (a folder holding `config.toml`
//! and `eval.csv`, up to three levels deep), groups runs by `run.method`, and writes into `dir`:
//!
//! - `report.md`: RQ1 (cost to reach each convergence point: training seconds and env steps)
//!   and RQ2 (converged mean return and mean fraction of Tmax) per method, as mean ± 95% CI over
//!   seeds (Student t, `stats`), with the seed count; RQ1 at equal cost (each method's return
//!   at the same training seconds within a cost regime); a per-run table; measured cost per
//!   step by task; the generalisation matrix when `ficl eval` wrote one.
//! - `eval_return_iqm.png` (the sample-efficiency curve: IQM with a bootstrap band),
//!   `eval_return.png`, `frac_tmax.png`: target-task evaluation vs cumulative training seconds,
//!   per method. Seconds of two cost regimes are not comparable, so with runs of several regimes
//!   each of these is drawn once per regime (`eval_return_iqm_<regime>.png`, …).
//!   `eval_return_iqm_steps.png` puts every method on the env-steps axis, which no regime
//!   changes. Seeds evaluate at different times, so each run's curve is linearly interpolated
//!   onto a shared grid from 0 to the shortest run's last evaluation.
//! - `teacher_probs.png`: the teacher's task probabilities over iterations (stacked, mean over
//!   seeds per iteration), one panel per method.
//! - `cost_per_step.png`: measured sampling seconds per step of every iteration, by task.
//! - `generalisation.png`: mean return of the `best_return` checkpoint per difficulty × fidelity.
//! - `trajectories.png`: each method's best run from above on its logged evaluation episodes.
//!
//! Nothing is retrained and no summary.json is trusted for numbers: convergence points are
//! recomputed from `eval.csv` (summary.json only supplies the machine description).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use crate::compare::CompareManifest;
use crate::config::CostRegime;
use crate::machine::Machine;
use crate::metrics::{
    read_evals, read_generalisation, read_iterations, read_teacher, read_vision, EvalRow, GenRow,
    IterationRow, TeacherRow, VisionRow,
};
use crate::plots::{self, Curve, Heat, Scatter, Stack};
use crate::run_dir::{
    CONFIG_FILE, EVAL_FILE, GENERALISATION_FILE, ITERATIONS_FILE, SUMMARY_FILE, TEACHER_FILE,
    TRAJECTORIES_FILE, VISION_FILE,
};
use crate::stats::{
    bootstrap_ci, iqm, probability_of_improvement_ci, MeanCi, BOOTSTRAP_REPS, BOOTSTRAP_SEED,
};
use crate::summary::{best_frac_tmax, best_return, Summary};
use crate::top_down::{map_panels, MapEpisode, MapPanel};
use crate::trajectory::{episode_paths, read_trajectories, TrajectoryRow, TRAJECTORY_EPISODES};
use ficl_drone::DroneConfig;

/// Everything the report needs from one run directory.
#[derive(Clone, Debug)]
pub struct RunData {
    pub dir: PathBuf,
    pub method: String,
    pub seed: u64,
    pub config_name: String,
    /// The cost regime its seconds are in (`run.cost_regime`): `measured`, `thesis`, or `fixed`
    /// (a custom `run.fixed_cost` table).
    pub regime: String,
    pub difficulties: Vec<String>,
    pub fidelities: Vec<String>,
    pub iterations: Vec<IterationRow>,
    /// The teacher's observations (`teacher.csv`; for run directories written before it
    /// existed, the iterations themselves).
    pub teacher: Vec<TeacherRow>,
    pub evals: Vec<EvalRow>,
    pub generalisation: Vec<GenRow>,
    /// `vision.csv`, when the run was evaluated with a blanked camera.
    pub vision: Vec<VisionRow>,
    /// `trajectories.csv`: the first evaluation episodes of `best_return` (with vision.csv).
    pub trajectories: Vec<TrajectoryRow>,
    /// ε_g of the run's drone config (`drone.reward.goal_radius`), m.
    pub goal_radius: f64,
    /// Its summary says the budget was reached (not interrupted, not still running).
    pub finished: bool,
    pub machine: Option<Machine>,
}

impl RunData {
    /// Task label `difficulty/fidelity` for a task id of this run's curriculum.
    pub fn task_label(&self, id: usize) -> String {
        let nd = self.difficulties.len();
        if nd == 0 || id >= nd * self.fidelities.len() {
            return format!("task {id}");
        }
        format!(
            "{}/{}",
            self.difficulties[id % nd],
            self.fidelities[id / nd]
        )
    }

    /// Reads a run directory.
    pub fn load(dir: &Path) -> Result<RunData> {
        let text = std::fs::read_to_string(dir.join(CONFIG_FILE))
            .with_context(|| format!("while reading {}", dir.join(CONFIG_FILE).display()))?;
        let cfg: toml::Table = toml::from_str(&text)
            .with_context(|| format!("while parsing {}", dir.join(CONFIG_FILE).display()))?;
        let run = cfg.get("run").and_then(|v| v.as_table());
        let method = run
            .and_then(|r| r.get("method"))
            .and_then(|v| v.as_str())
            .unwrap_or("unknown")
            .to_string();
        let seed = run
            .and_then(|r| r.get("seed"))
            .and_then(|v| v.as_integer())
            .unwrap_or(0) as u64;
        let cost_regime: CostRegime = match run.and_then(|r| r.get("cost_regime")) {
            Some(v) => v.clone().try_into().with_context(|| {
                format!("run.cost_regime in {}", dir.join(CONFIG_FILE).display())
            })?,
            None => CostRegime::default(),
        };
        let regime = cost_regime
            .name(run.is_some_and(|r| r.contains_key("fixed_cost")))
            .to_string();
        let names = |key: &str| -> Vec<String> {
            cfg.get("curriculum")
                .and_then(|c| c.get(key))
                .and_then(|v| v.as_array())
                .map(|a| {
                    a.iter()
                        .filter_map(|s| s.as_str().map(str::to_string))
                        .collect()
                })
                .unwrap_or_default()
        };
        let summary = Summary::read(&dir.join(SUMMARY_FILE)).ok();
        let dir_name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let config_name = summary
            .as_ref()
            .map(|s| s.config.clone())
            .or_else(|| dir_name.split("__").nth(1).map(str::to_string))
            .unwrap_or_else(|| "unknown".into());
        let iterations = if dir.join(ITERATIONS_FILE).is_file() {
            read_iterations(&dir.join(ITERATIONS_FILE))?
        } else {
            Vec::new()
        };
        let teacher = if dir.join(TEACHER_FILE).is_file() {
            read_teacher(&dir.join(TEACHER_FILE))?
        } else {
            iterations.iter().filter_map(teacher_row_of).collect()
        };
        let generalisation = if dir.join(GENERALISATION_FILE).is_file() {
            read_generalisation(&dir.join(GENERALISATION_FILE))?
        } else {
            Vec::new()
        };
        Ok(RunData {
            dir: dir.to_path_buf(),
            method,
            seed,
            config_name,
            regime,
            difficulties: names("difficulties"),
            fidelities: names("fidelities"),
            iterations,
            teacher,
            evals: read_evals(&dir.join(EVAL_FILE))?,
            generalisation,
            vision: if dir.join(VISION_FILE).is_file() {
                read_vision(&dir.join(VISION_FILE))?
            } else {
                Vec::new()
            },
            trajectories: if dir.join(TRAJECTORIES_FILE).is_file() {
                read_trajectories(&dir.join(TRAJECTORIES_FILE))?
            } else {
                Vec::new()
            },
            goal_radius: cfg
                .get("drone")
                .and_then(|d| d.get("reward"))
                .and_then(|r| r.get("goal_radius"))
                .and_then(|v| v.as_float())
                .unwrap_or(DroneConfig::default().reward.goal_radius),
            finished: summary
                .as_ref()
                .is_some_and(|s| s.stop_reason.starts_with("budget")),
            machine: summary.map(|s| s.machine),
        })
    }
}

/// The teacher's observation in an iteration of the thesis schedule (which had one task).
fn teacher_row_of(it: &IterationRow) -> Option<TeacherRow> {
    Some(TeacherRow {
        iteration: it.iteration,
        cum_steps: it.cum_steps,
        task: it.task?,
        difficulty: it.difficulty.clone(),
        fidelity: it.fidelity.clone(),
        episodes: it.episodes,
        mean_return: it.mean_return,
        cost_per_step: it.cost_per_step,
        q: it.q.clone(),
        p: it.p.clone(),
    })
}

/// Run directories under `dir` (up to three levels deep), sorted by path.
pub fn find_runs(dir: &Path) -> Result<Vec<PathBuf>> {
    fn walk(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) -> Result<()> {
        if dir.join(CONFIG_FILE).is_file() && dir.join(EVAL_FILE).is_file() {
            out.push(dir.to_path_buf());
            return Ok(());
        }
        if depth == 0 {
            return Ok(());
        }
        let entries =
            std::fs::read_dir(dir).with_context(|| format!("while listing {}", dir.display()))?;
        for e in entries {
            let p = e?.path();
            if p.is_dir() {
                walk(&p, depth - 1, out)?;
            }
        }
        Ok(())
    }
    if !dir.is_dir() {
        bail!("{} is not a folder", dir.display());
    }
    let mut out = Vec::new();
    walk(dir, 3, &mut out)?;
    out.sort();
    Ok(out)
}

/// Runs grouped by method, methods in `order` first (e.g. the compare config's), then by name.
fn group<'a>(runs: &'a [RunData], order: &[String]) -> Vec<(String, Vec<&'a RunData>)> {
    let mut map: BTreeMap<String, Vec<&RunData>> = BTreeMap::new();
    for r in runs {
        map.entry(r.method.clone()).or_default().push(r);
    }
    let mut out = Vec::new();
    for m in order {
        if let Some(v) = map.remove(m) {
            out.push((m.clone(), v));
        }
    }
    out.extend(map);
    for (_, v) in &mut out {
        v.sort_by_key(|r| r.seed);
    }
    out
}

/// Linear interpolation of `(x, y)` points (x ascending) at `x`; clamps at the ends.
pub fn interpolate(points: &[(f64, f64)], x: f64) -> f64 {
    match points {
        [] => f64::NAN,
        [(_, y)] => *y,
        _ => {
            if x <= points[0].0 {
                return points[0].1;
            }
            for w in points.windows(2) {
                let ((x0, y0), (x1, y1)) = (w[0], w[1]);
                if x <= x1 {
                    if x1 - x0 <= 0.0 {
                        return y1;
                    }
                    return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
                }
            }
            points[points.len() - 1].1
        }
    }
}

/// What a curve's x-axis measures an evaluation by.
pub type Axis = fn(&EvalRow) -> f64;

/// Cumulative training seconds (in the run's cost regime).
pub const TRAIN_SECONDS: Axis = |e| e.cum_train_s;

/// Cumulative environment steps (the same in every cost regime).
pub const ENV_STEPS: Axis = |e| e.cum_steps as f64;

/// One run's (x, metric) points, x ascending.
type Series = Vec<(f64, f64)>;

/// Per run with any finite value: (x, metric) of its evaluations.
fn eval_series(runs: &[&RunData], x: Axis, metric: fn(&EvalRow) -> f64) -> Vec<Series> {
    runs.iter()
        .map(|r| {
            r.evals
                .iter()
                .map(|e| (x(e), metric(e)))
                .filter(|p| p.1.is_finite())
                .collect()
        })
        .filter(|s: &Vec<(f64, f64)>| !s.is_empty())
        .collect()
}

/// Mean and 95% band of an eval metric against cumulative training seconds, over seeds.
pub fn band(label: &str, runs: &[&RunData], metric: fn(&EvalRow) -> f64) -> Curve {
    seed_curve(label, runs, TRAIN_SECONDS, metric, |_, ys| {
        let m = MeanCi::of(ys)?;
        let (lo, hi) = m.bounds();
        Some((m.mean, lo, hi))
    })
}

/// IQM and 95% stratified-bootstrap band of an eval metric against `x` (training seconds or
/// env steps), over seeds (rliable's sample-efficiency curve), on the same grid as [`band`].
pub fn iqm_band(label: &str, runs: &[&RunData], x: Axis, metric: fn(&EvalRow) -> f64) -> Curve {
    seed_curve(label, runs, x, metric, |k, ys| {
        // Fewer resamples per grid point than for the tables: ~60 points per curve.
        let e = bootstrap_ci(
            &[ys.to_vec()],
            iqm,
            BOOTSTRAP_REPS / 4,
            BOOTSTRAP_SEED + k as u64,
        );
        Some((e.value, e.lo, e.hi))
    })
}

/// A metric's curve over seeds: every run's evaluations interpolated onto one grid (60 even
/// steps up to the shortest run's end, plus every evaluation time), and at the `k`-th grid point
/// `summary(k, values)` = (centre, lo, hi) of the runs' values there.
fn seed_curve(
    label: &str,
    runs: &[&RunData],
    x: Axis,
    metric: fn(&EvalRow) -> f64,
    summary: impl Fn(usize, &[f64]) -> Option<(f64, f64, f64)>,
) -> Curve {
    let series = eval_series(runs, x, metric);
    let mut curve = Curve {
        label: format!("{label} (n={})", series.len()),
        raw: series.iter().flatten().copied().collect(),
        ..Curve::default()
    };
    if series.is_empty() {
        return curve;
    }
    let end = series
        .iter()
        .map(|s| s[s.len() - 1].0)
        .fold(f64::INFINITY, f64::min);
    let steps = if end > 0.0 { 60 } else { 0 };
    let mut grid: Vec<f64> = (0..=steps)
        .map(|k| {
            if steps == 0 {
                0.0
            } else {
                end * k as f64 / steps as f64
            }
        })
        .chain(series.iter().flatten().map(|p| p.0).filter(|&x| x <= end))
        .collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    for x in grid {
        let ys: Vec<f64> = series.iter().map(|s| interpolate(s, x)).collect();
        if let Some((mid, lo, hi)) = summary(curve.x.len(), &ys) {
            curve.x.push(x);
            curve.mean.push(mid);
            curve.lo.push(lo);
            curve.hi.push(hi);
        }
    }
    curve
}

/// `IQM [lo, hi]` of `xs` (one value per seed), or `n/a`.
fn iqm_cell(xs: &[f64], digits: usize) -> String {
    let v: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return "n/a".into();
    }
    bootstrap_ci(&[v], iqm, BOOTSTRAP_REPS, BOOTSTRAP_SEED).display(digits)
}

fn ci_cell(xs: &[f64], digits: usize) -> String {
    MeanCi::of(xs).map_or("n/a".into(), |m| m.display(digits))
}

/// Writes `report.md` and the figures into `dir`; `order` lists methods to put first.
/// Returns the report's path.
pub fn build_report(dir: &Path, order: &[String]) -> Result<PathBuf> {
    let paths = find_runs(dir)?;
    if paths.is_empty() {
        bail!(
            "no run directories (with {CONFIG_FILE} and {EVAL_FILE}) under {}",
            dir.display()
        );
    }
    let mut runs: Vec<RunData> = paths
        .iter()
        .map(|p| RunData::load(p))
        .collect::<Result<_>>()?;
    let manifest: Option<CompareManifest> = std::fs::read_to_string(dir.join("compare.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let cells_md = match &manifest {
        Some(m) => completeness(m, &mut runs),
        None => String::new(),
    };
    if runs.is_empty() {
        bail!("no finished runs under {} yet\n{cells_md}", dir.display());
    }
    let groups = group(&runs, order);
    let machine = runs.iter().find_map(|r| r.machine.clone());
    let machine_line = match &machine {
        Some(m) => format!("machine: {}", m.describe()),
        None => format!(
            "machine: {} (of the report; runs did not record theirs)",
            Machine::current().describe()
        ),
    };
    let mut config_names: Vec<String> = runs.iter().map(|r| r.config_name.clone()).collect();
    config_names.sort();
    config_names.dedup();
    let seeds_line = groups
        .iter()
        .map(|(m, v)| format!("{m}: {} seed(s)", v.len()))
        .collect::<Vec<_>>()
        .join(", ");
    let footer = vec![
        machine_line.clone(),
        format!("config: {} — {seeds_line}", config_names.join(", ")),
    ];

    let mut md = String::new();
    let title = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    writeln!(md, "# FICL comparison: {title}\n")?;
    writeln!(md, "- {machine_line}")?;
    writeln!(
        md,
        "- config: {} (each run's resolved config is its `config.toml`)",
        config_names.join(", ")
    )?;
    writeln!(md, "- runs: {} ({seeds_line})", runs.len())?;
    writeln!(
        md,
        "- rebuilt from the runs' CSV files by `ficl report {}`; numbers are mean ± 95% CI over \
         seeds (Student t), a value alone where there is one seed\n",
        dir.display()
    )?;

    md.push_str(&cells_md);
    writeln!(
        md,
        "## Headline: interquartile means with bootstrap intervals\n"
    )?;
    writeln!(md, "As recommended by Agarwal et al. 2021 (rliable, SPEC §8.4): the interquartile mean (IQM) over seeds with a 95% percentile interval from {BOOTSTRAP_REPS} stratified-bootstrap resamples (seed {BOOTSTRAP_SEED}, so rebuilding the report gives the same intervals). Target task; *final* = the last evaluation, *best* = the evaluation with the highest mean return; cost = cumulative training seconds until the best evaluation.\n")?;
    writeln!(md, "| method | seeds | cost regime | final mean return | final success rate | best mean return | train s to best return | env steps to best return |")?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |")?;
    let finals = |rs: &[&RunData], f: fn(&EvalRow) -> f64| -> Vec<f64> {
        rs.iter().filter_map(|r| r.evals.last().map(f)).collect()
    };
    for (m, rs) in &groups {
        let br: Vec<_> = rs.iter().filter_map(|r| best_return(&r.evals)).collect();
        writeln!(
            md,
            "| {m} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            regimes_of(rs.iter().copied()).join(", "),
            iqm_cell(&finals(rs, |e| e.mean_return), 4),
            iqm_cell(&finals(rs, |e| e.success_rate), 2),
            iqm_cell(&br.iter().map(|p| p.value).collect::<Vec<_>>(), 4),
            iqm_cell(&br.iter().map(|p| p.train_s).collect::<Vec<_>>(), 1),
            iqm_cell(
                &br.iter().map(|p| p.env_steps as f64).collect::<Vec<_>>(),
                0
            ),
        )?;
    }
    if groups.len() > 1 {
        writeln!(md, "\nProbability of improvement P(row > column) of the final mean return on the target task, over pairs of seeds (ties ½), with its 95% bootstrap interval:\n")?;
        let names: Vec<&str> = groups.iter().map(|(m, _)| m.as_str()).collect();
        writeln!(md, "| P(row > column) | {} |", names.join(" | "))?;
        writeln!(md, "| --- |{}", " --- |".repeat(names.len()))?;
        for (m, rs) in &groups {
            let x = finals(rs, |e| e.mean_return);
            let cells: Vec<String> = groups
                .iter()
                .map(|(other, os)| {
                    if other == m {
                        return "–".into();
                    }
                    let y = finals(os, |e| e.mean_return);
                    if x.is_empty() || y.is_empty() {
                        return "n/a".into();
                    }
                    probability_of_improvement_ci(&x, &y, BOOTSTRAP_REPS, BOOTSTRAP_SEED).display(2)
                })
                .collect();
            writeln!(md, "| {m} | {} |", cells.join(" | "))?;
        }
    }
    writeln!(
        md,
        "\nThe tables below give mean ± 95% CI (Student t) as a second view.\n"
    )?;

    writeln!(md, "## RQ1: cost to reach convergence\n")?;
    writeln!(md, "Convergence points (SPEC §5): the evaluation with the highest mean return and the one with the lowest mean fraction of Tmax, on the target task. Cost = cumulative training seconds (sampling + updates, evaluation excluded; in the run's cost regime, so compare seconds only within one regime) and environment steps until then.\n")?;
    writeln!(md, "| method | seeds | cost regime | train s to best return | env steps to best return | train s to min frac Tmax | env steps to min frac Tmax | total train s |")?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |")?;
    for (m, rs) in &groups {
        let br: Vec<_> = rs.iter().filter_map(|r| best_return(&r.evals)).collect();
        let bf: Vec<_> = rs.iter().filter_map(|r| best_frac_tmax(&r.evals)).collect();
        let total: Vec<f64> = rs
            .iter()
            .filter_map(|r| r.iterations.last().map(|l| l.cum_train_s))
            .collect();
        writeln!(
            md,
            "| {m} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            regimes_of(rs.iter().copied()).join(", "),
            ci_cell(&br.iter().map(|p| p.train_s).collect::<Vec<_>>(), 1),
            ci_cell(
                &br.iter().map(|p| p.env_steps as f64).collect::<Vec<_>>(),
                0
            ),
            ci_cell(&bf.iter().map(|p| p.train_s).collect::<Vec<_>>(), 1),
            ci_cell(
                &bf.iter().map(|p| p.env_steps as f64).collect::<Vec<_>>(),
                0
            ),
            ci_cell(&total, 1),
        )?;
    }
    equal_cost_section(&mut md, &groups)?;
    vision_section(&mut md, &groups)?;
    let dirs: Vec<(String, Vec<&Path>)> = groups
        .iter()
        .map(|(m, rs)| (m.clone(), rs.iter().map(|r| r.dir.as_path()).collect()))
        .collect();
    md.push_str(&crate::report_heldout::sections(dir, &dirs)?);
    behaviour_section(&mut md, dir, &groups, &footer)?;
    writeln!(md, "\n## RQ2: converged quality on the target task\n")?;
    writeln!(md, "| method | seeds | best mean return | frac Tmax at best return | min mean frac Tmax | final mean return | final frac Tmax | final success rate |")?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |")?;
    for (m, rs) in &groups {
        let br: Vec<_> = rs.iter().filter_map(|r| best_return(&r.evals)).collect();
        let bf: Vec<_> = rs.iter().filter_map(|r| best_frac_tmax(&r.evals)).collect();
        let last: Vec<&EvalRow> = rs.iter().filter_map(|r| r.evals.last()).collect();
        writeln!(
            md,
            "| {m} | {} | {} | {} | {} | {} | {} | {} |",
            rs.len(),
            ci_cell(&br.iter().map(|p| p.value).collect::<Vec<_>>(), 4),
            ci_cell(&br.iter().map(|p| p.other).collect::<Vec<_>>(), 3),
            ci_cell(&bf.iter().map(|p| p.value).collect::<Vec<_>>(), 3),
            ci_cell(&last.iter().map(|e| e.mean_return).collect::<Vec<_>>(), 4),
            ci_cell(
                &last.iter().map(|e| e.mean_frac_tmax).collect::<Vec<_>>(),
                3
            ),
            ci_cell(&last.iter().map(|e| e.success_rate).collect::<Vec<_>>(), 2),
        )?;
    }

    writeln!(md, "\n## Runs\n")?;
    writeln!(md, "| run | method | seed | iterations | env steps | train s | eval s | best return (iteration) | min frac Tmax (iteration) |")?;
    writeln!(
        md,
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )?;
    for (m, rs) in &groups {
        for r in rs {
            let name = r
                .dir
                .strip_prefix(dir)
                .unwrap_or(&r.dir)
                .display()
                .to_string();
            let last = r.iterations.last();
            let br = best_return(&r.evals);
            let bf = best_frac_tmax(&r.evals);
            writeln!(
                md,
                "| {name} | {m} | {} | {} | {} | {:.1} | {:.1} | {} | {} |",
                r.seed,
                last.map_or(0, |l| l.iteration),
                last.map_or(0, |l| l.cum_steps),
                last.map_or(0.0, |l| l.cum_train_s),
                r.evals.iter().map(|e| e.eval_s).sum::<f64>(),
                br.map_or("n/a".into(), |p| format!(
                    "{:.4} ({})",
                    p.value, p.iteration
                )),
                bf.map_or("n/a".into(), |p| format!(
                    "{:.3} ({})",
                    p.value, p.iteration
                )),
            )?;
        }
    }

    writeln!(md, "\n## Measured sampling cost per step\n")?;
    writeln!(md, "Rollout seconds (simulation, rendering, policy inference) per environment step, as the teacher saw them: mean over its observations of the task, all seeds.\n")?;
    writeln!(md, "| method | task | observations | ms per step |")?;
    writeln!(md, "| --- | --- | --- | --- |")?;
    for (m, rs) in &groups {
        let mut per: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
        for r in rs {
            for t in &r.teacher {
                per.entry(t.task).or_default().push(t.cost_per_step * 1e3);
            }
        }
        for (task, v) in per {
            let label = rs[0].task_label(task);
            writeln!(md, "| {m} | {label} | {} | {} |", v.len(), ci_cell(&v, 4))?;
        }
    }

    // Figures. Seconds of two cost regimes do not share an axis: one set per regime.
    let regimes = regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied()));
    let mut figures_md = String::new();
    for regime in &regimes {
        let suffix = if regimes.len() > 1 {
            format!("_{regime}")
        } else {
            String::new()
        };
        let in_regime = in_regime(&groups, regime);
        seconds_figures(dir, &in_regime, regime, &suffix, &footer, &mut figures_md)?;
    }
    let curves: Vec<Curve> = same_on_the_steps_axis(&groups)
        .iter()
        .map(|(label, rs)| iqm_band(label, rs, ENV_STEPS, |e| e.mean_return))
        .collect();
    plots::line_with_bands(
        &dir.join("eval_return_iqm_steps.png"),
        "Target task: IQM of the evaluation mean return vs env steps (95% bootstrap band)",
        "cumulative environment steps (every cost regime)",
        "mean episodic return (IQM over seeds)",
        &footer,
        &curves,
    )?;
    let stacks: Vec<Stack> = groups.iter().map(|(m, rs)| teacher_stack(m, rs)).collect();
    plots::stacked_areas(
        &dir.join("teacher_probs.png"),
        "Teacher task probabilities per iteration",
        &footer,
        &stacks,
    )?;
    let scatters: Vec<Scatter> = groups.iter().map(|(m, rs)| cost_scatter(m, rs)).collect();
    plots::scatter_panels(
        &dir.join("cost_per_step.png"),
        "Measured sampling cost per step by task",
        "outer iteration",
        "seconds per env step",
        &footer,
        &scatters,
    )?;
    writeln!(md, "\n## Figures\n")?;
    md.push_str(&figures_md);
    writeln!(
        md,
        "![sample efficiency on the env-steps axis](eval_return_iqm_steps.png)\n"
    )?;
    writeln!(md, "![teacher probabilities](teacher_probs.png)\n")?;
    writeln!(md, "![cost per step](cost_per_step.png)\n")?;

    let mut gen_md = String::new();
    let heats: Vec<Heat> = groups
        .iter()
        .filter_map(|(m, rs)| generalisation_heat(m, rs, &mut gen_md))
        .collect();
    if !heats.is_empty() {
        plots::heatmaps(
            &dir.join("generalisation.png"),
            "Generalisation: checkpoint evaluated on every task, mean return",
            &footer,
            &heats,
        )?;
        writeln!(md, "## Generalisation matrix\n")?;
        writeln!(md, "Written by `ficl eval` into each run's `generalisation.csv`: the checkpoint's deterministic policy on every difficulty × fidelity, mean over seeds.")?;
        md.push_str(&gen_md);
        writeln!(md, "\n![generalisation](generalisation.png)\n")?;
    }
    let path = dir.join("report.md");
    crate::run_dir::write_atomic(&path, md.as_bytes())?;
    Ok(path)
}

/// `groups` with those whose runs evaluate identically on the env-steps axis (a cost-blind
/// method and its re-costed copies) merged into one, labelled `a = b`: one curve, not two
/// drawn over each other.
fn same_on_the_steps_axis<'a>(
    groups: &[(String, Vec<&'a RunData>)],
) -> Vec<(String, Vec<&'a RunData>)> {
    let key = |rs: &[&RunData]| -> Vec<(u64, Vec<(u64, u64)>)> {
        rs.iter()
            .map(|r| {
                let evals = r
                    .evals
                    .iter()
                    .map(|e| (e.cum_steps, e.mean_return.to_bits()));
                (r.seed, evals.collect())
            })
            .collect()
    };
    let mut out: Vec<(String, Vec<&RunData>)> = Vec::new();
    let mut keys = Vec::new();
    for (m, rs) in groups {
        let k = key(rs);
        match keys.iter().position(|other| *other == k) {
            Some(i) => {
                let label: &mut String = &mut out[i].0;
                label.push_str(" = ");
                label.push_str(m);
            }
            None => {
                keys.push(k);
                out.push((m.clone(), rs.clone()));
            }
        }
    }
    out
}

/// RQ1 read off the sample-efficiency curves: within each cost regime, every method's
/// target-task return at the same training seconds — half and all of the seconds at which the
/// regime's shortest run evaluated last (every run's curve reaches that far).
fn equal_cost_section(md: &mut String, groups: &[(String, Vec<&RunData>)]) -> Result<()> {
    writeln!(md, "\n### RQ1 at equal cost\n")?;
    writeln!(md, "The target-task evaluation return of every run, interpolated at the same cumulative training seconds within a cost regime: *c* = the last evaluation of the regime's shortest run, and *c*/2. IQM over seeds [95% bootstrap interval]. A method that reaches a good policy at lower cost has the higher return here.\n")?;
    writeln!(
        md,
        "| method | seeds | cost regime | c (train s) | return at c/2 | return at c |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- |")?;
    for regime in regimes_of(groups.iter().flat_map(|(_, rs)| rs.iter().copied())) {
        let returns: Vec<(String, Vec<Series>)> = in_regime(groups, &regime)
            .into_iter()
            .map(|(m, rs)| (m, eval_series(&rs, TRAIN_SECONDS, |e| e.mean_return)))
            .filter(|(_, series)| !series.is_empty())
            .collect();
        let c = returns
            .iter()
            .flat_map(|(_, series)| series.iter().map(|s| s[s.len() - 1].0))
            .fold(f64::INFINITY, f64::min);
        if !c.is_finite() {
            continue;
        }
        for (m, series) in &returns {
            let at = |x: f64| -> Vec<f64> { series.iter().map(|s| interpolate(s, x)).collect() };
            writeln!(
                md,
                "| {m} | {} | {regime} | {c:.1} | {} | {} |",
                series.len(),
                iqm_cell(&at(c / 2.0), 4),
                iqm_cell(&at(c), 4),
            )?;
        }
    }
    Ok(())
}

/// The distinct cost regimes of `runs`, in their order.
fn regimes_of<'a>(runs: impl IntoIterator<Item = &'a RunData>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in runs {
        if !out.contains(&r.regime) {
            out.push(r.regime.clone());
        }
    }
    out
}

/// `groups` restricted to the runs of one cost `regime`, leaving out methods with none.
fn in_regime<'a>(
    groups: &[(String, Vec<&'a RunData>)],
    regime: &str,
) -> Vec<(String, Vec<&'a RunData>)> {
    groups
        .iter()
        .map(|(m, rs)| {
            let rs: Vec<&RunData> = rs.iter().copied().filter(|r| r.regime == regime).collect();
            (m.clone(), rs)
        })
        .filter(|(_, rs)| !rs.is_empty())
        .collect()
}

/// The figures on the training-seconds axis for the methods of one cost `regime`
/// (`groups` holds only its runs), written as `<figure><suffix>.png` and linked in `md`.
fn seconds_figures(
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
    regime: &str,
    suffix: &str,
    footer: &[String],
    md: &mut String,
) -> Result<()> {
    let axis = format!("cumulative training seconds (sampling + updates, {regime} costs)");
    let iqm_curves: Vec<Curve> = groups
        .iter()
        .map(|(m, rs)| iqm_band(m, rs, TRAIN_SECONDS, |e| e.mean_return))
        .collect();
    let mean_curves: Vec<Curve> = groups
        .iter()
        .map(|(m, rs)| band(m, rs, |e| e.mean_return))
        .collect();
    let frac_curves: Vec<Curve> = groups
        .iter()
        .map(|(m, rs)| band(m, rs, |e| e.mean_frac_tmax))
        .collect();
    let figures = [
        (
            "eval_return_iqm",
            format!("Target task, {regime} costs: IQM of the evaluation mean return (95% bootstrap band)"),
            "mean episodic return (IQM over seeds)",
            iqm_curves,
            "sample efficiency: IQM of the evaluation return",
        ),
        (
            "eval_return",
            format!("Target task, {regime} costs: evaluation mean return (mean, 95% CI; dots: runs)"),
            "mean episodic return",
            mean_curves,
            "evaluation return",
        ),
        (
            "frac_tmax",
            format!("Target task, {regime} costs: mean fraction of Tmax (lower is better)"),
            "mean fraction of Tmax",
            frac_curves,
            "fraction of Tmax",
        ),
    ];
    for (stem, title, y_label, curves, alt) in figures {
        let file = format!("{stem}{suffix}.png");
        plots::line_with_bands(&dir.join(&file), &title, &axis, y_label, footer, &curves)?;
        writeln!(md, "![{alt}, {regime} costs]({file})\n")?;
    }
    Ok(())
}

/// The teacher's probabilities after each iteration (after its last observation), as
/// (iteration, p).
fn probabilities_by_iteration(run: &RunData) -> Vec<(u64, &[f64])> {
    let mut out: Vec<(u64, &[f64])> = Vec::new();
    for t in &run.teacher {
        match out.last_mut() {
            Some(last) if last.0 == t.iteration => last.1 = &t.p,
            _ => out.push((t.iteration, &t.p)),
        }
    }
    out
}

/// "Is the camera used?" (SPEC §8.5): per method and checkpoint, the target-task return with
/// the camera, with it blanked, and their difference per seed, as IQM with bootstrap intervals.
/// Nothing when no run has a `vision.csv`.
fn vision_section(md: &mut String, groups: &[(String, Vec<&RunData>)]) -> Result<()> {
    if groups
        .iter()
        .all(|(_, rs)| rs.iter().all(|r| r.vision.is_empty()))
    {
        return Ok(());
    }
    writeln!(md, "\n## Is the camera used? Vision reliance\n")?;
    writeln!(md, "Each run's best-return and final policies on the target task with the camera and with it blanked (every image one sky colour), on the same episodes (`ficl eval --blank-camera`, `vision.csv`). *Reliance* = return with camera − return blanked, per seed. IQM over seeds with 95% bootstrap intervals. A reliance near 0 means the policy does not use the image, and then fidelity cannot matter to what it learnt.\n")?;
    writeln!(
        md,
        "| method | checkpoint | seeds | return, camera | return, blank | reliance |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- |")?;
    for (m, rs) in groups {
        for checkpoint in ["best_return", "last"] {
            let of = |r: &RunData, camera: &str| {
                r.vision
                    .iter()
                    .find(|v| v.checkpoint == checkpoint && v.camera == camera)
                    .map(|v| v.mean_return)
            };
            let pairs: Vec<(f64, f64)> = rs
                .iter()
                .filter_map(|r| Some((of(r, "on")?, of(r, "blank")?)))
                .collect();
            if pairs.is_empty() {
                continue;
            }
            let on: Vec<f64> = pairs.iter().map(|p| p.0).collect();
            let blank: Vec<f64> = pairs.iter().map(|p| p.1).collect();
            let reliance: Vec<f64> = pairs.iter().map(|p| p.0 - p.1).collect();
            writeln!(
                md,
                "| {m} | {checkpoint} | {} | {} | {} | {} |",
                pairs.len(),
                iqm_cell(&on, 4),
                iqm_cell(&blank, 4),
                iqm_cell(&reliance, 4)
            )?;
        }
    }
    Ok(())
}

/// Which cells (method × seed) of the comparison `manifest` have finished: unfinished runs of
/// its methods are taken out of `runs` (a half-done comparison reports what has finished), and
/// the section listing what has not is returned (empty when every cell has finished).
fn completeness(manifest: &CompareManifest, runs: &mut Vec<RunData>) -> String {
    let mut unfinished: Vec<String> = Vec::new();
    runs.retain(|r| {
        let keep = r.finished || !manifest.methods.contains(&r.method);
        if !keep {
            unfinished.push(format!("{} seed {}", r.method, r.seed));
        }
        keep
    });
    let mut missing: Vec<String> = Vec::new();
    let mut total = 0;
    for m in &manifest.methods {
        for &seed in &manifest.seeds {
            total += 1;
            let done = runs.iter().any(|r| &r.method == m && r.seed == seed);
            let cell = format!("{m} seed {seed}");
            if !done && !unfinished.contains(&cell) {
                missing.push(cell);
            }
        }
    }
    if unfinished.is_empty() && missing.is_empty() {
        return String::new();
    }
    let finished = total - unfinished.len() - missing.len();
    let mut md = format!(
        "## Completeness\n\n**{finished} of {total} cells (methods × seeds) have finished**; the tables and figures below use those only.\n\n"
    );
    if !unfinished.is_empty() {
        md.push_str(&format!(
            "- started, not finished (running, interrupted or failed): {}\n",
            unfinished.join(", ")
        ));
    }
    if !missing.is_empty() {
        md.push_str(&format!("- not started: {}\n", missing.join(", ")));
    }
    md.push('\n');
    md
}

/// "Where do the best runs fly?": a top-down map of each method's best run (highest best
/// evaluation return among its seeds) on its `trajectories.csv` episodes, as
/// `trajectories.png`. Nothing when no run has trajectories.
fn behaviour_section(
    md: &mut String,
    dir: &Path,
    groups: &[(String, Vec<&RunData>)],
    footer: &[String],
) -> Result<()> {
    let mut panels = Vec::new();
    for (m, rs) in groups {
        let best = rs
            .iter()
            .filter(|r| !r.trajectories.is_empty())
            .filter_map(|r| Some((r, best_return(&r.evals)?.value)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((run, value)) = best else { continue };
        let episodes = episode_paths(&run.trajectories)
            .into_iter()
            .map(|p| MapEpisode {
                points: p.points.iter().map(|q| (q[0], q[1])).collect(),
                goal: (p.goal[0], p.goal[1]),
                target: (p.target[0], p.target[1]),
            })
            .collect();
        panels.push(MapPanel {
            label: format!("{m}, seed {} (best return {value:.3})", run.seed),
            episodes,
            goal_radius: run.goal_radius,
        });
    }
    if panels.is_empty() {
        return Ok(());
    }
    map_panels(
        &dir.join("trajectories.png"),
        "Target task from above: evaluation episodes of each method's best run",
        footer,
        &panels,
    )?;
    writeln!(md, "\n## Behaviour: where the best runs fly\n")?;
    writeln!(md, "Each method's run with the highest best evaluation return, its `best_return` policy on the first {} episodes of the vision-reliance evaluation (camera on, `trajectories.csv`): the path of each episode from the start (triangle), the true goal with its {} m radius (red) and the target the agent is told, goal + offset (cross). The agent sees the offset target and its camera; a path that bends from the cross to the circle is the camera at work.\n", TRAJECTORY_EPISODES, panels[0].goal_radius)?;
    writeln!(md, "![trajectories](trajectories.png)\n")?;
    Ok(())
}

/// Mean teacher probabilities per iteration index over a method's seeds (`teacher.csv`).
fn teacher_stack(method: &str, runs: &[&RunData]) -> Stack {
    let per_run: Vec<Vec<(u64, &[f64])>> =
        runs.iter().map(|r| probabilities_by_iteration(r)).collect();
    let n_iter = per_run.iter().map(Vec::len).min().unwrap_or(0);
    let n_tasks = per_run
        .first()
        .and_then(|r| r.first())
        .map_or(0, |(_, p)| p.len());
    let mut stack = Stack {
        label: method.to_string(),
        ..Stack::default()
    };
    for k in 0..n_tasks {
        let label = runs[0].task_label(k);
        let heights = (0..n_iter)
            .map(|j| {
                per_run
                    .iter()
                    .map(|r| r[j].1.get(k).copied().unwrap_or(0.0))
                    .sum::<f64>()
                    / runs.len() as f64
            })
            .collect();
        stack.layers.push((label, heights));
    }
    stack.x = (0..n_iter).map(|j| per_run[0][j].0 as f64).collect();
    stack
}

fn cost_scatter(method: &str, runs: &[&RunData]) -> Scatter {
    let mut per: BTreeMap<usize, Vec<(f64, f64)>> = BTreeMap::new();
    for r in runs {
        for t in &r.teacher {
            per.entry(t.task)
                .or_default()
                .push((t.iteration as f64, t.cost_per_step));
        }
    }
    Scatter {
        label: method.to_string(),
        series: per
            .into_iter()
            .map(|(t, pts)| (runs[0].task_label(t), pts))
            .collect(),
    }
}

/// The generalisation matrix of a method (mean over seeds), also as a markdown table.
fn generalisation_heat(method: &str, runs: &[&RunData], md: &mut String) -> Option<Heat> {
    let rows: Vec<&GenRow> = runs.iter().flat_map(|r| r.generalisation.iter()).collect();
    if rows.is_empty() {
        return None;
    }
    let mut diffs: Vec<String> = Vec::new();
    let mut fids: Vec<String> = Vec::new();
    for r in &rows {
        if !diffs.contains(&r.difficulty) {
            diffs.push(r.difficulty.clone());
        }
        if !fids.contains(&r.fidelity) {
            fids.push(r.fidelity.clone());
        }
    }
    let cell = |d: &str, f: &str, get: fn(&GenRow) -> f64| -> Vec<f64> {
        rows.iter()
            .filter(|r| r.difficulty == d && r.fidelity == f)
            .map(|r| get(r))
            .collect()
    };
    let _ = writeln!(
        md,
        "\n### {method} (checkpoint {}, n={})\n",
        rows[0].checkpoint,
        runs.len()
    );
    let _ = writeln!(
        md,
        "Mean return (mean fraction of Tmax) per difficulty × fidelity.\n"
    );
    let _ = writeln!(md, "| difficulty | {} |", fids.join(" | "));
    let _ = writeln!(md, "| --- |{}", " --- |".repeat(fids.len()));
    let mut values = Vec::new();
    for d in &diffs {
        let mut line = format!("| {d} |");
        let mut vrow = Vec::new();
        for f in &fids {
            let ret = MeanCi::of(&cell(d, f, |r| r.mean_return));
            let frac = MeanCi::of(&cell(d, f, |r| r.mean_frac_tmax));
            vrow.push(ret.map(|m| m.mean));
            let _ = write!(
                line,
                " {} ({}) |",
                ret.map_or("n/a".into(), |m| m.display(4)),
                frac.map_or("n/a".into(), |m| format!("{:.3}", m.mean))
            );
        }
        let _ = writeln!(md, "{line}");
        values.push(vrow);
    }
    Some(Heat {
        label: method.to_string(),
        rows: diffs,
        cols: fids,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{eval_columns, iteration_columns, CsvSink};

    /// A synthetic run directory: `final_ret` reached linearly over 4 evaluations.
    fn fake_run(
        root: &Path,
        method: &str,
        seed: u64,
        final_ret: f64,
        secs_per_iter: f64,
    ) -> PathBuf {
        let dir = root.join(format!("{method}__smoke__seed{seed}__20260101T000000Z"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join(CONFIG_FILE),
            format!("[run]\nmethod = \"{method}\"\nseed = {seed}\n[curriculum]\ndifficulties = [\"near\", \"far\"]\nfidelities = [\"LF\", \"HF\"]\n"),
        )
        .unwrap();
        let mut it = CsvSink::create(&dir.join(ITERATIONS_FILE), &iteration_columns(4)).unwrap();
        let mut ev = CsvSink::create(&dir.join(EVAL_FILE), &eval_columns()).unwrap();
        for i in 0..=6u64 {
            let t = secs_per_iter * i as f64;
            if i > 0 {
                let mut row = crate::metrics::tests::iter_row(i, (i % 4) as usize, 4);
                row.cum_train_s = t;
                row.cost_per_step = 0.001 * (1 + i % 4) as f64;
                it.write_iteration(&row).unwrap();
            }
            if i % 2 == 0 {
                let mut e = crate::summary::tests::eval(
                    i,
                    final_ret * i as f64 / 6.0,
                    1.0 - 0.1 * i as f64,
                );
                e.cum_train_s = t;
                ev.write_eval(&e).unwrap();
            }
        }
        dir
    }

    #[test]
    fn interpolation_by_hand() {
        let pts = [(0.0, 0.0), (2.0, 1.0), (4.0, 5.0)];
        assert_eq!(interpolate(&pts, 1.0), 0.5);
        assert_eq!(interpolate(&pts, 3.0), 3.0);
        assert_eq!(interpolate(&pts, 9.0), 5.0);
        assert_eq!(interpolate(&pts, -1.0), 0.0);
        assert!(interpolate(&[], 1.0).is_nan());
    }

    #[test]
    fn report_from_synthetic_runs_has_tables_and_figures() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("cmp");
        // ficl: best returns 0.6 and 0.8 at iteration 6 (train s 6 and 12): mean 0.7,
        // CI half width t(1) * s / √2 = 12.7062 * 0.141421 / 1.414214 = 1.27062.
        fake_run(&root.join("runs"), "ficl", 1, 0.6, 1.0);
        fake_run(&root.join("runs"), "ficl", 2, 0.8, 2.0);
        fake_run(&root.join("runs"), "hf-noncl", 1, 0.2, 3.0);
        let report = build_report(&root, &["hf-noncl".to_string()]).unwrap();
        let md = std::fs::read_to_string(report).unwrap();
        assert!(md.contains("| ficl | 2 | measured | 9.0 ± 38.1 |"), "{md}");
        assert!(md.contains("| ficl | 2 | 0.7000 ± 1.2706 |"), "{md}");
        assert!(md.contains("| hf-noncl | 1 | 0.2000 |"), "{md}");
        // Headline: IQM of two final returns (0.6, 0.8) is their mean; resamples span both.
        assert!(
            md.contains("| ficl | 2 | measured | 0.7000 [0.6000, 0.8000] |"),
            "{md}"
        );
        assert!(md.contains("| P(row > column) | hf-noncl | ficl |"), "{md}");
        // Equal cost c = 6 s (ficl seed 1's last evaluation): seed 1 returns 0.3 at 3 s and 0.6
        // at 6 s, seed 2 (0.8 at 12 s) 0.2 and 0.4; hf-noncl (0.2 at 18 s) 1/30 and 1/15.
        assert!(
            md.contains(
                "| ficl | 2 | measured | 6.0 | 0.2500 [0.2000, 0.3000] | 0.5000 [0.4000, 0.6000] |"
            ),
            "{md}"
        );
        assert!(
            md.contains("| hf-noncl | 1 | measured | 6.0 | 0.0333 [0.0333, 0.0333] | 0.0667 [0.0667, 0.0667] |"),
            "{md}"
        );
        assert!(md.contains("| ficl | 1.00 [1.00, 1.00] | – |"), "{md}");
        assert!(md.contains("| hf-noncl | – | 0.00 [0.00, 0.00] |"), "{md}");
        let noncl = md.find("| hf-noncl | 1 | measured").unwrap();
        assert!(
            noncl < md.find("| ficl | 2 | measured").unwrap(),
            "order given first"
        );
        assert!(
            md.contains("| ficl | far/LF | "),
            "cost table names tasks: {md}"
        );
        for f in [
            "eval_return.png",
            "eval_return_iqm.png",
            "eval_return_iqm_steps.png",
            "frac_tmax.png",
            "teacher_probs.png",
            "cost_per_step.png",
        ] {
            assert!(root.join(f).is_file(), "{f}");
        }
        assert!(!root.join("generalisation.png").exists());
    }

    #[test]
    fn each_cost_regime_gets_its_own_seconds_figures() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("cmp");
        fake_run(&root, "ficl-measured", 1, 0.6, 1.0);
        let thesis = fake_run(&root, "ficl-thesis", 1, 0.5, 100.0);
        let cfg = std::fs::read_to_string(thesis.join(CONFIG_FILE)).unwrap();
        let cfg = cfg.replace("[run]\n", "[run]\ncost_regime = \"thesis\"\n");
        std::fs::write(thesis.join(CONFIG_FILE), cfg).unwrap();
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        assert!(md.contains("| ficl-thesis | 1 | thesis | "), "{md}");
        // Equal cost: the measured run's last evaluation is at 6 s, where it returns 0.6 (0.3
        // at 3 s); the thesis run's is at 600 s, where it returns 0.5 (0.25 at 300 s).
        assert!(
            md.contains("| ficl-measured | 1 | measured | 6.0 | 0.3000 [0.3000, 0.3000] | 0.6000 [0.6000, 0.6000] |"),
            "{md}"
        );
        assert!(
            md.contains("| ficl-thesis | 1 | thesis | 600.0 | 0.2500 [0.2500, 0.2500] | 0.5000 [0.5000, 0.5000] |"),
            "{md}"
        );
        assert!(md.contains("| ficl-measured | 1 | measured | "), "{md}");
        for f in [
            "eval_return_iqm_measured.png",
            "eval_return_iqm_thesis.png",
            "eval_return_thesis.png",
            "frac_tmax_measured.png",
            "eval_return_iqm_steps.png",
        ] {
            assert!(root.join(f).is_file(), "{f}");
            assert!(md.contains(&format!("({f})")), "{f} linked: {md}");
        }
        assert!(!root.join("eval_return_iqm.png").exists());
    }

    #[test]
    fn runs_identical_on_the_steps_axis_become_one_curve() {
        let dir = tempfile::tempdir().unwrap();
        let a = RunData::load(&fake_run(dir.path(), "hf-noncl-measured", 1, 0.6, 1.0)).unwrap();
        let b = RunData::load(&fake_run(dir.path(), "hf-noncl-thesis", 1, 0.6, 9.0)).unwrap();
        let c = RunData::load(&fake_run(dir.path(), "ficl", 1, 0.5, 1.0)).unwrap();
        let groups = vec![
            ("hf-noncl-measured".to_string(), vec![&a]),
            ("ficl".to_string(), vec![&c]),
            ("hf-noncl-thesis".to_string(), vec![&b]),
        ];
        let merged = same_on_the_steps_axis(&groups);
        let labels: Vec<&str> = merged.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(labels, ["hf-noncl-measured = hf-noncl-thesis", "ficl"]);
    }

    #[test]
    fn band_averages_interpolated_seeds() {
        let dir = tempfile::tempdir().unwrap();
        let a = RunData::load(&fake_run(dir.path(), "ficl", 1, 0.6, 1.0)).unwrap();
        let b = RunData::load(&fake_run(dir.path(), "ficl", 2, 0.8, 2.0)).unwrap();
        let c = band("ficl", &[&a, &b], |e| e.mean_return);
        // Grid ends at the shorter run's last eval (6 s); there a = 0.6, b(6 s) = 0.4. The grid
        // holds every evaluation time: a's 2 s evaluation (0.2) with b(2 s) = 0.1333.
        let k = c.x.iter().position(|&x| x == 2.0).unwrap();
        assert!((c.mean[k] - (0.2 + 0.8 / 6.0) / 2.0).abs() < 1e-12);
        assert_eq!(*c.x.last().unwrap(), 6.0);
        assert!((c.mean.last().unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(c.label, "ficl (n=2)");
    }

    #[test]
    fn generalisation_rows_become_a_table_and_a_heatmap() {
        let dir = tempfile::tempdir().unwrap();
        let run = fake_run(dir.path(), "ficl", 1, 0.5, 1.0);
        let row = |d: &str, f: &str, task: usize, ret: f64| GenRow {
            checkpoint: "best_return".into(),
            task,
            difficulty: d.into(),
            fidelity: f.into(),
            episodes: 4,
            mean_return: ret,
            std_return: 0.0,
            mean_frac_tmax: 0.5,
            success_rate: 0.25,
        };
        let rows = [
            row("near", "LF", 0, 0.1),
            row("far", "LF", 1, 0.2),
            row("near", "HF", 2, 0.3),
        ];
        crate::metrics::write_generalisation(&run.join(GENERALISATION_FILE), &rows).unwrap();
        let md = std::fs::read_to_string(build_report(dir.path(), &[]).unwrap()).unwrap();
        assert!(md.contains("## Generalisation matrix"), "{md}");
        assert!(md.contains("| difficulty | LF | HF |"), "{md}");
        assert!(
            md.contains("| near | 0.1000 (0.500) | 0.3000 (0.500) |"),
            "{md}"
        );
        assert!(md.contains("| far | 0.2000 (0.500) | n/a (n/a) |"), "{md}");
        assert!(dir.path().join("generalisation.png").is_file());
    }

    #[test]
    fn empty_folder_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = build_report(dir.path(), &[]).unwrap_err().to_string();
        assert!(err.contains("no run directories"), "{err}");
    }
}

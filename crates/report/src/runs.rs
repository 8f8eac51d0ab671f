//! The report's input: each run directory loaded into a [`RunData`] (config, CSVs, optional
//! post-run files), runs grouped by method and by cost regime, and which cells of a
//! comparison have finished.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use ficl_run_dir::layout::{
    CompareManifest, CONFIG_FILE, EVAL_FILE, GENERALISATION_FILE, ITERATIONS_FILE, SUMMARY_FILE,
    TASK_STEPS_FILE, TEACHER_FILE, TRAJECTORIES_FILE, VISION_FILE,
};
use ficl_run_dir::machine::Machine;
use ficl_run_dir::metrics::{
    read_evals, read_generalisation, read_iterations, read_task_steps, read_teacher, read_vision,
    EvalRow, GenRow, IterationRow, TaskStepsRow, TeacherRow, VisionRow,
};
use ficl_run_dir::migrate::LEGACY_GOAL_RADIUS;
use ficl_run_dir::summary::Summary;
use ficl_run_dir::trajectories::{read_trajectories, TrajectoryRow};

/// Everything the report needs from one run directory.
#[derive(Clone, Debug)]
pub struct RunData {
    pub dir: PathBuf,
    pub method: String,
    pub seed: u64,
    pub config_name: String,
    /// The cost regime its seconds are in (`run.cost_regime`): `measured`, `thesis`, or `fixed`
    /// (a custom cost table).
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
    /// Environment steps on the target task's fidelity (the frames rendered at it for
    /// training) up to each evaluation of `evals`; `None` where the logs cannot tell (the
    /// episode schedule over several fidelities records no steps per fidelity).
    pub target_frames: Option<Vec<f64>>,
    /// The decisions each iteration spent on each task (`task_steps.csv`, or `iterations.csv`
    /// where each iteration had one task); iterations whose split the logs do not say are left
    /// out.
    pub decisions: Vec<IterationDecisions>,
    /// Its summary says the budget was reached (not interrupted, not still running).
    pub finished: bool,
    pub machine: Option<Machine>,
}

/// One iteration's decisions per task id, and the training seconds spent by its end.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationDecisions {
    pub cum_train_s: f64,
    pub per_task: Vec<u64>,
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
        let mut cfg: toml::Table = toml::from_str(&text)
            .with_context(|| format!("while parsing {}", dir.join(CONFIG_FILE).display()))?;
        ficl_run_dir::migrate::migrate_legacy(&mut cfg)
            .with_context(|| format!("in {}", dir.join(CONFIG_FILE).display()))?;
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
        let regime = regime_name(run.and_then(|r| r.get("cost_regime")))
            .with_context(|| format!("in {}", dir.join(CONFIG_FILE).display()))?;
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
        let fidelities = names("fidelities");
        let target_fidelity = cfg
            .get("curriculum")
            .and_then(|c| c.get("target"))
            .and_then(|t| t.get("fidelity"))
            .and_then(|f| f.as_str())
            .map(str::to_string)
            .or_else(|| fidelities.last().cloned())
            .unwrap_or_default();
        let evals = read_evals(&dir.join(EVAL_FILE))?;
        let task_steps = if dir.join(TASK_STEPS_FILE).is_file() {
            read_task_steps(&dir.join(TASK_STEPS_FILE))?
        } else {
            Vec::new()
        };
        let n_difficulties = names("difficulties").len();
        let decisions =
            iteration_decisions(&iterations, &task_steps, n_difficulties * fidelities.len());
        let target_frames = frames_at_evals(&iterations, &evals, &fidelities, &target_fidelity)
            .or_else(|| {
                let target = fidelities.iter().position(|f| *f == target_fidelity)?;
                frames_from_task_steps(&task_steps, &evals, n_difficulties, target)
            });
        Ok(RunData {
            dir: dir.to_path_buf(),
            method,
            seed,
            config_name,
            regime,
            difficulties: names("difficulties"),
            fidelities,
            iterations,
            teacher,
            evals,
            target_frames,
            decisions,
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
                .unwrap_or(LEGACY_GOAL_RADIUS),
            finished: summary
                .as_ref()
                .is_some_and(|s| s.stop_reason.starts_with("budget")),
            machine: summary.map(|s| s.machine),
        })
    }
}

/// The name reports print for a run's `run.cost_regime` (the engine's `CostRegime::name`, read
/// from the TOML since the report knows no engine type; the engine's tests hold the two
/// together): `measured` (also when absent), `thesis`, or `fixed` for a cost table of its own.
pub fn regime_name(value: Option<&toml::Value>) -> Result<String> {
    match value {
        None => Ok("measured".into()),
        Some(toml::Value::String(s)) if s == "measured" || s == "thesis" => Ok(s.clone()),
        Some(toml::Value::Table(_)) => Ok("fixed".into()),
        Some(other) => {
            bail!("run.cost_regime = {other}: expected \"measured\", \"thesis\" or a cost table")
        }
    }
}

/// Steps on `target` fidelity up to each evaluation: every step on a one-fidelity curriculum,
/// else the steps of the iterations whose one task was at `target` (the thesis schedule);
/// `None` when an iteration mixed fidelities.
fn frames_at_evals(
    iterations: &[IterationRow],
    evals: &[EvalRow],
    fidelities: &[String],
    target: &str,
) -> Option<Vec<f64>> {
    if fidelities.len() == 1 {
        return Some(evals.iter().map(|e| e.cum_steps as f64).collect());
    }
    if iterations.iter().any(|r| !fidelities.contains(&r.fidelity)) {
        return None;
    }
    let mut out = Vec::with_capacity(evals.len());
    let (mut k, mut frames) = (0, 0u64);
    for e in evals {
        while k < iterations.len() && iterations[k].iteration <= e.iteration {
            if iterations[k].fidelity == target {
                frames += iterations[k].steps;
            }
            k += 1;
        }
        out.push(frames as f64);
    }
    Some(out)
}

/// Steps on fidelity index `target` up to each evaluation, from `task_steps.csv` (task id =
/// fidelity · `n_difficulties` + difficulty); `None` without rows for every iteration.
fn frames_from_task_steps(
    rows: &[TaskStepsRow],
    evals: &[EvalRow],
    n_difficulties: usize,
    target: usize,
) -> Option<Vec<f64>> {
    let last_eval = evals.last().map_or(0, |e| e.iteration);
    if n_difficulties == 0 || rows.len() < last_eval as usize {
        return None;
    }
    let mut out = Vec::with_capacity(evals.len());
    let (mut k, mut frames) = (0, 0u64);
    for e in evals {
        while k < rows.len() && rows[k].iteration <= e.iteration {
            frames += rows[k]
                .steps
                .iter()
                .enumerate()
                .filter(|(task, _)| task / n_difficulties == target)
                .map(|(_, s)| s)
                .sum::<u64>();
            k += 1;
        }
        out.push(frames as f64);
    }
    Some(out)
}

/// Decisions per task of each iteration: `task_steps.csv`'s rows where there are any, else each
/// single-task iteration of `iterations.csv`; `n_tasks` columns.
fn iteration_decisions(
    iterations: &[IterationRow],
    task_steps: &[TaskStepsRow],
    n_tasks: usize,
) -> Vec<IterationDecisions> {
    let seconds: BTreeMap<u64, f64> = iterations
        .iter()
        .map(|it| (it.iteration, it.cum_train_s))
        .collect();
    if !task_steps.is_empty() {
        return task_steps
            .iter()
            .filter_map(|row| {
                let mut per_task = row.steps.clone();
                per_task.resize(n_tasks.max(per_task.len()), 0);
                Some(IterationDecisions {
                    cum_train_s: *seconds.get(&row.iteration)?,
                    per_task,
                })
            })
            .collect();
    }
    iterations
        .iter()
        .filter_map(|it| {
            let task = it.task.filter(|&t| t < n_tasks)?;
            let mut per_task = vec![0; n_tasks];
            per_task[task] = it.steps;
            Some(IterationDecisions {
                cum_train_s: it.cum_train_s,
                per_task,
            })
        })
        .collect()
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
pub(crate) fn group<'a>(runs: &'a [RunData], order: &[String]) -> Vec<(String, Vec<&'a RunData>)> {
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

/// The distinct cost regimes of `runs`, in their order.
pub(crate) fn regimes_of<'a>(runs: impl IntoIterator<Item = &'a RunData>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in runs {
        if !out.contains(&r.regime) {
            out.push(r.regime.clone());
        }
    }
    out
}

/// `groups` restricted to the runs of one cost `regime`, leaving out methods with none.
pub(crate) fn in_regime<'a>(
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

/// Which cells (method × seed) of the comparison `manifest` have finished: unfinished runs of
/// its methods are taken out of `runs` (a half-done comparison reports what has finished), and
/// the section listing what has not is returned (empty when every cell has finished).
pub(crate) fn completeness(manifest: &CompareManifest, runs: &mut Vec<RunData>) -> String {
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

//! `ficl compare`: every method × seed of a compare config, then the report.
//!
//! Output layout:
//!
//! ```text
//! <out>/<compare.name>/
//!   compare.json            name, methods in order, seeds, source file, machine
//!   runs/<method>__<name>__seed<k>__<timestamp>/   one run directory each (see run_dir)
//!   report.md, *.png        the report (see report)
//! ```
//!
//! Runs are ordered seed-major (all methods with the first seed, then the next seed), so a
//! comparison stopped early still covers every method. `jobs = 1` (default) runs them one after
//! another — the only setting under which measured costs compare fairly, since parallel runs
//! share the cores; `jobs > 1` runs that many at once. With `resume`, a run whose summary says
//! its budget was reached is kept if its post-run files are there or its checkpoints can make
//! them; an interrupted one continues from `last` under its own `config.toml` (`crate::run::resume`:
//! a cell the compare config now resolves differently stops, naming the keys, unless
//! `accept_config_changes`); one that can do neither (an unfinished run
//! committed without checkpoints) is removed and starts again; missing ones start. `only`
//! restricts the runs to some methods (the rest wait for another call).

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

use anyhow::{bail, Context, Result};
use ficl_report::build_report;
use ficl_run_dir::layout::{
    write_atomic, CompareManifest, RunDir, CHECKPOINTS, CONFIG_FILE, GENERALISATION_FILE,
    HELDOUT_FILE, TRAJECTORIES_FILE, VISION_FILE,
};
use ficl_run_dir::lock::RunLock;
use ficl_run_dir::machine::Machine;
use ficl_run_dir::summary::Summary;
use indicatif::MultiProgress;

use crate::campaign::recost::{cost_blind, recost};
use crate::config::load::{load_compare, load_resolved};
use crate::config::{CostRegime, ExperimentConfig, ReportSection, SlurmSection};
use crate::eval::{generalisation, vision_reliance, TaskSelection};
use crate::run::resume::{config_differences, listed, resume_config, ResumeRequest};
use crate::run::runner::{run, RunOptions, Start};
use crate::run::scenario::build_run;

/// How `compare` is asked to run.
#[derive(Clone, Default)]
pub struct CompareOptions {
    /// Parent folder of the comparison folder.
    pub out: PathBuf,
    /// Replace the config's seed list: seeds `1..=n`.
    pub seeds: Option<usize>,
    /// Runs at once (≥ 1).
    pub jobs: usize,
    /// `--set` overrides applied to every method.
    pub sets: Vec<String>,
    /// Continue an existing comparison folder.
    pub resume: bool,
    /// On resume, continue started cells whose config the compare config now resolves
    /// differently (`crate::run::resume`); otherwise such a cell stops, naming the keys.
    pub accept_config_changes: bool,
    /// Run only these methods (labels); empty: all. The report still covers every method.
    pub only: Vec<String>,
    /// Run only this cell (an index into the seed-major cells after `only`), resuming or
    /// starting it, and write no report: one Slurm array task.
    pub job: Option<usize>,
    /// Run the sweep's confirmation round (`[sweep.confirm]`): its top variants of the finished
    /// first round on fresh seeds, in `<out>/<name>-confirm`.
    pub confirm: bool,
    pub run: RunOptions,
}

/// One cell of the comparison.
pub struct Job {
    pub method: String,
    pub seed: u64,
    pub config: ExperimentConfig,
}

/// A comparison's cells and what follows each run, resolved from its config and the options.
pub struct ComparePlan {
    pub name: String,
    /// `<out>/<name>`.
    pub dir: PathBuf,
    /// Every method label in config order (the report's order), `--only` notwithstanding.
    pub methods: Vec<String>,
    pub seeds: Vec<u64>,
    /// The cells to run, seed-major, after `--only`; `--job K` runs `jobs[K]`.
    pub jobs: Vec<Job>,
    pub slurm: SlurmSection,
    /// The report's declared thresholds (`[report]`), written into `compare.json`.
    pub report: ReportSection,
    /// Whether the methods are sweep variants; with the cap on wall hours, if any.
    pub sweep: bool,
    pub max_machine_hours: Option<f64>,
    post: PostRun,
}

/// Resolves `path` and `options` into the comparison's cells (nothing is written).
pub fn plan(path: &Path, options: &CompareOptions) -> Result<ComparePlan> {
    let mut setup = load_compare(path, &options.sets)?;
    let mut name = setup.config.compare.name.clone();
    let mut seeds: Vec<u64> = match options.seeds {
        Some(0) => bail!("--seeds must be >= 1"),
        Some(n) => (1..=n as u64).collect(),
        None => setup.config.compare.seeds.clone(),
    };
    if options.confirm {
        let Some(confirm) = setup.config.sweep.confirm.clone() else {
            bail!(
                "--confirm: {} has no [sweep.confirm] table (top, seeds)",
                path.display()
            );
        };
        let first = options.out.join(&name);
        let top = first_round_top(&first, &name, &setup, &seeds, confirm.top)?;
        setup.methods.retain(|(_, c)| top.contains(&c.run.method));
        // The report's order is the first round's ranking.
        setup
            .methods
            .sort_by_key(|(_, c)| top.iter().position(|t| t == &c.run.method));
        name = format!("{name}-confirm");
        seeds = confirm.seeds;
    }
    let methods: Vec<String> = setup
        .methods
        .iter()
        .map(|(_, c)| c.run.method.clone())
        .collect();
    if let Some(primary) = &setup.config.report.primary {
        let recost = &setup.config.compare.recost;
        let recosted = setup
            .methods
            .iter()
            .filter(|(_, c)| cost_blind(c))
            .flat_map(|(_, c)| recost.iter().map(|r| recost_label(&c.run.method, r)));
        let labels: Vec<String> = methods.iter().cloned().chain(recosted).collect();
        if !labels.contains(&primary.reference) {
            bail!(
                "report.primary.reference = {:?} is not a method of {} (methods and re-costed copies: {})",
                primary.reference,
                path.display(),
                labels.join(", ")
            );
        }
    }
    if let Some(unknown) = options.only.iter().find(|m| !methods.contains(m)) {
        bail!(
            "--only {unknown:?} is not a method of {} (methods: {})",
            path.display(),
            methods.join(", ")
        );
    }
    let mut jobs = Vec::new();
    for &seed in &seeds {
        for (_, cfg) in &setup.methods {
            if !options.only.is_empty() && !options.only.contains(&cfg.run.method) {
                continue;
            }
            let mut config = cfg.clone();
            config.run.seed = seed;
            jobs.push(Job {
                method: config.run.method.clone(),
                seed,
                config,
            });
        }
    }
    let post = PostRun {
        generalisation_episodes: setup.config.compare.generalisation_episodes as usize,
        generalisation_checkpoint: setup.config.compare.generalisation_checkpoint.clone(),
        vision_episodes: setup.config.compare.vision_episodes as usize,
        recost: setup.config.compare.recost.clone(),
    };
    Ok(ComparePlan {
        dir: options.out.join(&name),
        name,
        methods,
        seeds,
        jobs,
        slurm: setup.config.slurm.clone(),
        report: setup.config.report.clone(),
        sweep: !setup.config.sweep.is_empty(),
        max_machine_hours: setup.config.sweep.max_machine_hours,
        post,
    })
}

/// The `top` best variants of the sweep's first round in `first`, best first, ranked over the
/// cells finished with their held-out evaluation. A first round run by successive halving
/// leaves the weaker variants' later seeds unrun, so unfinished cells are listed on stderr, not
/// refused; a round with fewer than `top` variants ranked is.
fn first_round_top(
    first: &Path,
    name: &str,
    setup: &crate::config::load::CompareSetup,
    seeds: &[u64],
    top: usize,
) -> Result<Vec<String>> {
    let runs_dir = first.join("runs");
    let mut runs = Vec::new();
    let mut unfinished = Vec::new();
    for (_, cfg) in &setup.methods {
        let mut cells = Vec::new();
        for &seed in seeds {
            match existing_run(&runs_dir, &cfg.run.method, name, seed) {
                Some(d) if d.join(HELDOUT_FILE).is_file() => cells.push((seed, d)),
                _ => unfinished.push(format!("{} seed {seed}", cfg.run.method)),
            }
        }
        runs.push((cfg.run.method.clone(), cells));
    }
    let borrowed: Vec<(String, Vec<(u64, &Path)>)> = runs
        .iter()
        .map(|(m, cells)| {
            (
                m.clone(),
                cells.iter().map(|(s, d)| (*s, d.as_path())).collect(),
            )
        })
        .collect();
    let ranked = ficl_report::sections::ranking::rank(first, &borrowed)?;
    if ranked.len() < top {
        bail!(
            "--confirm needs {top} variants of the first round in {} with a finished cell (held-out evaluation included); {} have one (run it with --resume)",
            first.display(),
            ranked.len()
        );
    }
    if !unfinished.is_empty() {
        eprintln!(
            "--confirm: ranking the first round over its finished cells; unfinished: {}",
            unfinished.join(", ")
        );
    }
    Ok(ranked.into_iter().take(top).map(|r| r.method).collect())
}

/// Creates the comparison folder and writes `compare.json`; refuses a folder that already
/// holds runs unless `resume`.
pub fn prepare_dir(path: &Path, plan: &ComparePlan, resume: bool) -> Result<()> {
    let runs_dir = plan.dir.join("runs");
    if runs_dir.is_dir() && std::fs::read_dir(&runs_dir)?.next().is_some() && !resume {
        bail!(
            "{} already holds runs; pass --resume to continue it, or choose another --out",
            plan.dir.display()
        );
    }
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("while creating {}", runs_dir.display()))?;
    let manifest = CompareManifest {
        name: plan.name.clone(),
        methods: plan.methods.clone(),
        seeds: plan.seeds.clone(),
        source: path.display().to_string(),
        machine: Machine::current(),
        report: plan.report.clone(),
        sweep: plan.sweep,
    };
    write_atomic(
        &plan.dir.join("compare.json"),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )
}

/// Runs the comparison; returns the comparison folder (holding `report.md`). With
/// `options.job = Some(k)`, only cell `k` runs (resumed or started as with `resume`) and no
/// report is written: that is one task of a Slurm array (`crate::campaign::slurm`).
pub fn compare(path: &Path, options: &CompareOptions) -> Result<PathBuf> {
    let mut plan = plan(path, options)?;
    let resume = options.resume || options.job.is_some();
    if let Some(k) = options.job {
        if k >= plan.jobs.len() {
            bail!(
                "--job {k} is out of range: this comparison has {} runs (0..={})",
                plan.jobs.len(),
                plan.jobs.len().saturating_sub(1)
            );
        }
        let job = plan.jobs.swap_remove(k);
        plan.jobs = vec![job];
    }
    // One driver per comparison folder; a Slurm array's tasks (`job`) run side by side in it,
    // each holding only its own run directory's lock.
    let _lock = match options.job {
        Some(_) => None,
        None => {
            std::fs::create_dir_all(&plan.dir)
                .with_context(|| format!("while creating {}", plan.dir.display()))?;
            Some(RunLock::acquire(&plan.dir, options.run.break_lock)?)
        }
    };
    prepare_dir(path, &plan, resume)?;
    let ComparePlan {
        name,
        dir,
        methods,
        jobs,
        post,
        max_machine_hours,
        ..
    } = plan;
    let runs_dir = dir.join("runs");
    let n_jobs = options.jobs.max(1);
    let queue = Arc::new(Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>()));
    let total = queue.lock().map(|q| q.len()).unwrap_or(0);
    let errors: Arc<Mutex<Vec<String>>> = Arc::new(Mutex::new(Vec::new()));
    let multi = (n_jobs > 1).then(MultiProgress::new);

    let worker = |_: usize| loop {
        if options.run.stop.load(Ordering::Relaxed) {
            return;
        }
        let next = queue.lock().ok().and_then(|mut q| {
            if q.is_empty() {
                None
            } else {
                Some(q.remove(0))
            }
        });
        let Some((k, job)) = next else { return };
        if let Some(cap) = max_machine_hours {
            let spent = ficl_run_dir::wall::machine_hours(&dir).unwrap_or(0.0);
            if spent >= cap {
                eprintln!(
                    "compare {name}: run {}/{total} ({} seed {}) not started: the runs have taken {spent:.2} of sweep.max_machine_hours = {cap} h",
                    k + 1,
                    job.method,
                    job.seed
                );
                continue;
            }
        }
        eprintln!(
            "compare {name}: run {}/{total}: {} seed {}",
            k + 1,
            job.method,
            job.seed
        );
        let mut run_options = options.run.clone();
        run_options.multi = multi.clone();
        let (method, seed, t0) = (job.method.clone(), job.seed, std::time::Instant::now());
        let resume = resume.then_some(options.accept_config_changes);
        let outcome = run_one(&runs_dir, &name, job, &run_options, resume, &post);
        // A cell kept whole cost nothing now; its wall time is already in wall.csv.
        if !matches!(outcome, Ok(CellWork::Kept)) {
            let wall = ficl_run_dir::wall::WallRow {
                method,
                seed,
                wall_s: t0.elapsed().as_secs_f64(),
            };
            if let Err(e) = ficl_run_dir::wall::append_wall(&dir, &wall) {
                eprintln!("compare {name}: could not record the run's wall time: {e:#}");
            }
        }
        match outcome {
            Ok(_) => {}
            Err(e) => {
                eprintln!("compare {name}: {e:#}");
                if let Ok(mut v) = errors.lock() {
                    v.push(format!("{e:#}"));
                }
            }
        }
    };
    if n_jobs == 1 {
        worker(0);
    } else {
        std::thread::scope(|s| {
            for j in 0..n_jobs {
                let w = &worker;
                s.spawn(move || w(j));
            }
        });
    }
    if options.job.is_none() {
        let report = build_report(&dir, &methods).context("while writing the report")?;
        eprintln!("compare {name}: report at {}", report.display());
    }
    let errors = errors.lock().map(|v| v.clone()).unwrap_or_default();
    if !errors.is_empty() {
        bail!(
            "{} of {total} runs failed (report written from the rest): {}",
            errors.len(),
            errors.join("; ")
        );
    }
    if options.run.stop.load(Ordering::Relaxed) {
        eprintln!("compare {name}: interrupted; continue with --resume");
    }
    Ok(dir)
}

/// Every run directory of this (method, seed) in `runs_dir`, sorted (oldest first).
fn cell_dirs(runs_dir: &Path, method: &str, name: &str, seed: u64) -> Vec<PathBuf> {
    let prefix = format!("{method}__{name}__seed{seed}__");
    let mut found: Vec<PathBuf> = std::fs::read_dir(runs_dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_dir()
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
        })
        .collect();
    found.sort();
    found
}

/// Finds this (method, seed)'s run directory in `runs_dir`, if any.
fn existing_run(runs_dir: &Path, method: &str, name: &str, seed: u64) -> Option<PathBuf> {
    cell_dirs(runs_dir, method, name, seed)
        .into_iter()
        .rfind(|p| p.join(CONFIG_FILE).is_file())
}

/// Removes this (method, seed)'s run directories that never got their `config.toml` (a run
/// killed while its directory was being made holds nothing to resume), so a restarted cell is
/// not counted twice. A directory whose writer is alive is an error naming it.
fn remove_unstarted(runs_dir: &Path, method: &str, name: &str, seed: u64) -> Result<()> {
    for dir in cell_dirs(runs_dir, method, name, seed) {
        if !dir.join(CONFIG_FILE).is_file() {
            let lock = ficl_run_dir::lock::RunLock::acquire(&dir, false)
                .with_context(|| format!("{} was never started", dir.display()))?;
            drop(lock);
            eprintln!(
                "compare {name}: {method} seed {seed}: {} has no config.toml (killed while it was made); removed",
                dir.display()
            );
            std::fs::remove_dir_all(&dir)
                .with_context(|| format!("while removing {}", dir.display()))?;
        }
    }
    Ok(())
}

/// What follows a run's training: evaluations (0 episodes: skipped) and re-costed copies.
#[derive(Clone)]
pub(crate) struct PostRun {
    generalisation_episodes: usize,
    /// The checkpoint the matrix evaluates (`best_return` or `last`).
    generalisation_checkpoint: String,
    vision_episodes: usize,
    /// Cost regimes to re-cost every cost-blind run under (`compare.recost`).
    recost: Vec<CostRegime>,
}

/// What [`run_one`] did with a cell.
#[derive(Debug, PartialEq)]
enum CellWork {
    /// It was finished, post-run evaluations included: nothing ran.
    Kept,
    /// It trained, resumed or completed its post-run evaluations.
    Worked,
}

/// Runs, resumes or keeps one cell. `resume` is `None` for a fresh comparison, or whether
/// config changes are accepted for a started cell (see `crate::run::resume`): a started cell runs
/// on, and is post-evaluated, under its own `config.toml`.
fn run_one(
    runs_dir: &Path,
    name: &str,
    mut job: Job,
    options: &RunOptions,
    resume: Option<bool>,
    post: &PostRun,
) -> Result<CellWork> {
    let mut start = Start::Fresh(runs_dir.to_path_buf());
    if let Some(accept_changes) = resume {
        remove_unstarted(runs_dir, &job.method, name, job.seed)?;
        if let Some(dir) = existing_run(runs_dir, &job.method, name, job.seed) {
            let trained = Summary::read(&dir.join("summary.json"))
                .is_ok_and(|s| s.stop_reason.starts_with("budget"));
            let rd = RunDir::open(&dir)?;
            let checkpoints = CHECKPOINTS.iter().all(|c| rd.checkpoint(c).is_file());
            let label = format!("{} seed {}", job.method, job.seed);
            if trained {
                // Kept as trained; its post-run evaluations follow its own config.
                let stored = load_resolved(&dir.join(CONFIG_FILE), &[])
                    .with_context(|| format!("{label}: {}", dir.display()))?;
                let differing = config_differences(&stored, &job.config)?;
                if !differing.is_empty() && !accept_changes {
                    bail!(
                        "{label}: {} was trained under another config than the comparison's files resolve to now: {}; restore them, or pass --accept-config-changes to keep it as trained",
                        dir.display(),
                        listed(&differing)
                    );
                }
                let threads = job.config.run.threads;
                job.config = stored;
                job.config.run.threads = threads;
            }
            let complete = post.complete(&dir, job.config.run.heldout_episodes);
            if trained && (complete || checkpoints) {
                eprintln!("compare {name}: {label} already trained; kept");
                after_training(&dir, runs_dir, name, &job, post, options)?;
                return Ok(if complete {
                    CellWork::Kept
                } else {
                    CellWork::Worked
                });
            }
            if !trained && rd.checkpoint("last").is_file() {
                job.config = resume_config(ResumeRequest {
                    dir: &dir,
                    sets: &[],
                    expected: Some(&job.config),
                    accept_changes,
                    break_lock: options.break_lock,
                })
                .with_context(|| label.clone())?;
                start = Start::Resume(dir);
            } else {
                // Unfinished and not resumable (e.g. committed without checkpoints): it starts
                // again, and its directory goes so that the seed is not counted twice.
                eprintln!(
                    "compare {name}: {label}: {} is unfinished (training or its post-run evaluations) and has no checkpoints to finish it; removed, starting again",
                    dir.display()
                );
                std::fs::remove_dir_all(&dir)
                    .with_context(|| format!("while removing {}", dir.display()))?;
            }
        }
    }
    let setup = build_run(job.config.clone(), name)
        .with_context(|| format!("while building {} seed {}", job.method, job.seed))?;
    let outcome = run(setup, start, options.clone())
        .with_context(|| format!("{} seed {}", job.method, job.seed))?;
    if !outcome.interrupted {
        after_training(&outcome.dir, runs_dir, name, &job, post, options)?;
    }
    Ok(CellWork::Worked)
}

impl PostRun {
    /// Whether the finished run in `dir` has every post-run file this comparison asks for
    /// (`heldout_episodes`: its config's `run.heldout_episodes`).
    fn complete(&self, dir: &Path, heldout_episodes: i64) -> bool {
        (self.generalisation_episodes == 0 || dir.join(GENERALISATION_FILE).is_file())
            && (heldout_episodes == 0 || dir.join(HELDOUT_FILE).is_file())
            && (self.vision_episodes == 0
                || (dir.join(VISION_FILE).is_file() && dir.join(TRAJECTORIES_FILE).is_file()))
    }
}

/// The post-run evaluations and re-costed copies of the finished run in `dir`, each only if
/// it is not there yet (so a resumed comparison completes what an interrupted one left).
fn after_training(
    dir: &Path,
    runs_dir: &Path,
    name: &str,
    job: &Job,
    post: &PostRun,
    options: &RunOptions,
) -> Result<()> {
    if post.generalisation_episodes > 0 && !dir.join(GENERALISATION_FILE).is_file() {
        generalisation(
            dir,
            &post.generalisation_checkpoint,
            &TaskSelection::All,
            post.generalisation_episodes,
            &options.stop,
        )
        .with_context(|| format!("generalisation matrix of {}", dir.display()))?;
    }
    let vision_done = dir.join(VISION_FILE).is_file() && dir.join(TRAJECTORIES_FILE).is_file();
    if post.vision_episodes > 0 && !vision_done {
        vision_reliance(dir, post.vision_episodes, &options.stop)
            .with_context(|| format!("vision reliance of {}", dir.display()))?;
    }
    if job.config.run.heldout_episodes > 0 && !dir.join(HELDOUT_FILE).is_file() {
        crate::eval::heldout::after_training(dir, &options.stop)
            .with_context(|| format!("held-out evaluation of {}", dir.display()))?;
    }
    if !cost_blind(&job.config) {
        return Ok(());
    }
    for regime in &post.recost {
        let mut target = job.config.clone();
        target.run.cost_regime = regime.clone();
        target.run.method = recost_label(&job.method, regime);
        if existing_run(runs_dir, &target.run.method, name, job.seed).is_none() {
            recost(dir, &target, runs_dir)
                .with_context(|| format!("re-costing {} seed {}", job.method, job.seed))?;
        }
    }
    Ok(())
}

/// The label of `method` re-costed under `regime`: its `-measured` suffix (if any) replaced by
/// the regime's name (`hf-tscl-measured` → `hf-tscl-thesis`).
pub fn recost_label(method: &str, regime: &CostRegime) -> String {
    let base = method.strip_suffix("-measured").unwrap_or(method);
    format!("{base}-{}", regime.name())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ficl_run_dir::heldout::{write_heldout, Condition, HeldoutRow};

    /// A finished cell of the first round: its `config.toml` marker and held-out rows whose
    /// final checkpoint succeeds at `success`.
    fn finished_cell(runs: &Path, method: &str, seed: u64, success: f64) {
        let dir = runs.join(format!("{method}__student__seed{seed}__0"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(CONFIG_FILE), "").unwrap();
        let rows: Vec<HeldoutRow> = Condition::ALL
            .iter()
            .map(|c| HeldoutRow {
                checkpoint: "last".into(),
                condition: c.name().into(),
                episodes: 10,
                successes: 0,
                success_rate: success,
                success_lo: 0.0,
                success_hi: 1.0,
                mean_return: 0.0,
                se_return: 0.0,
                mean_frac_tmax: 1.0,
                mean_length: 1.0,
                seed,
            })
            .collect();
        write_heldout(&dir.join(HELDOUT_FILE), &rows).unwrap();
    }

    #[test]
    fn the_primary_analysis_names_a_method_or_a_recosted_copy() {
        let tmp = tempfile::tempdir().unwrap();
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let config = tmp.path().join("primary.toml");
        let write = |reference: &str| {
            std::fs::write(
                &config,
                format!(
                    "[compare]\nname = \"primary\"\nmethods = [{:?}, {:?}]\nseeds = [1]\n\
                     recost = [\"thesis\"]\n\n[report]\nsuccess_thresholds = [0.5]\n\
                     primary = {{ regime = \"thesis\", reference = {reference:?}, success_thresholds = [0.5] }}\n",
                    configs.join("hf-noncl.toml").display().to_string(),
                    configs.join("ficl-improved.toml").display().to_string(),
                ),
            )
            .unwrap();
        };
        let options = CompareOptions {
            out: tmp.path().to_path_buf(),
            ..Default::default()
        };
        for ok in ["ficl-improved", "hf-noncl-thesis", "hf-noncl"] {
            write(ok);
            plan(&config, &options).unwrap_or_else(|e| panic!("{ok}: {e:#}"));
        }
        write("ficl-improved-thesis");
        let err = plan(&config, &options).err().unwrap().to_string();
        assert!(
            err.contains("report.primary.reference = \"ficl-improved-thesis\"")
                && err.contains("hf-noncl, ficl-improved, hf-noncl-thesis)"),
            "{err}"
        );
    }

    #[test]
    fn confirm_ranks_a_successively_halved_first_round_over_its_finished_cells() {
        let tmp = tempfile::tempdir().unwrap();
        let method = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/hf-noncl.toml");
        let config = tmp.path().join("student.toml");
        std::fs::write(
            &config,
            format!(
                "[compare]\nname = \"student\"\nmethods = [{:?}]\nseeds = [1, 2]\n\n\
                 [sweep]\ngrid = {{ \"ppo.gamma\" = [0.9, 0.95, 0.99] }}\n\
                 confirm = {{ top = 2, seeds = [7, 8] }}\n",
                method.display().to_string()
            ),
        )
        .unwrap();
        let options = CompareOptions {
            out: tmp.path().to_path_buf(),
            confirm: true,
            ..Default::default()
        };
        let runs = tmp.path().join("student/runs");
        let label = |g: &str| format!("hf-noncl+gamma={g}");
        // Seed 1 of every variant; seed 2 only of the two best (successive halving).
        finished_cell(&runs, &label("0.95"), 1, 0.6);
        let err = plan(&config, &options).err().unwrap().to_string();
        assert!(
            err.contains("needs 2 variants") && err.contains("1 have one"),
            "{err}"
        );

        finished_cell(&runs, &label("0.9"), 1, 0.2);
        finished_cell(&runs, &label("0.99"), 1, 0.5);
        finished_cell(&runs, &label("0.95"), 2, 0.4);
        finished_cell(&runs, &label("0.99"), 2, 0.9);
        let plan = plan(&config, &options).unwrap();
        assert_eq!(plan.name, "student-confirm");
        assert_eq!(plan.dir, tmp.path().join("student-confirm"));
        assert_eq!(plan.methods, vec![label("0.99"), label("0.95")]);
        let cells: Vec<(String, u64)> = plan
            .jobs
            .iter()
            .map(|j| (j.method.clone(), j.seed))
            .collect();
        assert_eq!(
            cells,
            vec![
                (label("0.99"), 7),
                (label("0.95"), 7),
                (label("0.99"), 8),
                (label("0.95"), 8)
            ]
        );
    }
}

//! `ficl train`: one training run (one method, one seed) into a run directory, or `--resume` one.
//!
//! `--config` takes a run config (`configs/ficl.toml`) or a compare config with `--method`
//! (one cell of a comparison, with the comparison's overrides). `--set a.b=v` overrides any value.
//! Ctrl-C stops after flushing the logs (the `last` checkpoint describes the last whole
//! iteration); a second Ctrl-C exits at once. The Ctrl-C handler lives here and is shared by
//! `compare` and `eval`.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context};
use ficl_experiment::config::load::{load_compare, load_experiment};
use ficl_experiment::run::resume::{resume_config, ResumeRequest};
use ficl_experiment::run::runner::{config_name, run, RunOptions, Start};
use ficl_experiment::run::scenario::build_run;

#[derive(clap::Args)]
pub struct TrainArgs {
    /// Run config (e.g. configs/ficl.toml), or a compare config together with --method.
    #[arg(long, required_unless_present = "resume")]
    config: Option<PathBuf>,
    /// The method of a compare config to train (its run.method label, e.g. ficl).
    #[arg(long)]
    method: Option<String>,
    /// Seed (overrides run.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Folder the run directory is created in.
    #[arg(long, default_value = "runs")]
    out: PathBuf,
    /// Override a config value, e.g. --set ppo.learning_rate=1e-4 (repeatable). With --resume
    /// only run.budget.*, ppo.learning_rate, run.threads and run.progress may change (a lower
    /// learning rate is the usual way on after a NaN); each change that can change results is
    /// recorded in the run's settings.csv.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Continue the interrupted run in this directory from its last checkpoint.
    #[arg(long, conflicts_with_all = ["config", "method", "seed"])]
    resume: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    no_progress: bool,
    /// With --resume: take over the run directory's lock although another process seems to
    /// hold it; only when that process is known to be gone (e.g. its host went down).
    #[arg(long, requires = "resume")]
    break_lock: bool,
}

/// A stop flag raised by Ctrl-C (a second Ctrl-C exits with status 130).
pub fn stop_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nstopping: flushing logs and checkpoint (Ctrl-C again to quit at once)");
    });
    flag
}

/// The `<config-name>` of a run directory named `<method>__<config>__seed<k>__<time>`.
fn dir_config_name(dir: &Path) -> String {
    dir.file_name()
        .and_then(|n| n.to_str())
        .and_then(|n| n.split("__").nth(1))
        .unwrap_or("config")
        .to_string()
}

pub fn run_cmd(args: TrainArgs) -> anyhow::Result<()> {
    let mut sets = args.sets.clone();
    if args.no_progress {
        sets.push("run.progress=false".into());
    }
    let options = RunOptions {
        stop: stop_flag(),
        multi: None,
        break_lock: args.break_lock,
    };
    let options_stop = options.stop.clone();
    let outcome = if let Some(dir) = &args.resume {
        let config = resume_config(ResumeRequest {
            dir,
            sets: &sets,
            expected: None,
            accept_changes: false,
            break_lock: args.break_lock,
        })?;
        let setup = build_run(config, &dir_config_name(dir))?;
        eprintln!("resuming {}", dir.display());
        run(setup, Start::Resume(dir.clone()), options)?
    } else {
        let Some(path) = args.config.as_deref() else {
            bail!("--config is required (or --resume DIR)")
        };
        let mut config = match &args.method {
            Some(m) => {
                let setup = load_compare(path, &sets)?;
                setup.method(m)?.clone()
            }
            None => load_experiment(path, &sets)?,
        };
        if let Some(seed) = args.seed {
            config.run.seed = seed;
        }
        let setup = build_run(config, &config_name(path))?;
        eprintln!("{}", setup.student.describe());
        run(setup, Start::Fresh(args.out.clone()), options)?
    };
    let s = &outcome.summary;
    println!("run directory: {}", outcome.dir.display());
    println!(
        "{}: {} iterations, {} env steps, {:.1} training s ({:.1} sampling), {:.1} eval s",
        s.stop_reason,
        s.totals.iterations,
        s.totals.env_steps,
        s.totals.train_s,
        s.totals.sample_s,
        s.totals.eval_s
    );
    if let Some(b) = s.best_return {
        println!(
            "best mean return {:.4} at iteration {} ({:.1} training s, {} env steps)",
            b.value, b.iteration, b.train_s, b.env_steps
        );
    }
    if let Some(b) = s.best_frac_tmax {
        println!(
            "min mean fraction of Tmax {:.3} at iteration {} ({:.1} training s, {} env steps)",
            b.value, b.iteration, b.train_s, b.env_steps
        );
    }
    if outcome.interrupted {
        println!(
            "interrupted: continue with `ficl train --resume {}`",
            outcome.dir.display()
        );
        return Ok(());
    }
    let rows = ficl_experiment::eval::heldout::after_training(&outcome.dir, &options_stop)
        .context("held-out evaluation after training")?;
    if !rows.is_empty() {
        println!(
            "\nheld-out evaluation (target task, {} episodes per row; heldout.csv):\n\n{}",
            rows[0].episodes,
            ficl_report::sections::heldout::heldout_table(&rows)
        );
    }
    Ok(())
}

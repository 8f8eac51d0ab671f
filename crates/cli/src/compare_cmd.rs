//! `ficl compare`: every method × seed of a compare config, then `report.md` and its figures;
//! with `--launcher slurm`, the same cells as a Slurm job array instead.

use std::path::PathBuf;

use ficl_experiment::campaign::compare::{compare, CompareOptions};
use ficl_experiment::campaign::slurm::{launch, SlurmFlags};
use ficl_experiment::run::runner::RunOptions;

use crate::train_cmd::stop_flag;

/// Where the cells run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Launcher {
    /// Here, one after another (or --jobs at once).
    Local,
    /// As a Slurm job array: one task per (method, seed), submitted with sbatch.
    Slurm,
}

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Compare config: methods, seeds, overrides.
    #[arg(long, default_value = "configs/compare.toml")]
    config: PathBuf,
    /// Use seeds 1..=N instead of the config's list.
    #[arg(long)]
    seeds: Option<usize>,
    /// Parent folder of the comparison folder (<out>/<compare.name>/).
    #[arg(long, default_value = "runs/compare")]
    out: PathBuf,
    /// Runs at once. 1 (default) is the fair setting for cost comparisons.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Override a value in every method's config, e.g. --set run.budget.train_seconds=60.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Continue an existing comparison folder: finished runs are kept, others continue, each
    /// under its own config.toml (a started cell the files now resolve differently stops,
    /// naming the keys).
    #[arg(long)]
    resume: bool,
    /// With --resume (or --job): continue started cells under the compare config's new values
    /// where they differ from the cell's own config.toml (recorded in its settings.csv).
    #[arg(long)]
    accept_config_changes: bool,
    /// Run only these methods (comma-separated labels); the report still covers every method.
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Run only cell K (0-based, seed-major, after --only), resumed or started, without the
    /// report: what each task of a Slurm array runs.
    #[arg(long, value_name = "K")]
    job: Option<usize>,
    /// Run the sweep's confirmation round ([sweep.confirm]): the top variants of the finished
    /// first round on fresh seeds, in <out>/<name>-confirm.
    #[arg(long)]
    confirm: bool,
    /// Where the cells run.
    #[arg(long, value_enum, default_value_t = Launcher::Local)]
    launcher: Launcher,
    /// With --launcher slurm: write the sbatch scripts, do not submit them.
    #[arg(long)]
    dry_run: bool,
    /// Slurm partition (replaces [slurm] partition).
    #[arg(long)]
    slurm_partition: Option<String>,
    /// Slurm time limit per task, e.g. 04:00:00 (replaces [slurm] time).
    #[arg(long)]
    slurm_time: Option<String>,
    /// CPUs per task (replaces [slurm] cpus_per_task).
    #[arg(long)]
    slurm_cpus: Option<u32>,
    /// Memory per task, e.g. 16G (replaces [slurm] mem).
    #[arg(long)]
    slurm_mem: Option<String>,
    /// An extra #SBATCH line (repeatable), e.g. --slurm-extra=--gres=gpu:1.
    #[arg(long, value_name = "LINE", allow_hyphen_values = true)]
    slurm_extra: Vec<String>,
    /// No progress bars.
    #[arg(long)]
    no_progress: bool,
    /// Take over the comparison folder's (and its runs') lock although another process seems
    /// to hold it: only when that process is known to be gone (e.g. its host went down).
    #[arg(long)]
    break_lock: bool,
}

pub fn run_cmd(args: CompareArgs) -> anyhow::Result<()> {
    let mut sets = args.sets;
    if args.no_progress {
        sets.push("run.progress=false".into());
    }
    let options = CompareOptions {
        out: args.out,
        seeds: args.seeds,
        jobs: args.jobs,
        sets,
        resume: args.resume,
        accept_config_changes: args.accept_config_changes,
        only: args.only,
        job: args.job,
        confirm: args.confirm,
        run: RunOptions {
            stop: stop_flag(),
            multi: None,
            break_lock: args.break_lock,
        },
    };
    if args.launcher == Launcher::Slurm {
        let flags = SlurmFlags {
            partition: args.slurm_partition,
            time: args.slurm_time,
            cpus_per_task: args.slurm_cpus,
            mem: args.slurm_mem,
            extra: args.slurm_extra,
        };
        let exe = std::env::current_exe()?;
        let l = launch(&args.config, &options, &flags, &exe, args.dry_run)?;
        println!(
            "array script: {} ({} tasks)",
            l.array_script.display(),
            l.tasks
        );
        println!("report script: {}", l.report_script.display());
        match l.submitted {
            Some((array, report)) => {
                println!("submitted: array job {array}, report job {report} (after the array)")
            }
            None => println!(
                "dry run: submit with `sbatch {}`, then `ficl report` on the comparison folder",
                l.array_script.display()
            ),
        }
        return Ok(());
    }
    if args.dry_run {
        anyhow::bail!("--dry-run needs --launcher slurm");
    }
    let dir = compare(&args.config, &options)?;
    println!("comparison: {}", dir.display());
    if options.job.is_none() {
        println!("report: {}", dir.join("report.md").display());
    }
    Ok(())
}

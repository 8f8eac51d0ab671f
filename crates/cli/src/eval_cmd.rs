//! `ficl eval`: a run's checkpoint on every difficulty × fidelity — the generalisation matrix,
//! written to the run's `generalisation.csv` and printed as a table; with `--blank-camera`, the
//! vision reliance of its best and final policies instead (docs/method.md §8.5, `vision.csv`); with
//! `--heldout`, checkpoints on held-out episodes of the target task with the camera on, blanked
//! and with the worker removed (`heldout.csv`); with `--video FILE.gif`, the
//! checkpoint filmed on the target difficulty at every fidelity.

use std::path::PathBuf;

use ficl_experiment::eval::heldout::heldout;
use ficl_experiment::eval::video::record_video;
use ficl_experiment::eval::{generalisation, table, vision_reliance, TaskSelection};
use ficl_report::sections::heldout::heldout_table;
use ficl_run_dir::heldout::HELDOUT_CHECKPOINTS;

use crate::train_cmd::stop_flag;

#[derive(clap::Args)]
pub struct EvalArgs {
    /// The run directory.
    #[arg(long)]
    run: PathBuf,
    /// Which checkpoint: best_return, best_frac_tmax or last (default best_return; with
    /// --heldout, default both best_return and last).
    #[arg(long)]
    checkpoint: Option<String>,
    /// Tasks: all (every difficulty × LF1, LF2, HF), run (the run's curriculum) or target.
    #[arg(long, default_value = "all")]
    tasks: TaskSelection,
    /// Deterministic episodes per task (default 20; with --heldout, the run's
    /// run.heldout_episodes, 100 unless its config says otherwise).
    #[arg(long)]
    episodes: Option<usize>,
    /// Held-out evaluation: the checkpoint(s) on episodes from the run's held-out seed stream,
    /// in three conditions (camera on, camera blanked, worker removed from the render); success
    /// with its Wilson 95% interval, return with its standard error; merged into heldout.csv.
    #[arg(long, conflicts_with_all = ["blank_camera", "video"])]
    heldout: bool,
    /// Vision reliance: the best_return and last policies on the target task with the camera
    /// and with it blanked (one sky colour), and their difference; writes vision.csv.
    #[arg(long)]
    blank_camera: bool,
    /// Film the checkpoint on the target difficulty at every fidelity into this GIF: the
    /// camera view beside a top-down map (path, goal and radius, the told target).
    #[arg(long, value_name = "FILE.gif")]
    video: Option<PathBuf>,
    /// Episodes per fidelity level in the --video GIF.
    #[arg(long, default_value_t = 1)]
    video_episodes: usize,
}

pub fn run_cmd(args: EvalArgs) -> anyhow::Result<()> {
    if args.episodes == Some(0) {
        anyhow::bail!("--episodes must be >= 1 (got 0)");
    }
    let stop = stop_flag();
    if args.heldout {
        let episodes = match args.episodes {
            Some(n) => n,
            None => {
                let rd = ficl_run_dir::layout::RunDir::open(&args.run)?;
                let config = ficl_experiment::config::load::load_resolved(&rd.config(), &[])?;
                match config.run.heldout_episodes {
                    n if n > 0 => n as usize,
                    _ => 100,
                }
            }
        };
        let names: Vec<&str> = match &args.checkpoint {
            Some(c) => vec![c.as_str()],
            None => HELDOUT_CHECKPOINTS.to_vec(),
        };
        let rows = heldout(&args.run, &names, episodes, &stop)?;
        println!(
            "held-out evaluation of {} (target task, {episodes} episodes per row)\n",
            args.run.display()
        );
        print!("{}", heldout_table(&rows));
        println!("\nmerged into {}", args.run.join("heldout.csv").display());
        return Ok(());
    }
    let checkpoint = args.checkpoint.as_deref().unwrap_or("best_return");
    let episodes = args.episodes.unwrap_or(20);
    if let Some(out) = &args.video {
        let summary = record_video(&args.run, checkpoint, args.video_episodes, out, &stop)?;
        for line in &summary.lines {
            println!("{line}");
        }
        println!("{} frames written to {}", summary.frames, out.display());
        return Ok(());
    }
    if args.blank_camera {
        let rows = vision_reliance(&args.run, episodes, &stop)?;
        println!(
            "target task of {}: mean return (success rate)\n",
            args.run.display()
        );
        println!(
            "| checkpoint | camera on | camera blank | on − blank |\n| --- | --- | --- | --- |"
        );
        for pair in rows.chunks(2) {
            let (on, blank) = (&pair[0], &pair[1]);
            println!(
                "| {} | {:.4} ({:.0}%) | {:.4} ({:.0}%) | {:+.4} |",
                on.checkpoint,
                on.mean_return,
                100.0 * on.success_rate,
                blank.mean_return,
                100.0 * blank.success_rate,
                on.mean_return - blank.mean_return
            );
        }
        println!("\nwritten to {}", args.run.join("vision.csv").display());
        return Ok(());
    }
    let rows = generalisation(&args.run, checkpoint, &args.tasks, episodes, &stop)?;
    println!(
        "checkpoint {checkpoint} of {}: mean return (mean fraction of Tmax, success rate)\n",
        args.run.display()
    );
    print!("{}", table(&rows));
    println!(
        "\nwritten to {}",
        args.run.join("generalisation.csv").display()
    );
    Ok(())
}

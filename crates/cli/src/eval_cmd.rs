//! `ficl eval`: a run's checkpoint on every difficulty × fidelity — the generalisation matrix,
//! written to the run's `generalisation.csv` and printed as a table; with `--blank-camera`, the
//! vision reliance of its best and final policies instead (SPEC §8.5, `vision.csv`); with
//! `--video FILE.gif`, the checkpoint filmed on the target difficulty at every fidelity.

use std::path::PathBuf;

use ficl_experiment::eval::{generalisation, table, vision_reliance, TaskSelection};
use ficl_experiment::video::record_video;

use crate::train_cmd::stop_flag;

#[derive(clap::Args)]
pub struct EvalArgs {
    /// The run directory.
    #[arg(long)]
    run: PathBuf,
    /// Which checkpoint: best_return, best_frac_tmax or last.
    #[arg(long, default_value = "best_return")]
    checkpoint: String,
    /// Tasks: all (every difficulty × LF1, LF2, HF), run (the run's curriculum) or target.
    #[arg(long, default_value = "all")]
    tasks: TaskSelection,
    /// Deterministic episodes per task.
    #[arg(long, default_value_t = 20)]
    episodes: usize,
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
    if args.episodes == 0 {
        anyhow::bail!("--episodes must be >= 1");
    }
    let stop = stop_flag();
    if let Some(out) = &args.video {
        let summary = record_video(&args.run, &args.checkpoint, args.video_episodes, out, &stop)?;
        for line in &summary.lines {
            println!("{line}");
        }
        println!("{} frames written to {}", summary.frames, out.display());
        return Ok(());
    }
    if args.blank_camera {
        let rows = vision_reliance(&args.run, args.episodes, &stop)?;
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
    let rows = generalisation(
        &args.run,
        &args.checkpoint,
        &args.tasks,
        args.episodes,
        &stop,
    )?;
    println!(
        "checkpoint {} of {}: mean return (mean fraction of Tmax, success rate)\n",
        args.checkpoint,
        args.run.display()
    );
    print!("{}", table(&rows));
    println!(
        "\nwritten to {}",
        args.run.join("generalisation.csv").display()
    );
    Ok(())
}

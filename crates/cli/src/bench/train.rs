//! `ficl bench train`: end-to-end policy decisions per second of a real short training run — a
//! config, a fixed seed, N iterations under measured costs, its periodic evaluations included —
//! split into sampling, update and evaluation, with the learner's FLOPs per decision and, after
//! the run, the ceiling they are judged against (one large f32 matrix product on 1 thread and on
//! every core, through the same burn backend). The run goes to a temporary folder that is
//! removed afterwards.
//!
//! `--seeing` is the seeing campaign's unit of cost in small: `configs/seeing/hf-noncl.toml` with
//! the camera mounted 30° down, its periodic evaluations (32 episodes every 25k decisions, scaled
//! to the proxy's length by `--eval-every-steps`) and a held-out evaluation after training
//! (`--heldout-episodes` per checkpoint and condition, default 10 with `--seeing`), all counted
//! in the wall time, and each phase's share of it printed.
//!
//! The last line is machine-readable: `end_to_end: <N> decisions/s`. Figures are printed, never
//! asserted: compare two binaries by alternating their runs on one idle machine
//! (`benches/side_by_side.sh`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use ficl_agent::bench::sgemm_gflops;
use ficl_agent::{flops_per_frame, ComputeDevice};
use ficl_experiment::config::load::load_experiment;
use ficl_experiment::run::runner::{config_name, run, RunOptions, Start};
use ficl_experiment::run::scenario::{build_run, obs_spec};

#[derive(clap::Args)]
pub struct BenchTrainArgs {
    /// The run config (its student, environments and evaluation cadence).
    #[arg(long, default_value = "configs/hf-noncl.toml")]
    config: PathBuf,
    /// Seed of the run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Outer iterations to train (the budget; the config's own budget is replaced).
    #[arg(long, default_value_t = 30)]
    iterations: u64,
    /// Override a config value, as `ficl train --set` (e.g. drone.decision_interval=1).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Size of the square f32 matrix product timed after the run as the learner's ceiling
    /// (0: skip it).
    #[arg(long, default_value_t = 1024)]
    sgemm_size: usize,
    /// The seeing-run proxy: configs/seeing/hf-noncl.toml, camera mounted 30° down, periodic
    /// and held-out evaluations counted (replaces --config).
    #[arg(long)]
    seeing: bool,
    /// With --seeing: periodic evaluations every this many decisions (32 episodes each).
    #[arg(long, default_value_t = 5000)]
    eval_every_steps: u64,
    /// Held-out episodes per checkpoint and condition after training (0: none; with --seeing,
    /// default 10).
    #[arg(long)]
    heldout_episodes: Option<u64>,
}

pub fn run_bench(args: BenchTrainArgs) -> Result<()> {
    let heldout = args
        .heldout_episodes
        .unwrap_or(if args.seeing { 10 } else { 0 });
    let mut sets = vec![
        format!("run.budget.iterations={}", args.iterations),
        "run.cost_regime=\"measured\"".into(),
        format!("run.heldout_episodes={heldout}"),
        "run.progress=false".into(),
        format!("run.seed={}", args.seed),
    ];
    let config_path = if args.seeing {
        sets.extend([
            "render.mount_pitch_deg=-30".to_string(),
            "run.eval_every=1000".into(),
            format!("run.eval_every_env_steps={}", args.eval_every_steps),
            "run.eval_episodes=32".into(),
        ]);
        PathBuf::from("configs/seeing/hf-noncl.toml")
    } else {
        args.config.clone()
    };
    sets.extend(args.sets.iter().cloned());
    let config = load_experiment(&config_path, &sets)?;
    let out = std::env::temp_dir().join(format!("ficl-bench-train-{}", std::process::id()));
    let network_flops = flops_per_frame(
        &config.network,
        obs_spec(&config.drone),
        ficl_drone::ACTION_LEN,
    )? as f64;
    let epochs = config.ppo.update_epochs as f64;
    let interval = config.drone.decision_interval;
    let setup = build_run(config, &config_name(&config_path))?;
    let t0 = Instant::now();
    let options = RunOptions::default();
    let outcome = run(setup, Start::Fresh(out.clone()), options.clone());
    let train_wall_s = t0.elapsed().as_secs_f64();
    let heldout_result: Result<f64> = match &outcome {
        Ok(o) => {
            let t = Instant::now();
            ficl_experiment::eval::heldout::after_training(&o.dir, &options.stop)
                .map(|_| t.elapsed().as_secs_f64())
        }
        Err(_) => Ok(0.0),
    };
    let wall_s = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    let outcome = outcome.context("the benchmark's training run")?;
    let heldout_s = heldout_result.context("the benchmark's held-out evaluation")?;
    let t = outcome.summary.totals;
    let decisions = t.env_steps as f64;
    let per_decision_ms = |s: f64| 1e3 * s / decisions;
    // A backward pass costs about twice a forward one: each epoch is ~3 forward passes a sample.
    let update_flops = 3.0 * epochs * network_flops;
    println!(
        "config {} · seed {} · {} iterations · {} decisions ({} physics steps each) · measured costs",
        config_path.display(),
        args.seed,
        t.iterations,
        t.env_steps,
        interval
    );
    println!(
        "network: {:.2} MFLOP/frame forward; update {:.1} MFLOP/decision (3 × {} epochs × forward)",
        network_flops / 1e6,
        update_flops / 1e6,
        epochs
    );
    let update_gflops = update_flops * decisions / t.update_s.max(1e-9) / 1e9;
    println!(
        "sampling: {:.3} ms/decision ({:.1} s) · update: {:.3} ms/decision ({:.1} s, {:.1} GFLOP/s) · training: {:.0} decisions/s",
        per_decision_ms(t.sample_s),
        t.sample_s,
        per_decision_ms(t.update_s),
        t.update_s,
        update_gflops,
        decisions / t.train_s.max(1e-9),
    );
    if args.sgemm_size > 0 {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let ceiling = |threads| {
            sgemm_gflops(args.sgemm_size, 5, threads, ComputeDevice::Cpu)
                .context("the sgemm ceiling")
        };
        let (one, all) = (ceiling(1)?, ceiling(cores)?);
        println!(
            "sgemm ceiling ({n}×{n}×{n} f32): {one:.1} GFLOP/s on 1 thread, {all:.1} on {cores}; the update runs at {:.0}% of the {cores}-thread figure",
            100.0 * update_gflops / all,
            n = args.sgemm_size,
        );
    }
    let share = |s: f64| 100.0 * s / wall_s.max(1e-9);
    println!(
        "evaluation: {:.1} s ({:.0}% of the run's {:.1} s of wall time)",
        t.eval_s,
        share(t.eval_s),
        wall_s
    );
    let other = (train_wall_s - t.sample_s - t.update_s - t.eval_s).max(0.0);
    println!(
        "shares of the wall time: sampling {:.0}% · update {:.0}% · periodic evaluation {:.0}% · held-out ({heldout} episodes × checkpoint × condition) {:.0}% · the rest {:.0}%",
        share(t.sample_s),
        share(t.update_s),
        share(t.eval_s),
        share(heldout_s),
        share(other),
    );
    println!(
        "end_to_end: {:.1} decisions/s",
        decisions / wall_s.max(1e-9)
    );
    Ok(())
}

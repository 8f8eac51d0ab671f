//! `ficl bench train`: end-to-end policy decisions per second of a real short training run — a
//! config, a fixed seed, N iterations under measured costs, its periodic evaluations included —
//! split into sampling, update and evaluation, with the learner's FLOPs per decision and, after
//! the run, the ceiling they are judged against (one large f32 matrix product on 1 thread and on
//! every core, through the same burn backend). The run goes to a temporary folder that is
//! removed afterwards.
//!
//! The last line is machine-readable: `end_to_end: <N> decisions/s`. Figures are printed, never
//! asserted: compare two binaries by alternating their runs on one idle machine
//! (`benches/side_by_side.sh`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use ficl_agent::bench::sgemm_gflops;
use ficl_agent::{flops_per_frame, ComputeDevice};
use ficl_experiment::load::load_experiment;
use ficl_experiment::runner::{config_name, run, RunOptions, Start};
use ficl_experiment::scenario::{build_run, obs_spec};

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
}

pub fn run_bench(args: BenchTrainArgs) -> Result<()> {
    let mut sets = vec![
        format!("run.budget.iterations={}", args.iterations),
        "run.cost_regime=\"measured\"".into(),
        "run.heldout_episodes=0".into(),
        "run.progress=false".into(),
        format!("run.seed={}", args.seed),
    ];
    sets.extend(args.sets.iter().cloned());
    let config = load_experiment(&args.config, &sets)?;
    let out = std::env::temp_dir().join(format!("ficl-bench-train-{}", std::process::id()));
    let network_flops = flops_per_frame(
        &config.network,
        obs_spec(&config.drone),
        ficl_drone::ACTION_LEN,
    )? as f64;
    let epochs = config.ppo.update_epochs as f64;
    let interval = config.drone.decision_interval;
    let setup = build_run(config, &config_name(&args.config))?;
    let t0 = Instant::now();
    let outcome = run(setup, Start::Fresh(out.clone()), RunOptions::default());
    let wall_s = t0.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    let outcome = outcome.context("the benchmark's training run")?;
    let t = outcome.summary.totals;
    let decisions = t.env_steps as f64;
    let per_decision_ms = |s: f64| 1e3 * s / decisions;
    // A backward pass costs about twice a forward one: each epoch is ~3 forward passes a sample.
    let update_flops = 3.0 * epochs * network_flops;
    println!(
        "config {} · seed {} · {} iterations · {} decisions ({} physics steps each) · measured costs",
        args.config.display(),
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
    println!(
        "evaluation: {:.1} s ({:.0}% of the run's {:.1} s of wall time)",
        t.eval_s,
        100.0 * t.eval_s / wall_s.max(1e-9),
        wall_s
    );
    println!(
        "end_to_end: {:.1} decisions/s",
        decisions / wall_s.max(1e-9)
    );
    Ok(())
}

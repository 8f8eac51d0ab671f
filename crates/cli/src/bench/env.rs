//! `ficl bench env`: physics-only drone steps per second, one environment on one thread and a
//! `VecEnv` at 1 and N threads.
//!
//! No camera, so this measures dynamics, reward, termination, auto-reset and the VecEnv
//! machinery. Actions come from a pre-drawn table of uniform [−1, 1] values so the RNG is not
//! what is measured. Figures are printed, never asserted: shared machines are noisy.

use std::time::Instant;

use anyhow::{Context, Result};
use ficl_core::env::Env;
use ficl_core::vec_env::VecEnv;
use ficl_core::{Task, TaskId};
use ficl_drone::{DroneConfig, DroneEnv, ACTION_LEN, OBS_LEN};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(clap::Args)]
pub struct BenchEnvArgs {
    /// Steps per measurement (single env; the VecEnv runs about as many in total).
    #[arg(long, default_value_t = 20_000_000)]
    steps: u64,
    /// Environments in the VecEnv.
    #[arg(long, default_value_t = 256)]
    envs: usize,
    /// Threads for the multi-threaded VecEnv run (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Difficulty level by name (far: long episodes, few resets).
    #[arg(long, default_value = "far")]
    difficulty: String,
}

/// Pre-drawn actions, cycled through.
fn action_table(len: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..len).map(|_| rng.random_range(-1.0f32..=1.0)).collect()
}

pub fn run(args: BenchEnvArgs) -> Result<()> {
    let config = DroneConfig::default();
    let difficulty = config
        .difficulty_index(&args.difficulty)
        .with_context(|| format!("unknown difficulty {:?}", args.difficulty))?;
    let tasks = [Task {
        id: TaskId(0),
        difficulty,
        fidelity: 0,
    }];
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = if args.threads == 0 {
        cores
    } else {
        args.threads
    };
    println!(
        "physics-only drone steps, difficulty {} ({} available cores; shared machines are noisy)",
        args.difficulty, cores
    );

    // One environment, one thread, through the Env trait.
    let table = action_table(4096 * ACTION_LEN);
    let mut env = DroneEnv::new(&config, &tasks)?;
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut obs = [0.0f32; OBS_LEN];
    env.reset(TaskId(0), &mut rng, &mut obs, &mut [])?;
    let mut episodes = 0u64;
    let mut checksum = 0.0f64;
    let start = Instant::now();
    for (i, a) in table
        .chunks_exact(ACTION_LEN)
        .cycle()
        .take(args.steps as usize)
        .enumerate()
    {
        let s = env.step(a, &mut obs, &mut [])?;
        checksum += s.reward as f64;
        if s.done() {
            episodes += 1;
            env.reset(TaskId(0), &mut rng, &mut obs, &mut [])?;
        }
        if i == 0 {
            checksum += obs[0] as f64;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "single env, 1 thread: {} steps in {secs:.3} s = {:.2} M steps/s ({episodes} episodes, checksum {checksum:.4})",
        args.steps,
        args.steps as f64 / secs / 1e6
    );

    // VecEnv at 1 thread and at `threads` threads.
    let mut counts = vec![1];
    if threads > 1 {
        counts.push(threads);
    }
    let n = args.envs.max(1);
    let batches: Vec<f32> = action_table(16 * n * ACTION_LEN);
    let iterations = (args.steps / n as u64).max(1);
    for t in counts {
        let envs = DroneEnv::many(&config, &tasks, n, None)?;
        let mut vec = VecEnv::new(envs, t, 3)?;
        vec.reset_all(TaskId(0))?;
        let start = Instant::now();
        for (_, actions) in (0..iterations).zip(batches.chunks_exact(n * ACTION_LEN).cycle()) {
            vec.step(actions)?;
        }
        let secs = start.elapsed().as_secs_f64();
        let steps = iterations * n as u64;
        let rate = steps as f64 / secs;
        println!(
            "VecEnv {n} envs, {t} thread(s): {steps} steps in {secs:.3} s = {:.2} M steps/s ({:.2} M/s per thread, {} episodes)",
            rate / 1e6,
            rate / 1e6 / t as f64,
            vec.episodes().len()
        );
    }
    Ok(())
}

//! `ficl bench env`: physics-only drone steps per second, one environment on one thread and a
//! `VecEnv` at 1 and N threads; with `--camera`, the rendering `VecEnv` per fidelity level.
//!
//! Without a camera this measures dynamics, reward, termination, auto-reset and the VecEnv
//! machinery. `--camera` builds the environments of `ficl_drone::Scenario` (forest cameras,
//! every difficulty × fidelity) exactly as the Python package's `ficl.make_vec` does, so its
//! figures and `python -m ficl.bench`'s side by side show what the Python layer costs. Actions
//! come from a pre-drawn table of uniform [−1, 1] values so the RNG is not what is measured.
//! Figures are printed, never asserted: shared machines are noisy.

use std::time::Instant;

use anyhow::{Context, Result};
use ficl_core::env::Env;
use ficl_core::vec_env::VecEnv;
use ficl_core::{Task, TaskId};
use ficl_drone::{DroneConfig, DroneEnv, Observation, RenderConfig, Scenario, ACTION_LEN, OBS_LEN};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(clap::Args)]
pub struct BenchEnvArgs {
    /// Steps per measurement (single env; the VecEnv runs about as many in total). Default
    /// 20,000,000, or 32,000 per fidelity level with --camera.
    #[arg(long)]
    steps: Option<u64>,
    /// Environments in the VecEnv (default 256, or 8 with --camera).
    #[arg(long)]
    envs: Option<usize>,
    /// Threads for the multi-threaded VecEnv run (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Difficulty level by name (far: long episodes, few resets).
    #[arg(long, default_value = "far")]
    difficulty: String,
    /// Render camera images: the VecEnv of `ficl.make_vec`, one measurement per fidelity level.
    #[arg(long)]
    camera: bool,
    /// Camera image side, pixels (with --camera).
    #[arg(long, default_value_t = 64)]
    image_size: usize,
    /// With --camera: also time the camera with its depth and segmentation planes (rgb alone,
    /// with depth, with segmentation, with both), in alternating rounds, each figure as a
    /// ratio to rgb alone (the median of the rounds).
    #[arg(long)]
    each_output: bool,
    /// Rounds of --each-output (each round times every output set once per fidelity level).
    #[arg(long, default_value_t = 3)]
    rounds: usize,
}

/// The camera output sets `--each-output` compares, rgb alone first.
const OUTPUT_SETS: [&[Observation]; 4] = [
    &[Observation::Rgb],
    &[Observation::Rgb, Observation::Depth],
    &[Observation::Rgb, Observation::Segmentation],
    &[
        Observation::Rgb,
        Observation::Depth,
        Observation::Segmentation,
    ],
];

/// (threads to use, available cores): `requested`, or one per core for 0.
fn pool_size(requested: usize) -> (usize, usize) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (if requested == 0 { cores } else { requested }, cores)
}

/// Vector steps before a `--camera` measurement starts.
const WARMUP: u64 = 50;

/// Steps `vec` `iterations` times with the `n · ACTION_LEN` batches of `batches`, cycled from
/// batch `skip`: (seconds, environment steps).
fn timed_steps<E: Env>(
    vec: &mut VecEnv<E>,
    batches: &[f32],
    skip: usize,
    iterations: u64,
) -> Result<(f64, u64)> {
    let n = vec.len();
    let actions = batches.chunks_exact(n * ACTION_LEN).cycle().skip(skip);
    let start = Instant::now();
    for a in actions.take(iterations as usize) {
        vec.step(a)?;
    }
    Ok((start.elapsed().as_secs_f64(), iterations * n as u64))
}

/// Pre-drawn actions, cycled through.
fn action_table(len: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..len).map(|_| rng.random_range(-1.0f32..=1.0)).collect()
}

pub fn run(args: BenchEnvArgs) -> Result<()> {
    if args.camera {
        return run_camera(&args);
    }
    let steps = args.steps.unwrap_or(20_000_000);
    let config = DroneConfig::default();
    let difficulty = config
        .difficulty_index(&args.difficulty)
        .with_context(|| format!("unknown difficulty {:?}", args.difficulty))?;
    let tasks = [Task {
        id: TaskId(0),
        difficulty,
        fidelity: 0,
    }];
    let (threads, cores) = pool_size(args.threads);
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
        .take(steps as usize)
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
        steps,
        steps as f64 / secs / 1e6
    );

    // VecEnv at 1 thread and at `threads` threads.
    let mut counts = vec![1];
    if threads > 1 {
        counts.push(threads);
    }
    let n = args.envs.unwrap_or(256).max(1);
    let batches: Vec<f32> = action_table(16 * n * ACTION_LEN);
    let iterations = (steps / n as u64).max(1);
    for t in counts {
        let envs = DroneEnv::many(&config, &tasks, n, None)?;
        let mut vec = VecEnv::new(envs, t, 3)?;
        vec.reset_all(TaskId(0))?;
        let (secs, steps) = timed_steps(&mut vec, &batches, 0, iterations)?;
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

/// `--camera`: the rendering VecEnv (8 envs, 64 × 64 images by default) per fidelity level.
fn run_camera(args: &BenchEnvArgs) -> Result<()> {
    let mut drone = DroneConfig::default();
    (drone.image.height, drone.image.width) = (args.image_size, args.image_size);
    let render = RenderConfig::default();
    let curriculum = ficl_drone::scenario::full_curriculum(&drone, &render)?;
    let difficulty = drone
        .difficulty_index(&args.difficulty)
        .with_context(|| format!("unknown difficulty {:?}", args.difficulty))?;
    let n = args.envs.unwrap_or(8).max(1);
    let steps = args.steps.unwrap_or(32_000);
    let (threads, cores) = pool_size(args.threads);
    println!(
        "camera drone steps: {n} envs, {s}x{s} images, difficulty {}, {threads} thread(s) ({cores} available cores; shared machines are noisy)",
        args.difficulty,
        s = args.image_size
    );
    let batches = action_table(16 * n * ACTION_LEN);
    let iterations = (steps / n as u64).max(1);
    let sets: &[&[Observation]] = if args.each_output {
        &OUTPUT_SETS
    } else {
        &OUTPUT_SETS[..1]
    };
    let scenarios = sets
        .iter()
        .map(|set| {
            let mut d = drone.clone();
            d.observations = set.to_vec();
            Scenario::new(&d, &render, &curriculum)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let rounds = if args.each_output {
        args.rounds.max(1)
    } else {
        1
    };
    for (f, name) in curriculum.fidelities().iter().enumerate() {
        let task = curriculum
            .id(difficulty, f)
            .context("the full curriculum has every difficulty × fidelity")?;
        // rates[set][round], the sets alternating within each round.
        let mut rates = vec![Vec::new(); sets.len()];
        for _ in 0..rounds {
            for (k, scenario) in scenarios.iter().enumerate() {
                let mut vec = VecEnv::new(scenario.envs(n)?, threads, 3)?;
                vec.reset_all(task)?;
                // Warm up (caches, the pool's threads), then time.
                timed_steps(&mut vec, &batches, 0, WARMUP)?;
                vec.take_episodes();
                let (secs, total) = timed_steps(&mut vec, &batches, WARMUP as usize, iterations)?;
                rates[k].push(total as f64 / secs);
                if !args.each_output {
                    println!(
                        "{name}: {total} steps in {secs:.3} s = {:.0} env steps/s ({:.0} vector steps/s, {} episodes)",
                        total as f64 / secs,
                        total as f64 / secs / n as f64,
                        vec.episodes().len()
                    );
                }
            }
        }
        if args.each_output {
            let median = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let base = median(&mut rates[0].clone());
            for (set, r) in sets.iter().zip(&mut rates) {
                let names: Vec<&str> = set
                    .iter()
                    .map(|o| match o {
                        Observation::Rgb => "rgb",
                        Observation::Depth => "depth",
                        Observation::Segmentation => "segmentation",
                    })
                    .collect();
                let m = median(r);
                println!(
                    "{name} {:<26} {m:>8.0} env steps/s (median of {rounds}), time x{:.3} of rgb alone",
                    names.join("+"),
                    base / m
                );
            }
        }
    }
    Ok(())
}

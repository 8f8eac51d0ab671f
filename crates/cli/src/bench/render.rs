//! `ficl bench render`: milliseconds per frame and frames per second of the drone camera at each
//! fidelity level, on one thread, over a fixed flight from the start towards the worker.
//!
//! The poses sweep position, yaw and pitch the way an episode does, so the figure includes sky,
//! forest and close-ups. The flight is an episode of `--episode` frames, repeated with a camera
//! reset in between (inside the timed loop), so per-episode caches the renderer fills lazily
//! (the ground shadow map) are paid for as in training. Scene building alone is also timed.

use std::time::Instant;

use ficl_drone::{Camera, DroneConfig, EpisodeParams, ForestCamera};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[derive(clap::Args)]
pub struct BenchRenderArgs {
    /// Image side in pixels.
    #[arg(long, default_value_t = 64)]
    size: usize,
    /// Frames rendered per fidelity level.
    #[arg(long, default_value_t = 2000)]
    frames: usize,
    /// Frames per episode: the flight from the start to the worker takes this many frames, and
    /// the camera is reset (new episode, same forest) between episodes.
    #[arg(long, default_value_t = 300)]
    episode: usize,
    /// Difficulty level whose goal the flight heads to (near, mid, far).
    #[arg(long, default_value = "near")]
    difficulty: String,
    /// Episode seed (goal and forest).
    #[arg(long, default_value_t = 3)]
    seed: u64,
    /// TOML file with a [render] table; defaults otherwise.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// Only this fidelity level (LF1, LF2, HF), e.g. to profile it alone.
    #[arg(long)]
    only: Option<String>,
}

/// CPU time this thread has run, ns (Linux `/proc/thread-self/schedstat`); `None` elsewhere.
/// Unlike wall time it does not count time the thread waited for a core on a busy machine.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Pose `k` of `n`: fly from the origin to 10 m short of the goal, weaving in yaw and pitch.
fn pose(k: usize, n: usize, goal: [f32; 3]) -> ([f32; 3], f32, f32) {
    let s = k as f32 / n.max(1) as f32;
    let reach = (goal[0] - 10.0).max(0.0);
    let position = [reach * s, goal[1] * s, 0.3 * (s * 17.0).sin()];
    let yaw = 0.5 * (s * 23.0).sin();
    let pitch = 0.25 * (s * 31.0).sin();
    (position, pitch, yaw)
}

pub fn run(args: BenchRenderArgs) -> anyhow::Result<()> {
    if args.size == 0 || args.size > 2048 {
        anyhow::bail!("--size must be in 1..=2048 (got {})", args.size);
    }
    if args.frames == 0 {
        anyhow::bail!("--frames must be ≥ 1");
    }
    if args.episode == 0 {
        anyhow::bail!("--episode must be ≥ 1");
    }
    let render = crate::render_cmd::load_render_config(args.config.as_deref())?;
    let drone = DroneConfig::default();
    let difficulty = drone
        .difficulty_index(&args.difficulty)
        .ok_or_else(|| anyhow::anyhow!("unknown --difficulty {:?}", args.difficulty))?;
    let params = EpisodeParams::sample(
        &drone,
        difficulty,
        0,
        &mut ChaCha8Rng::seed_from_u64(args.seed),
    );
    let goal = params.goal.map(|g| g as f32);
    let n = args.size;
    let names = render.level_names();
    let mut camera = ForestCamera::new(&render, n, n, &names)?;
    let mut image = vec![0u8; n * n * 3];
    println!(
        "render bench: {n}×{n}, {} frames per level in episodes of {}, difficulty {}, seed {}, 1 thread",
        args.frames, args.episode, args.difficulty, args.seed
    );
    println!(
        "{:<5} {:>10} {:>10} {:>12} {:>8} {:>10}",
        "level", "ms/frame", "frames/s", "cpu ms/frame", "cost", "reset ms"
    );
    let mut base = None;
    if let Some(only) = &args.only {
        if !names.iter().any(|n| n.eq_ignore_ascii_case(only)) {
            anyhow::bail!(
                "unknown --only {only:?} (expected one of {})",
                names.join(", ")
            );
        }
    }
    for (fidelity, name) in names.iter().enumerate() {
        if args
            .only
            .as_ref()
            .is_some_and(|o| !o.eq_ignore_ascii_case(name))
        {
            continue;
        }
        let resets = 20;
        let t = Instant::now();
        for r in 0..resets {
            camera.reset(params.scene_seed.wrapping_add(r), goal, fidelity)?;
        }
        let reset_ms = t.elapsed().as_secs_f64() * 1e3 / resets as f64;
        camera.reset(params.scene_seed, goal, fidelity)?;
        // Warm-up: first-frame allocations.
        for k in 0..args.frames.min(50) {
            let (p, pitch, yaw) = pose(k, args.episode, goal);
            camera.render(p, pitch, yaw, &mut image);
        }
        let mut checksum = 0u64;
        let cpu0 = thread_cpu_ns();
        let t = Instant::now();
        for k in 0..args.frames {
            if k % args.episode == 0 {
                camera.reset(params.scene_seed, goal, fidelity)?;
            }
            let (p, pitch, yaw) = pose(k % args.episode, args.episode, goal);
            camera.render(p, pitch, yaw, &mut image);
            checksum = checksum.wrapping_add(image[(k * 7919) % image.len()] as u64);
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / args.frames as f64;
        let cpu_ms = match (cpu0, thread_cpu_ns()) {
            (Some(a), Some(b)) => (b.saturating_sub(a)) as f64 / 1e6 / args.frames as f64,
            _ => ms,
        };
        // The cost ratio uses CPU time: it is what the level costs, whatever else runs.
        let base_ms = *base.get_or_insert(cpu_ms);
        println!(
            "{name:<5} {ms:>10.4} {:>10.0} {cpu_ms:>12.4} {:>8.2} {reset_ms:>10.3}",
            1e3 / ms,
            cpu_ms / base_ms
        );
        std::hint::black_box(checksum);
    }
    println!("(cost: CPU time relative to LF1; wall-clock figures on a shared machine are noisy)");
    Ok(())
}

//! `ficl reference`: the scripted references (docs/method.md §9.1) — blind search and oracle detector,
//! no learning — on one task, several, or `--all` nine, printed as a table and, with `--out`,
//! written to `DIR/references.csv` (where `ficl report DIR` picks it up). The work is
//! ficl-experiment's `eval::references`; this file parses arguments and prints.

use std::path::PathBuf;

use anyhow::{bail, Context};
use ficl_drone::reference::{Pattern, SearchConfig};
use ficl_experiment::config::load::load_experiment;
use ficl_experiment::eval::references::{references, Policy, ReferenceOptions, ReferenceWorld};
use ficl_report::sections::heldout::references_table;
use ficl_run_dir::references::{write_references, REFERENCES_FILE};

#[derive(clap::Args)]
pub struct ReferenceArgs {
    /// blind, oracle, or both (one row each per task).
    #[arg(long, default_value = "both")]
    policy: String,
    /// A task as difficulty/fidelity (e.g. far/HF); repeat for several.
    #[arg(long, value_name = "DIFFICULTY/FIDELITY")]
    task: Vec<String>,
    /// Every difficulty × fidelity of the drone and render configs (9 tasks by default).
    #[arg(long, conflicts_with = "task")]
    all: bool,
    /// Measured episodes per task.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the episode and tuning streams.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The oracle turns once a frame shows at least this many vest pixels (>= 2).
    #[arg(long, default_value_t = 2)]
    min_pixels: usize,
    /// Tuning episodes per candidate search (spacing × extent × speed), per difficulty.
    #[arg(long, default_value_t = 100)]
    tune_episodes: usize,
    /// Fly this leg spacing (m) instead of tuning the search; with --extent and --speed.
    #[arg(long, requires_all = ["extent", "speed"])]
    spacing: Option<f64>,
    /// The search pattern: spiral (around the told target), sweep (of where the told target's
    /// box meets the task's goal box), or best (tuning picks; with --spacing: spiral).
    #[arg(long, default_value = "best")]
    pattern: String,
    /// The spiral's half-width around the told target, m (with --spacing).
    #[arg(long, requires = "spacing")]
    extent: Option<f64>,
    /// Speed along the spiral, m/s (with --spacing).
    #[arg(long, requires = "spacing")]
    speed: Option<f64>,
    /// The camera pitch both policies hold while they search, degrees in [-90, 90] (> 0 looks
    /// up; negative looks down, for a search above the canopy). It changes what the oracle sees,
    /// never the flight.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    camera_pitch: f64,
    /// Tune the oracle's own search over these leg spacings, m (comma-separated; per task, on
    /// the tuning episodes); default: the oracle flies the blind search's.
    #[arg(long, value_delimiter = ',')]
    oracle_spacings: Vec<f64>,
    /// Experiment config whose [drone] and [render] tables define the tasks.
    #[arg(long, default_value = "configs/hf-noncl.toml")]
    config: PathBuf,
    /// Override a config value, `a.b=v` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Worker threads; 0 = one per core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Write the rows to DIR/references.csv.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

pub fn run_cmd(args: ReferenceArgs) -> anyhow::Result<()> {
    let policies = match args.policy.as_str() {
        "both" => vec![Policy::Blind, Policy::Oracle],
        other => vec![other.parse::<Policy>().map_err(|_| {
            anyhow::anyhow!("--policy must be blind, oracle or both (got {other:?})")
        })?],
    };
    let config = load_experiment(&args.config, &args.sets)
        .with_context(|| format!("while loading {}", args.config.display()))?;
    let world = ReferenceWorld::new(&config.drone, &config.render)?;
    let tasks: Vec<(String, String)> = if args.all {
        world.tasks()
    } else if args.task.is_empty() {
        bail!("give --task DIFFICULTY/FIDELITY (e.g. far/HF) or --all");
    } else {
        args.task
            .iter()
            .map(|t| match t.split_once('/') {
                Some((d, f)) => Ok((d.to_string(), f.to_string())),
                None => bail!("--task must be DIFFICULTY/FIDELITY, e.g. far/HF (got {t:?})"),
            })
            .collect::<anyhow::Result<_>>()?
    };
    let patterns = match args.pattern.as_str() {
        "spiral" => vec![Pattern::Spiral],
        "sweep" => vec![Pattern::Sweep],
        "best" => vec![Pattern::Spiral, Pattern::Sweep],
        other => bail!("--pattern must be spiral, sweep or best (got {other:?})"),
    };
    let pattern = patterns[0];
    let search = args.spacing.map(|spacing| SearchConfig {
        pattern,
        spacing,
        extent: args.extent.unwrap_or(SearchConfig::default().extent),
        speed: args.speed.unwrap_or(SearchConfig::default().speed),
        ..SearchConfig::default()
    });
    if let Some(s) = &search {
        if !(s.spacing > 0.0 && s.extent >= 0.0 && s.speed > 0.0) {
            bail!(
                "--spacing and --speed must be > 0 and --extent >= 0 (got {}, {}, {})",
                s.spacing,
                s.speed,
                s.extent
            );
        }
    }
    if !(-90.0..=90.0).contains(&args.camera_pitch) {
        bail!(
            "--camera-pitch must be in [-90, 90] degrees (got {})",
            args.camera_pitch
        );
    }
    if let Some(bad) = args
        .oracle_spacings
        .iter()
        .find(|s| s.is_nan() || **s <= 0.0)
    {
        bail!("--oracle-spacings must all be > 0 m (got {bad})");
    }
    let options = ReferenceOptions {
        oracle_spacings: args.oracle_spacings.clone(),
        camera_pitch_deg: args.camera_pitch,
        episodes: args.episodes,
        seed: args.seed,
        min_pixels: args.min_pixels,
        search,
        tune_episodes: args.tune_episodes,
        patterns,
        threads: args.threads,
    };
    let t0 = std::time::Instant::now();
    let rows = references(&world, &policies, &tasks, &options)?;
    println!(
        "scripted references ({} episodes per task, seed {}; {:.1} s)\n",
        args.episodes,
        args.seed,
        t0.elapsed().as_secs_f64()
    );
    print!("{}", references_table(&rows));
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("while creating {}", dir.display()))?;
        let path = dir.join(REFERENCES_FILE);
        write_references(&path, &rows)?;
        println!("\nwritten to {}", path.display());
    }
    Ok(())
}

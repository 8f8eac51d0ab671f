//! `ficl reference`: the scripted references of docs/method.md §9.1 (ficl-drone's `reference`: blind
//! search and oracle detector) played on many episodes of each task, as `references.csv` and a
//! table of success with its Wilson 95% interval, mean return and mean length.
//!
//! Seeds: episode `k` of difficulty `d` is drawn from ChaCha8 seeded with a seed derived from
//! (`seed`, `d`), stream `k`. So every fidelity, and both policies, play the same episodes
//! (goals, offsets, forests) of a difficulty: their rows compare pairwise. The blind search's
//! geometry is tuned per difficulty on a *tuning* stream of its own (another derived seed), so
//! its figures are not selected on the episodes they are measured on; the oracle flies the same
//! tuned search. The blind search never reads an image, so it runs on physics-only
//! environments (which draw the same episodes) and its rows of one difficulty are equal at
//! every fidelity; the oracle renders every frame at its task's fidelity.
//!
//! This file runs episodes and aggregates; the policies and what a vest pixel is live in
//! ficl-drone. Episodes run in parallel on `threads` threads; the results do not depend on it.

use anyhow::{anyhow, bail, Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::TaskId;
use ficl_drone::reference::{
    run_episode, BlindSearch, OracleDetector, Pattern, Scripted, ScriptedEpisode, SearchConfig,
};
use ficl_drone::{DroneConfig, DroneEnv, RenderConfig, Scenario};
use ficl_report::stats::{standard_error, wilson, Z_95};
use ficl_run_dir::references::ReferenceRow;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::run::scenario::full_curriculum;

/// Which scripted policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Policy {
    Blind,
    Oracle,
}

impl Policy {
    pub fn name(self) -> &'static str {
        match self {
            Policy::Blind => "blind",
            Policy::Oracle => "oracle",
        }
    }
}

impl std::str::FromStr for Policy {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "blind" => Ok(Policy::Blind),
            "oracle" => Ok(Policy::Oracle),
            other => bail!("--policy must be blind or oracle (got {other:?})"),
        }
    }
}

/// How `references` runs.
#[derive(Clone, Debug)]
pub struct ReferenceOptions {
    /// Measured episodes per task (the table wants ≥ 100).
    pub episodes: usize,
    /// Base seed of the episode and tuning streams.
    pub seed: u64,
    /// The oracle turns once a frame shows at least this many vest pixels (≥ 2).
    pub min_pixels: usize,
    /// The search to fly; `None`: tuned per difficulty on `tune_episodes` tuning episodes.
    pub search: Option<SearchConfig>,
    /// Episodes per candidate search when tuning.
    pub tune_episodes: usize,
    /// The patterns tuning chooses among (both: the strongest blind search).
    pub patterns: Vec<Pattern>,
    /// Leg spacings the oracle's own search is tuned over (per task, on the tuning stream, each
    /// pattern of `patterns`, the blind search's extent, the fastest tuning speed); empty: the
    /// oracle flies the blind search's (docs/method.md §9.1's reference). A camera that sees far makes
    /// legs of 2 ε_g apart a waste of its sight.
    pub oracle_spacings: Vec<f64>,
    /// The camera pitch both policies hold during the search, degrees (> 0 looks up). It
    /// changes what the oracle sees, never the flight, so tuning (blind) does not depend on it.
    pub camera_pitch_deg: f64,
    /// Worker threads; 0 = one per core.
    pub threads: usize,
}

/// The candidate searches tuning tries: both patterns × every spacing × speed × extent.
pub const TUNE_SPACINGS: [f64; 4] = [10.0, 12.0, 14.0, 16.0];
pub const TUNE_SPEEDS: [f64; 5] = [20.0, 25.0, 30.0, 35.0, 39.0];
/// Extents relative to the offset range (30 m by default): inside it, at it, beyond it.
pub const TUNE_EXTENT_MARGINS: [f64; 3] = [-4.0, 0.0, 4.0];

/// SplitMix64 finaliser over (seed, stream, extra): the references' own derived seeds.
fn derive(seed: u64, stream: u64, extra: u64) -> u64 {
    let mut z = seed
        ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ extra.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

const STREAM_EPISODES: u64 = 0x7265_6631; // "ref1"
const STREAM_TUNING: u64 = 0x7475_6e65; // "tune"

/// Seed of the measured episodes of difficulty index `d`.
pub fn episode_seed(seed: u64, d: usize) -> u64 {
    derive(seed, STREAM_EPISODES, d as u64)
}

/// Seed of the tuning episodes of difficulty index `d` (disjoint from [`episode_seed`]'s).
pub fn tuning_seed(seed: u64, d: usize) -> u64 {
    derive(seed, STREAM_TUNING, d as u64)
}

/// The RNG of episode `k` of a stream.
fn episode_rng(stream_seed: u64, k: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(stream_seed);
    rng.set_stream(k as u64);
    rng
}

/// What one set of episodes plays: a policy with its search on a task.
#[derive(Clone, Copy, Debug)]
struct Cell {
    policy: Policy,
    task: TaskId,
    search: SearchConfig,
    /// The oracle's detection threshold (0 for the blind search).
    min_pixels: usize,
}

/// The scripted references' world: the drone and render configs and every task.
pub struct ReferenceWorld {
    drone: DroneConfig,
    curriculum: Curriculum,
    scenario: Scenario,
}

impl ReferenceWorld {
    pub fn new(drone: &DroneConfig, render: &RenderConfig) -> Result<Self> {
        let curriculum = full_curriculum(drone, render)?;
        let scenario = Scenario::new(drone, render, &curriculum)
            .context("while building the drone scenario")?;
        Ok(Self {
            drone: drone.clone(),
            curriculum,
            scenario,
        })
    }

    /// Every task as (difficulty name, fidelity name), fidelity-major like the curriculum.
    pub fn tasks(&self) -> Vec<(String, String)> {
        self.curriculum
            .tasks()
            .map(|t| {
                (
                    self.curriculum.difficulties()[t.difficulty].clone(),
                    self.curriculum.fidelities()[t.fidelity].clone(),
                )
            })
            .collect()
    }

    /// The task id and drone difficulty index of `difficulty`/`fidelity`.
    fn task(&self, difficulty: &str, fidelity: &str) -> Result<(TaskId, usize)> {
        let c = &self.curriculum;
        c.tasks()
            .find(|t| {
                c.difficulties()[t.difficulty] == difficulty
                    && c.fidelities()[t.fidelity] == fidelity
            })
            .map(|t| (t.id, self.scenario.tasks()[t.id.0].difficulty))
            .ok_or_else(|| {
                anyhow!(
                    "no task {difficulty}/{fidelity}: difficulties are {}, fidelities {}",
                    c.difficulties().join(", "),
                    c.fidelities().join(", ")
                )
            })
    }

    fn blind_env(&self) -> Result<DroneEnv> {
        Ok(DroneEnv::new(&self.drone, self.scenario.tasks())?)
    }

    fn camera_env(&self) -> Result<DroneEnv> {
        let mut v = self.scenario.envs(1)?;
        Ok(v.remove(0))
    }

    /// Episodes `0..n` of `cell` from stream `stream_seed`, in order, on `pool`.
    fn play(
        &self,
        cell: Cell,
        stream_seed: u64,
        n: usize,
        pool: &rayon::ThreadPool,
    ) -> Result<Vec<ScriptedEpisode>> {
        let Cell {
            policy,
            task,
            search,
            min_pixels,
        } = cell;
        pool.install(|| {
            (0..n)
                .into_par_iter()
                .map_init(
                    || match policy {
                        Policy::Blind => self.blind_env(),
                        Policy::Oracle => self.camera_env(),
                    },
                    |env, k| {
                        let env = env.as_mut().map_err(|e| anyhow!("{e:#}"))?;
                        let mut scripted = match policy {
                            Policy::Blind => Scripted::Blind(BlindSearch::new(&self.drone, search)),
                            Policy::Oracle => Scripted::Oracle(OracleDetector::new(
                                &self.drone,
                                search,
                                min_pixels,
                            )),
                        };
                        let mut rng = episode_rng(stream_seed, k);
                        Ok(run_episode(env, task, &mut scripted, &mut rng)?)
                    },
                )
                .collect()
        })
    }

    /// The best blind search for difficulty index `d` (task `task`) on the tuning stream: most
    /// successes, then the highest mean return.
    pub fn tune(
        &self,
        task: TaskId,
        d: usize,
        patterns: &[Pattern],
        seed: u64,
        episodes: usize,
        pool: &rayon::ThreadPool,
    ) -> Result<SearchConfig> {
        let range = self.drone.episode.offset_range;
        let mut candidates = Vec::new();
        for &pattern in patterns {
            for &spacing in &TUNE_SPACINGS {
                for &margin in &TUNE_EXTENT_MARGINS {
                    for &speed in &TUNE_SPEEDS {
                        candidates.push(SearchConfig {
                            pattern,
                            spacing,
                            extent: (range + margin).max(0.0),
                            speed,
                            ..SearchConfig::default()
                        });
                    }
                }
            }
        }
        self.best_of(
            Policy::Blind,
            task,
            &candidates,
            0,
            tuning_seed(seed, d),
            episodes,
            pool,
        )
    }

    /// The candidate of `searches` with which `policy` succeeds most on episodes `0..episodes`
    /// of `stream_seed`, then with the highest mean return; the first of equals.
    #[allow(clippy::too_many_arguments)]
    fn best_of(
        &self,
        policy: Policy,
        task: TaskId,
        searches: &[SearchConfig],
        min_pixels: usize,
        stream_seed: u64,
        episodes: usize,
        pool: &rayon::ThreadPool,
    ) -> Result<SearchConfig> {
        let mut best: Option<(u64, f64, SearchConfig)> = None;
        for &search in searches {
            let cell = Cell {
                policy,
                task,
                search,
                min_pixels,
            };
            let eps = self.play(cell, stream_seed, episodes, pool)?;
            let wins = eps.iter().filter(|e| e.reached).count() as u64;
            let ret = eps.iter().map(|e| e.episode_return).sum::<f64>() / eps.len().max(1) as f64;
            if best.is_none_or(|(w, r, _)| wins > w || (wins == w && ret > r)) {
                best = Some((wins, ret, search));
            }
        }
        Ok(best.map(|b| b.2).unwrap_or_default())
    }
}

/// Plays `policies` on `tasks` (difficulty, fidelity names) with `options`; one row per policy
/// and task, in the order given (policies outer).
pub fn references(
    world: &ReferenceWorld,
    policies: &[Policy],
    tasks: &[(String, String)],
    options: &ReferenceOptions,
) -> Result<Vec<ReferenceRow>> {
    if options.episodes == 0 {
        bail!("--episodes must be >= 1 (got 0)");
    }
    if policies.contains(&Policy::Oracle) && options.min_pixels < 2 {
        bail!(
            "--min-pixels must be >= 2 (got {}): one pixel can be a mixed edge sample",
            options.min_pixels
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()
        .context("while starting the reference threads")?;
    let mut tuned: Vec<(usize, SearchConfig)> = Vec::new();
    let mut rows = Vec::new();
    for &policy in policies {
        for (difficulty, fidelity) in tasks {
            let (task, d) = world.task(difficulty, fidelity)?;
            let search = match options.search {
                Some(s) => s,
                None => match tuned.iter().find(|(td, _)| *td == d) {
                    Some((_, s)) => *s,
                    None => {
                        let s = world.tune(
                            task,
                            d,
                            &options.patterns,
                            options.seed,
                            options.tune_episodes,
                            &pool,
                        )?;
                        tuned.push((d, s));
                        s
                    }
                },
            };
            let search = SearchConfig {
                camera_pitch: options.camera_pitch_deg.to_radians(),
                ..search
            };
            let min_pixels = match policy {
                Policy::Blind => 0,
                Policy::Oracle => options.min_pixels,
            };
            let search = if policy == Policy::Oracle && !options.oracle_spacings.is_empty() {
                let speed = TUNE_SPEEDS.iter().copied().fold(0.0, f64::max);
                let candidates: Vec<SearchConfig> = options
                    .patterns
                    .iter()
                    .flat_map(|&pattern| {
                        options
                            .oracle_spacings
                            .iter()
                            .map(move |&spacing| SearchConfig {
                                pattern,
                                spacing,
                                speed,
                                ..search
                            })
                    })
                    .collect();
                world.best_of(
                    policy,
                    task,
                    &candidates,
                    min_pixels,
                    tuning_seed(options.seed, d),
                    options.tune_episodes,
                    &pool,
                )?
            } else {
                search
            };
            let cell = Cell {
                policy,
                task,
                search,
                min_pixels,
            };
            let eps = world.play(cell, episode_seed(options.seed, d), options.episodes, &pool)?;
            rows.push(row_of(
                policy,
                difficulty,
                fidelity,
                &eps,
                search,
                min_pixels,
                options.seed,
            ));
        }
    }
    Ok(rows)
}

fn row_of(
    policy: Policy,
    difficulty: &str,
    fidelity: &str,
    eps: &[ScriptedEpisode],
    search: SearchConfig,
    min_pixels: usize,
    seed: u64,
) -> ReferenceRow {
    let n = eps.len() as u64;
    let successes = eps.iter().filter(|e| e.reached).count() as u64;
    let (lo, hi) = wilson(successes, n, Z_95);
    let returns: Vec<f64> = eps.iter().map(|e| e.episode_return).collect();
    let mean =
        |f: &dyn Fn(&ScriptedEpisode) -> f64| eps.iter().map(f).sum::<f64>() / n.max(1) as f64;
    ReferenceRow {
        policy: policy.name().to_string(),
        difficulty: difficulty.to_string(),
        fidelity: fidelity.to_string(),
        episodes: n,
        successes,
        success_rate: successes as f64 / n.max(1) as f64,
        success_lo: lo,
        success_hi: hi,
        mean_return: mean(&|e| e.episode_return),
        se_return: standard_error(&returns),
        mean_length: mean(&|e| e.length as f64),
        mean_time_limit: mean(&|e| e.time_limit as f64),
        detections: eps.iter().filter(|e| e.detected_at.is_some()).count() as u64,
        pattern: search.pattern.name().to_string(),
        spacing: search.spacing,
        extent: search.extent,
        speed: search.speed,
        min_pixels: min_pixels as u64,
        seed,
        camera_pitch_deg: search.camera_pitch.to_degrees(),
    }
}

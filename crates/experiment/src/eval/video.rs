//! `ficl eval --video`: a run's policy on its target difficulty at every fidelity level, as an
//! animated GIF. Each frame puts the camera image the policy sees (scaled up, nearest pixel)
//! beside a top-down map of the episode so far: the path, the true goal with its goal radius,
//! and the offset target the agent is told. RL users judge a policy by watching it.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use anyhow::{bail, Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::env::Env;
use ficl_core::vec_env::VecEnv;
use ficl_core::TaskId;
use ficl_drone::DroneEnv;
use ficl_report::plots::{err, init_font, FONT};
use ficl_report::top_down::{draw_map, MapEpisode, MapPanel};
use ficl_run_dir::trajectories::episode_paths;
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};
use plotters::prelude::*;

use crate::eval::load_checkpoint;
use crate::eval::trajectory::TrajectoryRecorder;
use crate::run::rollout::{evaluate_watched, EvalPlan};
use crate::run::runner::eval_seed;
use crate::run::scenario::{env_factory, full_curriculum};

/// Side of the camera view and of the map in a frame, pixels.
const PANEL: u32 = 256;
/// Height of the caption strip above them, pixels.
const CAPTION: u32 = 26;
/// At most this many frames per episode (longer episodes show every k-th step).
const FRAMES_PER_EPISODE: usize = 120;
const FRAME_MS: u32 = 60;
/// The last frame of each episode stays this long.
const HOLD_MS: u32 = 1200;

/// One recorded episode: its task label, positions and camera images step by step.
struct Take {
    label: String,
    path: MapEpisode,
    images: Vec<Vec<u8>>,
    reached: bool,
}

/// What `record_video` wrote: one line per task (label, episodes, mean return, successes).
pub struct VideoSummary {
    pub frames: usize,
    pub lines: Vec<String>,
}

/// Records `episodes` deterministic episodes of checkpoint `checkpoint` of the run in `dir` on
/// its target difficulty at each fidelity level (seeded as `ficl eval` seeds that task) and
/// writes them to `out` as one looping GIF.
pub fn record_video(
    dir: &Path,
    checkpoint: &str,
    episodes: usize,
    out: &Path,
    stop: &AtomicBool,
) -> Result<VideoSummary> {
    if episodes == 0 {
        bail!("--video-episodes must be >= 1");
    }
    let (_, config, mut student) = load_checkpoint(dir, checkpoint)?;
    let Some((h, w)) = camera_size(&config) else {
        bail!("the run's drone has no camera: there is nothing to film");
    };
    let run_curriculum = Curriculum::from_config(&config.curriculum)?;
    let target = run_curriculum
        .task(run_curriculum.target())
        .context("the run's target task")?;
    let difficulty = run_curriculum.difficulties()[target.difficulty].clone();
    let curriculum = full_curriculum(&config.drone, &config.render)?;
    let make_envs = env_factory(&config, &curriculum)?;
    let radius = config.drone.reward.goal_radius;

    let mut takes: Vec<Take> = Vec::new();
    let mut lines = Vec::new();
    let tasks: Vec<(TaskId, String)> = curriculum
        .tasks()
        .filter(|t| curriculum.difficulties()[t.difficulty] == difficulty)
        .map(|t| (t.id, curriculum.fidelities()[t.fidelity].clone()))
        .collect();
    for (id, fidelity) in tasks {
        let plan = EvalPlan {
            task: id,
            episodes,
            num_envs: 1,
            threads: 1,
            seed: eval_seed(config.run.seed) ^ (id.0 as u64 + 1),
            blank_camera: None,
        };
        let mut recorder = TrajectoryRecorder::new(episodes);
        let mut images: Vec<Vec<u8>> = Vec::new();
        let mut ends: Vec<bool> = Vec::new();
        let watch = &mut |round: usize, vec: &VecEnv<DroneEnv>, moved: &[bool]| {
            if moved[0] {
                recorder.watch(round, vec, moved);
                images.push(vec.images()[..h * w * 3].to_vec());
                if !vec.active()[0] {
                    ends.push(vec.envs().next().is_some_and(|e| e.goal_reached()));
                }
            }
        };
        let Some(stats) = evaluate_watched(&mut student, &*make_envs, &plan, stop, watch)? else {
            bail!("interrupted");
        };
        lines.push(format!(
            "{difficulty}/{fidelity}: {} episode(s), mean return {:.4}, reached the goal in {:.0}%",
            stats.episodes,
            stats.mean_return,
            100.0 * stats.success_rate
        ));
        let mut rest = images.into_iter();
        for (k, p) in episode_paths(&recorder.rows).into_iter().enumerate() {
            let n = p.points.len();
            takes.push(Take {
                label: format!("{difficulty}/{fidelity}, episode {}", k + 1),
                path: MapEpisode {
                    points: p.points.iter().map(|q| (q[0], q[1])).collect(),
                    goal: (p.goal[0], p.goal[1]),
                    target: (p.target[0], p.target[1]),
                },
                images: rest.by_ref().take(n).collect(),
                reached: ends.get(k).copied().unwrap_or(false),
            });
        }
    }
    let frames = write_gif(out, &takes, (h, w), radius)?;
    Ok(VideoSummary { frames, lines })
}

/// The camera's (height, width) of a run's config, if its drone has one.
fn camera_size(config: &crate::config::ExperimentConfig) -> Option<(usize, usize)> {
    crate::run::scenario::obs_spec(&config.drone).image
}

/// Draws and encodes every take's frames; returns the number of frames.
fn write_gif(out: &Path, takes: &[Take], camera: (usize, usize), radius: f64) -> Result<usize> {
    init_font();
    let file =
        std::fs::File::create(out).with_context(|| format!("while creating {}", out.display()))?;
    let mut encoder = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    encoder.set_repeat(Repeat::Infinite)?;
    let mut count = 0;
    for take in takes {
        let n = take.images.len();
        let stride = n.div_ceil(FRAMES_PER_EPISODE).max(1);
        let mut steps: Vec<usize> = (0..n).step_by(stride).collect();
        if steps.last() != Some(&(n - 1)) {
            steps.push(n - 1);
        }
        for &t in &steps {
            let last = t + 1 == n;
            let rgb = draw_frame(take, t, camera, radius, last)?;
            let rgba = to_rgba(&rgb, 2 * PANEL, PANEL + CAPTION);
            let ms = if last { HOLD_MS } else { FRAME_MS };
            encoder
                .encode_frame(Frame::from_parts(
                    rgba,
                    0,
                    0,
                    Delay::from_numer_denom_ms(ms, 1),
                ))
                .with_context(|| format!("while writing {}", out.display()))?;
            count += 1;
        }
    }
    Ok(count)
}

/// Frame `t` of `take` as RGB pixels: caption on top, camera left, map right.
fn draw_frame(
    take: &Take,
    t: usize,
    (h, w): (usize, usize),
    radius: f64,
    last: bool,
) -> Result<Vec<u8>> {
    let (fw, fh) = (2 * PANEL, PANEL + CAPTION);
    let mut buf = vec![255u8; (fw * fh * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (fw, fh)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, body) = root.split_vertically(CAPTION);
        let outcome = match (last, take.reached) {
            (true, true) => " — goal reached",
            (true, false) => " — episode over",
            _ => "",
        };
        top.draw_text(
            &format!("{}, step {t}{outcome}", take.label),
            &(FONT, 16).into_font().color(&BLACK),
            (8, 4),
        )
        .map_err(err)?;
        let (_, map_area) = body.split_horizontally(PANEL);
        let panel = MapPanel {
            label: String::new(),
            episodes: vec![MapEpisode {
                points: take.path.points[..=t.min(take.path.points.len() - 1)].to_vec(),
                ..take.path.clone()
            }],
            goal_radius: radius,
        };
        draw_map(&map_area, &panel)?;
        root.present().map_err(err)?;
    }
    // The camera, nearest-pixel scaled into the left square.
    let image = &take.images[t];
    for y in 0..PANEL as usize {
        let sy = y * h / PANEL as usize;
        for x in 0..PANEL as usize {
            let sx = x * w / PANEL as usize;
            let src = (sy * w + sx) * 3;
            let dst = (((CAPTION as usize + y) * fw as usize) + x) * 3;
            buf[dst..dst + 3].copy_from_slice(&image[src..src + 3]);
        }
    }
    Ok(buf)
}

fn to_rgba(rgb: &[u8], w: u32, h: u32) -> RgbaImage {
    let mut rgba = Vec::with_capacity(rgb.len() / 3 * 4);
    for px in rgb.chunks_exact(3) {
        rgba.extend_from_slice(&[px[0], px[1], px[2], 255]);
    }
    RgbaImage::from_raw(w, h, rgba).expect("w·h·4 bytes")
}

//! `ficl trace`: run one drone episode from a CSV of actions and print the trajectory as CSV.
//!
//! The debugging tool for dynamics and reward, and how they are checked against other
//! implementations: no rendering, no agent. Input: one action per line, 5 comma-separated numbers
//! (x, y, z thrust, pitch rate, yaw rate), no header; blank lines are skipped. Output (stdout):
//! the header `t,x,y,z,vx,vy,vz,pitch,yaw,reward,distance,terminated,truncated` and one row per
//! step with the values after the step, `t` from 1, stopping at termination, truncation or the end
//! of the actions. Positions are the drone's true world positions (not the offset observation);
//! numbers are printed in Rust's shortest round-trip form, flags as 0/1. The episode's goal,
//! offsets and Tmax go to stderr.

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use ficl_core::env::Env;
use ficl_core::{Task, TaskId};
use ficl_drone::{DroneConfig, DroneEnv, ACTION_LEN, OBS_LEN};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[derive(clap::Args)]
pub struct TraceArgs {
    /// Difficulty level by name (the default levels: near, mid, far).
    #[arg(long)]
    difficulty: String,
    /// Seed of the episode's random goal and offsets (ChaCha8).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Override the sampled goal position: X,Y,Z in m.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    goal: Option<[f64; 3]>,
    /// Override the sampled observation offsets: X,Y,Z in m.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    offset: Option<[f64; 3]>,
    /// CSV file of actions, one per line (5 numbers, no header); `-` reads stdin.
    #[arg(long)]
    actions: PathBuf,
    /// Drone config as TOML (the fields of the `[drone]` table); default: the thesis values.
    #[arg(long)]
    config: Option<PathBuf>,
}

fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected X,Y,Z (3 comma-separated numbers), got {s:?}"
        ));
    }
    let mut v = [0.0; 3];
    for (dst, p) in v.iter_mut().zip(&parts) {
        *dst = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{p:?} is not a finite number"))?;
    }
    Ok(v)
}

fn load_config(path: &Option<PathBuf>) -> Result<DroneConfig> {
    let Some(path) = path else {
        return Ok(DroneConfig::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("while reading the drone config {}", path.display()))?;
    let config: DroneConfig = toml::from_str(&text)
        .with_context(|| format!("while parsing the drone config {}", path.display()))?;
    config.validate()?;
    Ok(config)
}

/// Parse the actions CSV: `(line number, action)` for every non-blank line.
fn parse_actions(text: &str, name: &str) -> Result<Vec<(usize, [f32; ACTION_LEN])>> {
    let mut actions = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != ACTION_LEN {
            bail!(
                "{name} line {}: expected {ACTION_LEN} comma-separated numbers, got {}",
                i + 1,
                fields.len()
            );
        }
        let mut a = [0.0f32; ACTION_LEN];
        for (c, (dst, f)) in a.iter_mut().zip(&fields).enumerate() {
            *dst = f.parse().map_err(|_| {
                anyhow::anyhow!(
                    "{name} line {}: field {} ({f:?}) is not a number",
                    i + 1,
                    c + 1
                )
            })?;
        }
        actions.push((i + 1, a));
    }
    Ok(actions)
}

pub fn run(args: TraceArgs) -> Result<()> {
    let config = load_config(&args.config)?;
    let Some(difficulty) = config.difficulty_index(&args.difficulty) else {
        let names: Vec<&str> = config
            .difficulties
            .iter()
            .map(|l| l.name.as_str())
            .collect();
        bail!(
            "unknown difficulty {:?} (known: {})",
            args.difficulty,
            names.join(", ")
        );
    };
    let name = args.actions.display().to_string();
    let text = if name == "-" {
        std::io::read_to_string(std::io::stdin()).context("while reading actions from stdin")?
    } else {
        std::fs::read_to_string(&args.actions)
            .with_context(|| format!("while reading the actions file {name}"))?
    };
    let actions = parse_actions(&text, &name)?;

    let task = TaskId(0);
    let tasks = [Task {
        id: task,
        difficulty,
        fidelity: 0,
    }];
    let mut env = DroneEnv::new(&config, &tasks)?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut params = env.sample_episode(task, &mut rng)?;
    if let Some(goal) = args.goal {
        params.goal = goal;
    }
    if let Some(offset) = args.offset {
        params.offset = offset;
    }
    let mut obs = [0.0f32; OBS_LEN];
    env.reset_with(task, params, &mut obs, &mut [])?;
    let [gx, gy, gz] = params.goal;
    let [sx, sy, sz] = params.offset;
    eprintln!(
        "goal = {gx},{gy},{gz}; offset = {sx},{sy},{sz}; d0 = {}; Tmax = {}",
        env.distance(),
        env.physics_time_limit()
    );

    let stdout = std::io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    writeln!(
        out,
        "t,x,y,z,vx,vy,vz,pitch,yaw,reward,distance,terminated,truncated"
    )?;
    for (line, action) in &actions {
        let step = env
            .step(action, &mut obs, &mut [])
            .with_context(|| format!("{name} line {line}"))?;
        let s = env.state();
        let [x, y, z] = s.position;
        let [vx, vy, vz] = s.velocity;
        writeln!(
            out,
            "{},{x},{y},{z},{vx},{vy},{vz},{},{},{},{},{},{}",
            env.elapsed(),
            s.pitch,
            s.yaw,
            step.reward,
            env.distance(),
            u8::from(step.terminated),
            u8::from(step.truncated)
        )?;
        if step.done() {
            break;
        }
    }
    out.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_vectors_and_actions() {
        assert_eq!(parse_vec3("45, -1.5,0"), Ok([45.0, -1.5, 0.0]));
        assert!(parse_vec3("1,2").is_err());
        assert!(parse_vec3("1,2,nan").is_err());
        let a = parse_actions("1,0,0,0,0\n\n0.5,-1,0,0,1\n", "a.csv").unwrap();
        assert_eq!(a.len(), 2);
        assert_eq!(a[1], (3, [0.5, -1.0, 0.0, 0.0, 1.0]));
        let e = parse_actions("1,0,0,0\n", "a.csv").unwrap_err().to_string();
        assert_eq!(e, "a.csv line 1: expected 5 comma-separated numbers, got 4");
        let e = parse_actions("1,0,x,0,0\n", "a.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "a.csv line 1: field 3 (\"x\") is not a number");
    }
}

//! `ficl teacher replay`, `sim` and `bench`: research tools for the curriculum teacher.
//!
//! - `replay` feeds a run's teacher log (JSON lines of outcomes) to a teacher built from a
//!   config and prints the teacher's Q-values and probabilities after each event, so a run's
//!   teacher can be audited against docs/method.md §3 by hand.
//! - `sim` drives a teacher against a synthetic student (`ficl_teacher_lab::synthetic`) and
//!   writes a CSV per iteration, to tune α, β, τ and the window without training an agent.
//! - `bench` runs every teacher of a bench config over many seeds of a synthetic student on the
//!   iteration or episode schedule (`ficl_teacher_lab::bench`), writes `teacher-bench.csv` and
//!   prints the table.
//!
//! This module only reads files, parses and prints; all the logic lives in ficl-core
//! (the teachers) and ficl-teacher-lab (the synthetic students and the bench).

use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use ficl_core::{build_teacher, Curriculum, CurriculumConfig, Outcome, TaskId, TeacherConfig};
use ficl_teacher_lab::bench::{self, BenchConfig};
use ficl_teacher_lab::synthetic::{SimConfig, Simulation};
use serde::{Deserialize, Serialize};

#[derive(clap::Subcommand)]
pub enum TeacherCommand {
    /// Replay a teacher log: print the teacher's q and p after each event (JSON lines).
    Replay(ReplayArgs),
    /// Run a teacher against synthetic students and write p and q per iteration as CSV.
    Sim(SimArgs),
    /// Score every teacher of a bench config over many seeds of a synthetic student.
    Bench(BenchArgs),
}

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// TOML with [curriculum] and [teacher] tables (other top-level tables, as in a run's
    /// config.toml, are ignored).
    #[arg(long)]
    config: PathBuf,
    /// JSON lines `{"task": 3, "iteration": 7, "mean_return": 0.05, "cost": 0.01}`; `-` = stdin.
    #[arg(long)]
    events: PathBuf,
}

#[derive(clap::Args)]
pub struct SimArgs {
    /// Sim config: seed, iterations, [curriculum], [teacher], [student].
    #[arg(long)]
    config: PathBuf,
    /// Where to write the CSV (default: stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the config's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Override the config's number of iterations.
    #[arg(long)]
    iterations: Option<u64>,
}

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Bench config: budget, [curriculum], [schedule], [student], [episodes], [[entry]]s.
    #[arg(long)]
    config: PathBuf,
    /// Seeds per teacher (default: the config's `seeds`).
    #[arg(long)]
    seeds: Option<u64>,
    /// Directory to write teacher-bench.csv into (created if missing).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(cmd: TeacherCommand) -> Result<()> {
    match cmd {
        TeacherCommand::Replay(args) => replay(&args),
        TeacherCommand::Sim(args) => sim(&args),
        TeacherCommand::Bench(args) => run_bench(&args),
    }
}

/// The tables `replay` needs; both are required so that a misspelt table name is an error.
#[derive(Deserialize)]
struct ReplayConfig {
    curriculum: CurriculumConfig,
    teacher: TeacherConfig,
}

/// One line of the events file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Event {
    task: usize,
    iteration: u64,
    mean_return: f64,
    cost: f64,
}

/// One line of replay output.
#[derive(Serialize)]
struct Snapshot<'a> {
    iteration: u64,
    task: usize,
    q: &'a [f64],
    p: &'a [f64],
    costs: &'a [f64],
}

fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("invalid config {}", path.display()))
}

/// serde_json appends "at line 1 column N" — meaningless for a one-line document.
fn json_message(e: &serde_json::Error) -> String {
    let s = e.to_string();
    match s.rfind(" at line ") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

fn replay(args: &ReplayArgs) -> Result<()> {
    let config: ReplayConfig = read_toml(&args.config)?;
    let ctx = || format!("invalid config {}", args.config.display());
    let curriculum = Curriculum::from_config(&config.curriculum).with_context(ctx)?;
    let mut teacher = build_teacher(&config.teacher, &curriculum).with_context(ctx)?;

    let (name, input): (String, Box<dyn Read>) = if args.events.as_os_str() == "-" {
        ("stdin".into(), Box::new(io::stdin()))
    } else {
        let f = File::open(&args.events)
            .with_context(|| format!("cannot read events {}", args.events.display()))?;
        (args.events.display().to_string(), Box::new(f))
    };
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    for (i, line) in BufReader::new(input).lines().enumerate() {
        let n = i + 1;
        let line = line.with_context(|| format!("cannot read {name} line {n}"))?;
        if line.trim().is_empty() {
            continue;
        }
        let event: Event = serde_json::from_str(&line)
            .map_err(|e| anyhow::anyhow!("{name} line {n}: {}", json_message(&e)))?;
        let outcome = Outcome {
            task: TaskId(event.task),
            iteration: event.iteration,
            mean_return: event.mean_return,
            cost: event.cost,
        };
        if let Err(e) = outcome.validate(curriculum.len()) {
            bail!("{name} line {n}: {e}");
        }
        teacher.observe(&outcome);
        let snap = Snapshot {
            iteration: event.iteration,
            task: event.task,
            q: &teacher.q_values(),
            p: &teacher.probabilities(),
            costs: &teacher.costs(),
        };
        serde_json::to_writer(&mut out, &snap)?;
        writeln!(out)?;
    }
    out.flush()?;
    Ok(())
}

fn sim(args: &SimArgs) -> Result<()> {
    let mut config: SimConfig = read_toml(&args.config)?;
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(iterations) = args.iterations {
        config.iterations = iterations;
    }
    let mut sim = Simulation::new(&config)
        .with_context(|| format!("invalid config {}", args.config.display()))?;
    let mut out: Box<dyn Write> = match &args.out {
        Some(path) => Box::new(BufWriter::new(
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?,
        )),
        None => Box::new(BufWriter::new(io::stdout().lock())),
    };
    let n = sim.curriculum.len();
    let mut header = String::from("iteration,task,mean_return,cost");
    for prefix in ["p", "q"] {
        for id in 0..n {
            header.push_str(&format!(",{prefix}_{id}"));
        }
    }
    writeln!(out, "{header}")?;
    for _ in 0..config.iterations {
        let row = sim.step();
        let mut line = format!(
            "{},{},{},{}",
            row.iteration, row.task, row.mean_return, row.cost
        );
        for v in row.p.iter().chain(&row.q) {
            line.push_str(&format!(",{v}"));
        }
        writeln!(out, "{line}")?;
    }
    out.flush()?;
    Ok(())
}

fn run_bench(args: &BenchArgs) -> Result<()> {
    let config: BenchConfig = read_toml(&args.config)?;
    let rows = bench::bench(&config, args.seeds)
        .with_context(|| format!("invalid config {}", args.config.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let path = args.out.join("teacher-bench.csv");
    std::fs::write(&path, bench::csv(&rows))
        .with_context(|| format!("cannot write {}", path.display()))?;
    print!("{}", bench::table(&rows));
    eprintln!("wrote {}", path.display());
    Ok(())
}

//! Nothing lost, whatever happens: `ficl train` killed with SIGKILL or cut by a
//! simulated power loss at write points spread over its life, stopped by a full disk or by a
//! NaN, then resumed, must end with the run directory an uninterrupted run of the same seed
//! writes; and a second writer is refused.
//!
//! The runs use `ficl-faulty`, the `ficl` command line with this crate's hooks installed
//! (`FICL_FAULT`, see the crate doc); without `FICL_FAULT` it is `ficl`: `kill@N` SIGKILLs the process at its `N`-th write point (inside a
//! CSV append, between the logs' fsync and a checkpoint, inside a checkpoint's temp file, after
//! its rename), `powerloss@N` first drops every byte not yet fsynced, `enospc@NAME#K` fills
//! the disk at the `K`-th point named `NAME`, `nan@I` poisons the `I`-th PPO update.
//!
//! The runs: configs/smoke.toml's ficl with fixed costs (bit-identical runs), learning-rate
//! annealing off, 4 iterations, evaluations at 0, 2 and 4; with the episode schedule (episodes
//! in progress at every cut) and the iteration schedule. CI tries 26 points (20 kills and 6
//! power losses on the episode schedule, plus 6 kills on the iteration schedule);
//! `FICL_CRASH_POINTS=all` (scripts/crash-points.sh) tries every point of both, both ways.
//!
//! **The closed list of differences** from the uninterrupted run: the TensorBoard event files'
//! names (`events.out.tfevents.<unix-seconds>.<host>`, one per leg) and the `wall_time` of each
//! event; and the agent's bytes inside checkpoints, compared by content instead of byte for byte
//! because burn's random per-process `ParamId`s are in them ([`assert_same_checkpoint`]). Every
//! other byte of every file is compared, and the events' (step, tag, value) sequence, read across
//! a run's event files in the order they were created.

use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn ficl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ficl-faulty"))
}

fn smoke() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/smoke.toml")
}

const FIXED: &str = "run.cost_regime={ sample_s_per_step = { LF1 = 0.001, LF2 = 0.002, HF = 0.005 }, update_s_per_step = 0.0001 }";

/// The wall-clock fields that may differ (see the module doc): nothing else may.
const WALL_CLOCK_FIELDS: [&str; 4] = [
    "event file names",
    "event wall_time",
    "burn ParamIds in the agent's checkpoint bytes",
    "legs.csv (a row per leg that ended: its wall time and machine figure)",
];

#[derive(Clone, Copy, Debug)]
enum Schedule {
    Episode,
    Iteration,
}

/// `ficl train` of the test run into `out`, with `fault` in `FICL_FAULT` (empty: none).
fn train(out: &Path, schedule: Schedule, fault: &str) -> Output {
    let mut cmd = ficl();
    cmd.args(["train", "--no-progress", "--method", "ficl", "--seed", "6"])
        .arg("--config")
        .arg(smoke())
        .arg("--out")
        .arg(out)
        .args(["--set", FIXED, "--set", "ppo.anneal_lr=false"])
        .args(["--set", "run.budget.iterations=4"]);
    if let Schedule::Episode = schedule {
        cmd.args([
            "--set",
            "run.schedule=episode",
            "--set",
            "run.rollout_steps=48",
        ]);
    }
    if !fault.is_empty() {
        cmd.env("FICL_FAULT", fault);
    }
    cmd.output().expect("ficl runs")
}

fn resume(dir: &Path, sets: &[&str]) -> Output {
    let mut cmd = ficl();
    cmd.args(["train", "--no-progress", "--resume"]).arg(dir);
    for s in sets {
        cmd.args(["--set", s]);
    }
    cmd.output().expect("ficl runs")
}

fn ok(out: Output, what: &str) -> Output {
    assert!(
        out.status.success(),
        "{what} failed: {}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn the_run_dir(out: &Path) -> PathBuf {
    let dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(dirs.len(), 1, "one run directory in {}", out.display());
    dirs[0].clone()
}

fn is_event_file(rel: &str) -> bool {
    rel.starts_with("events.out.tfevents.")
}

/// Every file of a run directory but its event files and `legs.csv`: relative path → bytes.
fn files_of(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                if !is_event_file(&rel) && rel != "legs.csv" {
                    out.insert(rel, std::fs::read(&p).unwrap());
                }
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The scalars of a run's event files, in creation order, without their wall times.
fn scalars_of(dir: &Path) -> Vec<(i64, String, u32)> {
    let mut files: Vec<(u64, u64, PathBuf)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let name = p.file_name()?.to_string_lossy().into_owned();
            let rest = name.strip_prefix("events.out.tfevents.")?;
            let secs: u64 = rest.split('.').next()?.parse().ok()?;
            // `<secs>.<host>` or `<secs>.<host>.<n>` when a name was taken in the same second.
            let n = rest
                .rsplit('.')
                .next()
                .and_then(|s| s.parse().ok())
                .filter(|_| rest.matches('.').count() >= 2)
                .unwrap_or(0);
            Some((secs, n, p))
        })
        .collect();
    files.sort();
    let mut out = Vec::new();
    for (_, _, f) in files {
        for ev in ficl_tensorboard::read_events(&f).unwrap() {
            out.extend(
                ev.scalars()
                    .into_iter()
                    .map(|(tag, step, x)| (step, tag, x.to_bits())),
            );
        }
    }
    out
}

/// `got` holds what `reference` holds, byte for byte, outside [`WALL_CLOCK_FIELDS`].
fn assert_same_run(reference: &Path, got: &Path, label: &str) {
    let (a, b) = (files_of(reference), files_of(got));
    let names = |m: &BTreeMap<String, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "{label}: the run directory's files");
    for (name, bytes) in &a {
        if name.ends_with(".ckpt") {
            assert_same_checkpoint(bytes, &b[name], &format!("{label}: {name}"));
            continue;
        }
        if *bytes != b[name] {
            let (x, y) = (
                String::from_utf8_lossy(bytes),
                String::from_utf8_lossy(&b[name]),
            );
            let line = x.lines().zip(y.lines()).position(|(p, q)| p != q);
            panic!(
                "{label}: {name} differs from the uninterrupted run (first at line {:?}; {} vs {} bytes; allowed to differ: {WALL_CLOCK_FIELDS:?})",
                line.map(|l| l + 1),
                bytes.len(),
                b[name].len()
            );
        }
    }
    assert_eq!(
        scalars_of(reference),
        scalars_of(got),
        "{label}: TensorBoard scalars"
    );
    let last_stop = |dir: &Path| {
        let legs = ficl_run_dir::legs::read_legs(dir).unwrap();
        legs.last().map(|l| l.stop_reason.clone())
    };
    assert_eq!(
        last_stop(reference),
        last_stop(got),
        "{label}: the last leg's stop reason in legs.csv"
    );
}

/// Two checkpoints hold the same run state and the same agent. The agent's bytes are compared
/// by what they hold, not byte for byte: burn gives every parameter a random `ParamId` per
/// process, which its records carry (two uninterrupted runs of one seed differ there too).
/// What is compared: the runner state exactly, the agent's header (shapes, update count,
/// `[network]`, `[ppo]`), and its deterministic and sampled actions, log-probabilities and
/// values on fixed observations (parameters, normaliser statistics and RNG position); Adam's
/// moments are checked only through the resumed iterations' rows, which they decide.
fn assert_same_checkpoint(a: &[u8], b: &[u8], label: &str) {
    use ficl_experiment::run::checkpoint::decode;
    let ((sa, ba), (sb, bb)) = (decode(a).unwrap(), decode(b).unwrap());
    assert_eq!(sa, sb, "{label}: runner state");
    let header = |bytes: &[u8]| {
        let len = u64::from_le_bytes(bytes[8..16].try_into().unwrap()) as usize;
        bytes[16..16 + len].to_vec()
    };
    assert_eq!(header(ba), header(bb), "{label}: the agent's header");
    let (mut x, mut y) = (
        ficl_agent::Agent::from_bytes(ba).unwrap(),
        ficl_agent::Agent::from_bytes(bb).unwrap(),
    );
    let spec = x.obs_spec();
    let n = 3;
    let vectors: Vec<f32> = (0..n * spec.vector_len)
        .map(|i| (i as f32 * 0.37).sin())
        .collect();
    let pixels = spec.image.map_or(0, |(h, w)| h * w * 3);
    let images: Vec<u8> = (0..n * pixels).map(|i| (i * 31 % 251) as u8).collect();
    for deterministic in [true, false, false] {
        let (p, q) = (
            x.act(&vectors, &images, n, deterministic).unwrap(),
            y.act(&vectors, &images, n, deterministic).unwrap(),
        );
        assert_eq!(
            (&p.actions, &p.samples, &p.log_probs, &p.values),
            (&q.actions, &q.samples, &q.log_probs, &q.values),
            "{label}: the agent's actions (deterministic: {deterministic})"
        );
    }
}

/// The write points of an uninterrupted run, `(name, file)` (`ficl-fault: point <n> <name> <file>`).
fn traced_points(stderr: &[u8]) -> Vec<(String, String)> {
    String::from_utf8_lossy(stderr)
        .lines()
        .filter_map(|l| l.strip_prefix("ficl-fault: point "))
        .map(|l| {
            let mut f = l.splitn(3, ' ').skip(1);
            let name = f.next().unwrap_or_default().to_string();
            (name, f.next().unwrap_or_default().to_string())
        })
        .collect()
}

/// `NAME#K` for the second point named `name` after the first `last` checkpoint is in place
/// (so that there is a checkpoint to resume from).
fn named_after_first_checkpoint(points: &[(String, String)], name: &str) -> String {
    let first = points
        .iter()
        .position(|(n, f)| n == "atomic.renamed" && f.ends_with("last.ckpt"))
        .unwrap();
    let before = points[..=first].iter().filter(|(n, _)| n == name).count();
    format!("{name}#{}", before + 2)
}

/// `k` points spread evenly over `1..=n`.
fn spread(n: usize, k: usize) -> Vec<usize> {
    if k >= n {
        return (1..=n).collect();
    }
    let mut v: Vec<usize> = (0..k).map(|i| 1 + i * (n - 1) / (k - 1).max(1)).collect();
    v.dedup();
    v
}

/// Kills (or power-cuts) a run at point `n`, resumes it (or, killed before its first
/// checkpoint, starts it again, as the refusal says), and compares it with `reference`.
fn crash_and_resume(reference: &Path, schedule: Schedule, fault: &str) -> &'static str {
    let tmp = tempfile::tempdir().unwrap();
    let out = train(tmp.path(), schedule, fault);
    assert_eq!(
        out.status.signal(),
        Some(9),
        "{fault}: expected a SIGKILL, got {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = the_run_dir(tmp.path());
    let how = if dir.join("checkpoints/last.ckpt").is_file() {
        ok(resume(&dir, &[]), &format!("resume after {fault}"));
        "resumed"
    } else {
        let refused = resume(&dir, &[]);
        let msg = String::from_utf8_lossy(&refused.stderr);
        // Before the first checkpoint (or before config.toml itself) there is nothing to
        // resume, and the refusal says so.
        assert!(
            !refused.status.success()
                && (msg.contains("start it again") || msg.contains("config.toml")),
            "{fault}: {msg}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
        ok(train(tmp.path(), schedule, ""), "the fresh start");
        "started again"
    };
    assert_same_run(reference, &the_run_dir(tmp.path()), fault);
    how
}

fn crash_points(schedule: Schedule, kills: usize, power_losses: usize) {
    let t0 = Instant::now();
    let reference = tempfile::tempdir().unwrap();
    let out = ok(
        train(reference.path(), schedule, "trace"),
        "the reference run",
    );
    let points = traced_points(&out.stderr);
    let reference = the_run_dir(reference.path());
    let all = std::env::var("FICL_CRASH_POINTS").is_ok_and(|v| v == "all");
    let (kills, power_losses) = if all {
        (points.len(), points.len())
    } else {
        (kills, power_losses)
    };
    let mut tried = Vec::new();
    // Kills spread over the run's life, and then at the first point of every kind the spread
    // missed (a run writing more rows moves the spread), so each kind is always tried.
    let mut at = spread(points.len(), kills);
    if kills >= 20 {
        for must in REQUIRED_POINTS {
            if !at.iter().any(|&n| points[n - 1].0 == must) {
                if let Some(k) = points.iter().position(|(name, _)| name == must) {
                    at.push(k + 1);
                }
            }
        }
    }
    for n in at {
        let how = crash_and_resume(&reference, schedule, &format!("kill@{n}"));
        tried.push(format!("kill@{n} ({}, {how})", points[n - 1].0));
    }
    // Power losses where they can lose something: inside appends and around checkpoints.
    for n in spread(points.len(), power_losses) {
        let how = crash_and_resume(&reference, schedule, &format!("powerloss@{n}"));
        tried.push(format!("powerloss@{n} ({}, {how})", points[n - 1].0));
    }
    eprintln!(
        "{schedule:?} schedule: {} write points; {} faults tried, 0 differences outside {WALL_CLOCK_FIELDS:?}, in {:.0} s: {}",
        points.len(),
        tried.len(),
        t0.elapsed().as_secs_f64(),
        tried.join(", ")
    );
    let names: std::collections::BTreeSet<&str> = tried
        .iter()
        .filter_map(|t| t.split(['(', ',']).nth(1))
        .collect();
    if kills >= 20 {
        for must in REQUIRED_POINTS {
            assert!(names.contains(must), "no fault landed at {must}: {names:?}");
        }
    }
}

/// The write points every crash-point test kills the run at, at least once each.
const REQUIRED_POINTS: [&str; 5] = [
    "csv.half",
    "atomic.half",
    "atomic.synced",
    "atomic.renamed",
    "sync",
];

#[test]
fn crash_points_episode_schedule_resume_to_the_uninterrupted_run() {
    crash_points(Schedule::Episode, 20, 6);
}

#[test]
fn crash_points_iteration_schedule_resume_to_the_uninterrupted_run() {
    crash_points(Schedule::Iteration, 6, 0);
}

#[test]
fn a_full_disk_stops_the_run_with_its_reason_keeps_what_was_written_and_resume_finishes() {
    let t0 = Instant::now();
    let reference = tempfile::tempdir().unwrap();
    let out = ok(
        train(reference.path(), Schedule::Episode, "trace"),
        "the reference run",
    );
    let points = traced_points(&out.stderr);
    let reference = the_run_dir(reference.path());
    // Inside a CSV append, before the logs' fsync, inside the temp file of a checkpoint, and
    // between a checkpoint's fsync and its rename.
    let names = [
        "csv.before",
        "csv.half",
        "sync",
        "atomic.half",
        "atomic.synced",
    ];
    for name in names {
        let fault = format!("enospc@{}", named_after_first_checkpoint(&points, name));
        let tmp = tempfile::tempdir().unwrap();
        let out = train(tmp.path(), Schedule::Episode, &fault);
        let msg = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{fault}: {msg}");
        assert!(msg.contains("the disk is full while"), "{fault}: {msg}");
        assert!(msg.contains("stopped at iteration"), "{fault}: {msg}");
        let dir = the_run_dir(tmp.path());
        let (state, _) =
            ficl_experiment::run::checkpoint::read(&dir.join("checkpoints/last.ckpt")).unwrap();
        let rows = ficl_run_dir::metrics::read_iterations(&dir.join("iterations.csv")).unwrap();
        assert!(
            rows.len() as u64 >= state.iteration,
            "{fault}: the rows up to the checkpoint are there"
        );
        let temps: Vec<_> = std::fs::read_dir(dir.join("checkpoints"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n.to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(
            temps.is_empty(),
            "{fault}: a failed write leaves no temp file"
        );
        ok(resume(&dir, &[]), &format!("resume after {fault}"));
        assert_same_run(&reference, &dir, &fault);
    }
    eprintln!(
        "disk full at {names:?}: each stopped with its reason, resumed to the uninterrupted run, in {:.0} s",
        t0.elapsed().as_secs_f64()
    );
}

#[test]
fn a_nan_stops_the_run_naming_iteration_and_tensor_and_it_resumes_with_a_lower_learning_rate() {
    let tmp = tempfile::tempdir().unwrap();
    let out = train(tmp.path(), Schedule::Iteration, "nan@3");
    let msg = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{msg}");
    assert!(msg.contains("stopped at iteration 3"), "{msg}");
    assert!(msg.contains("PPO update of iteration 3 failed"), "{msg}");
    assert!(msg.contains("non-finite value in "), "{msg}");
    assert!(msg.contains("(epoch 0, minibatch 0)"), "{msg}");
    let dir = the_run_dir(tmp.path());
    let (state, _) =
        ficl_experiment::run::checkpoint::read(&dir.join("checkpoints/last.ckpt")).unwrap();
    assert_eq!(state.iteration, 2, "the last good checkpoint");
    let rows = ficl_run_dir::metrics::read_iterations(&dir.join("iterations.csv")).unwrap();
    assert_eq!(rows.len(), 2);
    ok(
        resume(&dir, &["ppo.learning_rate=0.0001"]),
        "resume with a lower learning rate",
    );
    let rows = ficl_run_dir::metrics::read_iterations(&dir.join("iterations.csv")).unwrap();
    let its: Vec<u64> = rows.iter().map(|r| r.iteration).collect();
    assert_eq!(its, vec![1, 2, 3, 4]);
    assert_eq!(
        rows[3].update.learning_rate, 0.0001,
        "iterations 3 and 4 ran with it"
    );
    assert_ne!(rows[1].update.learning_rate, 0.0001);
    let settings = std::fs::read_to_string(dir.join("settings.csv")).unwrap();
    let lines: Vec<&str> = settings.lines().collect();
    assert_eq!(lines[0], "from_iteration,utc,set");
    assert!(
        lines[1].starts_with("3,20") && lines[1].ends_with(",ppo.learning_rate=0.0001"),
        "{settings}"
    );
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(config.contains("learning_rate = 0.0001"), "{config}");
}

#[test]
fn a_second_writer_is_refused_naming_the_first_and_a_dead_ones_lock_is_taken_over() {
    let tmp = tempfile::tempdir().unwrap();
    let mut child = ficl()
        .args(["train", "--no-progress", "--method", "ficl", "--config"])
        .arg(smoke())
        .arg("--out")
        .arg(tmp.path())
        .args(["--set", "run.budget.iterations=100000"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let dir = loop {
        let found = std::fs::read_dir(tmp.path())
            .ok()
            .and_then(|mut d| d.next())
            .map(|e| e.unwrap().path());
        if let Some(d) = found.filter(|d| d.join("checkpoints/last.ckpt").is_file()) {
            break d;
        }
        assert!(Instant::now() < deadline, "no checkpoint within 60 s");
        std::thread::sleep(Duration::from_millis(50));
    };
    let refused = resume(&dir, &[]);
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{msg}");
    assert!(
        msg.contains("is being written by another ficl process: pid ")
            && msg.contains(&format!("pid {} on host ", child.id()))
            && msg.contains(", started 20")
            && msg.contains("--break-lock"),
        "{msg}"
    );
    // Killed, the holder leaves its lock behind: stale on this host, so it is taken over.
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(dir.join("writer.lock").is_file());
    let n = ficl_experiment::run::checkpoint::read(&dir.join("checkpoints/last.ckpt"))
        .unwrap()
        .0
        .iteration;
    let out = ok(
        resume(&dir, &[&format!("run.budget.iterations={}", n + 1)]),
        "resume after the holder died",
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("taking over the stale lock"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!dir.join("writer.lock").exists(), "released at the end");

    // A comparison folder whose lock names a live process on another host: refused, and
    // taken over with --break-lock.
    let cmp = tempfile::tempdir().unwrap();
    let folder = cmp.path().join("smoke");
    std::fs::create_dir_all(&folder).unwrap();
    let lock = r#"{"host":"node-17","pid":4242,"started":"20261217T050000Z","proc_start":null,"command":"ficl compare"}"#;
    std::fs::write(folder.join("writer.lock"), lock).unwrap();
    let compare = |extra: &[&str]| {
        ficl()
            .args(["compare", "--no-progress", "--resume", "--seeds", "1"])
            .args(["--only", "ficl", "--config"])
            .arg(smoke())
            .arg("--out")
            .arg(cmp.path())
            .args(["--set", "run.budget.iterations=1"])
            .args(extra)
            .output()
            .unwrap()
    };
    let refused = compare(&[]);
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{msg}");
    assert!(
        msg.contains("pid 4242 on host node-17, started 20261217T050000Z (ficl compare)"),
        "{msg}"
    );
    ok(compare(&["--break-lock"]), "compare --break-lock");
    assert!(!folder.join("writer.lock").exists());
}

#[test]
fn the_report_of_a_folder_being_written_tolerates_a_half_written_last_row() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("cmp/runs");
    ok(train(&runs, Schedule::Iteration, ""), "the run");
    let dir = the_run_dir(&runs);
    // What a reader sees while the writer is inside an append: a row without its newline.
    for f in ["iterations.csv", "eval.csv", "teacher.csv"] {
        let path = dir.join(f);
        let text = std::fs::read_to_string(&path).unwrap();
        let last = text.lines().last().unwrap();
        std::fs::write(&path, format!("{text}{}", &last[..last.len() / 2])).unwrap();
    }
    let out = ok(
        ficl()
            .arg("report")
            .arg(tmp.path().join("cmp"))
            .output()
            .unwrap(),
        "ficl report",
    );
    let report = std::fs::read_to_string(tmp.path().join("cmp/report.md")).unwrap();
    assert!(report.contains("| ficl |"), "{report}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("report.md"));
}

/// `ficl compare` of configs/smoke.toml (3 methods × 2 seeds, fixed costs) into `out`, resuming
/// when `resume`, with `fault` in `FICL_FAULT`.
fn compare(out: &Path, fault: &str, resume: bool) -> Output {
    let mut cmd = ficl();
    cmd.args(["compare", "--no-progress", "--config"])
        .arg(smoke())
        .arg("--out")
        .arg(out)
        .args(["--set", FIXED, "--set", "ppo.anneal_lr=false"]);
    if resume {
        cmd.arg("--resume");
    }
    if !fault.is_empty() {
        cmd.env("FICL_FAULT", fault);
    }
    cmd.output().expect("ficl runs")
}

/// Per (method, seed) of a comparison folder's runs: its CSV logs, and how many directories
/// the cell has.
fn cells_of(out: &Path) -> BTreeMap<String, (usize, Vec<String>)> {
    let mut cells: BTreeMap<String, (usize, Vec<String>)> = BTreeMap::new();
    for e in std::fs::read_dir(out.join("smoke/runs")).unwrap() {
        let dir = e.unwrap().path();
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let cell: Vec<&str> = name.split("__").collect();
        let key = format!("{} {}", cell[0], cell[2]);
        let logs = ["iterations.csv", "teacher.csv", "eval.csv"]
            .iter()
            .map(|f| std::fs::read_to_string(dir.join(f)).unwrap_or_default())
            .collect();
        let entry = cells.entry(key).or_insert((0, logs));
        entry.0 += 1;
    }
    cells
}

#[test]
fn a_comparison_killed_anywhere_resumes_with_every_cell_finished_once_as_uninterrupted() {
    let reference = tempfile::tempdir().unwrap();
    let out = ok(compare(reference.path(), "trace", false), "the reference");
    let points = traced_points(&out.stderr);
    let want = cells_of(reference.path());
    assert_eq!(want.len(), 6, "3 methods × 2 seeds");
    for n in spread(points.len(), 4) {
        let tmp = tempfile::tempdir().unwrap();
        let killed = compare(tmp.path(), &format!("kill@{n}"), false);
        assert_eq!(
            killed.status.signal(),
            Some(9),
            "kill@{n}: {}",
            killed.status
        );
        ok(
            compare(tmp.path(), "", true),
            &format!("compare --resume after kill@{n}"),
        );
        let got = cells_of(tmp.path());
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>(),
            "kill@{n}: the same cells"
        );
        for (cell, (count, logs)) in &got {
            assert_eq!(*count, 1, "kill@{n}: {cell} has {count} run directories");
            assert!(
                logs == &want[cell].1,
                "kill@{n}: {cell}'s logs differ from the uninterrupted comparison"
            );
        }
    }
}

/// The strings `crates/cli/tests/shipped_binary.rs` must not find in `ficl` are really the
/// injector's: `ficl-faulty` holds every one of them, and honours `FICL_FAULT`.
#[test]
fn the_faulty_binary_holds_the_injector_and_refuses_a_misspelt_fault() {
    let bytes = std::fs::read(env!("CARGO_BIN_EXE_ficl-faulty")).unwrap();
    for needle in ["FICL_FAULT", "ficl-fault: ", "enospc@NAME#K"] {
        assert!(
            bytes.windows(needle.len()).any(|w| w == needle.as_bytes()),
            "ficl-faulty lacks {needle:?}"
        );
    }
    let out = ficl()
        .args(["help"])
        .env("FICL_FAULT", "explode@1")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("explode@1"));
}

/// A copy of the smoke comparison's config files in `dir` (to be edited between start and
/// resume); its compare file's path.
fn smoke_copy(dir: &Path) -> PathBuf {
    let configs = smoke().parent().unwrap().to_path_buf();
    for f in [
        "smoke.toml",
        "base.toml",
        "ficl.toml",
        "hf-tscl.toml",
        "hf-noncl.toml",
    ] {
        std::fs::copy(configs.join(f), dir.join(f)).unwrap();
    }
    dir.join("smoke.toml")
}

fn compare_with(config: &Path, out: &Path, fault: &str, extra: &[&str]) -> Output {
    let mut cmd = ficl();
    cmd.args(["compare", "--no-progress", "--config"])
        .arg(config)
        .arg("--out")
        .arg(out)
        .args(["--set", FIXED, "--set", "ppo.anneal_lr=false"])
        .args(extra);
    if !fault.is_empty() {
        cmd.env("FICL_FAULT", fault);
    }
    cmd.output().expect("ficl runs")
}

#[test]
fn a_comparison_resumed_after_its_files_changed_is_refused_naming_the_key_unless_accepted() {
    let configs = tempfile::tempdir().unwrap();
    let config = smoke_copy(configs.path());
    let out = tempfile::tempdir().unwrap();
    // Killed inside its first cell's training (a point well after the first checkpoint).
    let traced = ok(
        compare_with(&config, out.path(), "trace", &[]),
        "the traced comparison",
    );
    let points = traced_points(&traced.stderr);
    let first_summary = points
        .iter()
        .position(|(_, file)| file.ends_with("summary.json"))
        .expect("a summary is written");
    let out = tempfile::tempdir().unwrap();
    let killed = compare_with(
        &config,
        out.path(),
        &format!("kill@{}", first_summary / 2),
        &[],
    );
    assert_eq!(killed.status.signal(), Some(9), "{}", killed.status);
    // A default's change in a shared file: every started cell now resolves differently.
    let base = configs.path().join("base.toml");
    let mut text = std::fs::read_to_string(&base).unwrap();
    text.push_str("\n[ppo]\nlearning_rate = 0.0002\n");
    std::fs::write(&base, text).unwrap();
    let refused = compare_with(&config, out.path(), "", &["--resume"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{stderr}");
    assert!(
        stderr.contains("ppo.learning_rate (run: 0.0003, now: 0.0002)"),
        "the refusal names the key and both values: {stderr}"
    );
    assert!(stderr.contains("--accept-config-changes"), "{stderr}");
    let accepted = ok(
        compare_with(
            &config,
            out.path(),
            "",
            &["--resume", "--accept-config-changes"],
        ),
        "compare --resume --accept-config-changes",
    );
    drop(accepted);
    let started: Vec<PathBuf> = std::fs::read_dir(out.path().join("smoke/runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|d| d.join("settings.csv").is_file())
        .collect();
    assert_eq!(started.len(), 1, "the interrupted cell records the change");
    let settings = std::fs::read_to_string(started[0].join("settings.csv")).unwrap();
    assert!(settings.contains("ppo.learning_rate=0.0002"), "{settings}");
    let resolved = std::fs::read_to_string(started[0].join("config.toml")).unwrap();
    assert!(resolved.contains("learning_rate = 0.0002"), "{resolved}");
}

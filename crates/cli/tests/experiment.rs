//! CLI integration tests of the experiment commands: `ficl compare`, `train` (fresh, resume,
//! Ctrl-C), `report`, `eval`, and the errors of bad configs. All use configs/smoke.toml (16×16
//! images, a tiny network, short distances), so each finishes in seconds in release mode.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use ficl_run_dir::metrics::{eval_columns, iteration_columns, read_evals, read_iterations};
use ficl_run_dir::summary::{best_frac_tmax, best_return, Summary};

fn ficl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ficl"))
}

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
}

fn smoke() -> PathBuf {
    configs().join("smoke.toml")
}

fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("ficl runs");
    assert!(
        out.status.success(),
        "ficl failed: {}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn run_err(cmd: &mut Command) -> String {
    let out = cmd.output().expect("ficl runs");
    assert!(
        !out.status.success(),
        "expected a failure, got success:\n{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn header(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect()
}

fn run_dirs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    v.sort();
    v
}

/// A fixed cost table: LF1 1 ms, LF2 2 ms, HF 5 ms per step; updates 0.1 ms per sample.
const FIXED: &str = "run.cost_regime={ sample_s_per_step = { LF1 = 0.001, LF2 = 0.002, HF = 0.005 }, update_s_per_step = 0.0001 }";

#[test]
fn compare_smoke_end_to_end_then_report_rebuilds() {
    let tmp = tempfile::tempdir().unwrap();
    let t0 = Instant::now();
    let out = run_ok(
        ficl()
            .args(["compare", "--no-progress", "--config"])
            .arg(smoke())
            .arg("--out")
            .arg(tmp.path()),
    );
    eprintln!("compare smoke: {:.1} s", t0.elapsed().as_secs_f64());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("report:"), "{stdout}");
    let dir = tmp.path().join("smoke");
    let runs = run_dirs(&dir.join("runs"));
    assert_eq!(runs.len(), 6, "3 methods × 2 seeds: {runs:?}");
    for r in &runs {
        for f in ["config.toml", "iterations.csv", "eval.csv", "summary.json"] {
            assert!(r.join(f).is_file(), "{} lacks {f}", r.display());
        }
        for c in ["best_return", "best_frac_tmax", "last"] {
            assert!(
                r.join("checkpoints").join(format!("{c}.ckpt")).is_file(),
                "{c}"
            );
        }
        let name = r.file_name().unwrap().to_string_lossy().into_owned();
        let n_tasks = if name.starts_with("ficl__") {
            9
        } else if name.starts_with("hf-tscl__") {
            3
        } else {
            1
        };
        assert_eq!(
            header(&r.join("iterations.csv")),
            iteration_columns(n_tasks),
            "{name}"
        );
        assert_eq!(header(&r.join("eval.csv")), eval_columns(), "{name}");
        let its = read_iterations(&r.join("iterations.csv")).unwrap();
        assert_eq!(its.len(), 3, "budget of 3 iterations");
        let evals = read_evals(&r.join("eval.csv")).unwrap();
        assert_eq!(
            evals.iter().map(|e| e.iteration).collect::<Vec<_>>(),
            vec![0, 2, 3]
        );
        let s = Summary::read(&r.join("summary.json")).unwrap();
        assert_eq!(s.best_return, best_return(&evals), "{name}");
        assert_eq!(s.best_frac_tmax, best_frac_tmax(&evals), "{name}");
        assert_eq!(s.stop_reason, "budget: iterations");
        assert_eq!(s.totals.env_steps, its.last().unwrap().cum_steps);
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for m in ["| ficl |", "| hf-tscl |", "| hf-noncl |"] {
        assert!(report.contains(m), "report names {m}:\n{report}");
    }
    assert!(report.contains("machine: "), "{report}");
    for f in [
        "eval_return.png",
        "frac_tmax.png",
        "teacher_probs.png",
        "cost_per_step.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // `ficl report` rebuilds the same tables from the CSVs alone.
    std::fs::remove_file(dir.join("report.md")).unwrap();
    std::fs::remove_file(dir.join("eval_return.png")).unwrap();
    run_ok(ficl().arg("report").arg(&dir));
    assert_eq!(
        std::fs::read_to_string(dir.join("report.md")).unwrap(),
        report
    );
    assert!(dir.join("eval_return.png").is_file());
    // A second compare into the same folder refuses to mix runs.
    let err = run_err(
        ficl()
            .args(["compare", "--no-progress", "--config"])
            .arg(smoke())
            .arg("--out")
            .arg(tmp.path()),
    );
    assert!(err.contains("already holds runs"), "{err}");
}

#[test]
fn compare_recosts_cost_blind_runs_and_evaluates_vision_then_resume_keeps_them() {
    let tmp = tempfile::tempdir().unwrap();
    let smoke_text = std::fs::read_to_string(smoke()).unwrap();
    let methods = format!(
        "methods = [{:?}, {:?}]\nseeds = [1]\nrecost = [\"thesis\"]\nvision_episodes = 1",
        configs().join("hf-tscl.toml").display().to_string(),
        configs().join("ficl.toml").display().to_string()
    );
    let text = smoke_text
        .replace("name = \"smoke\"", "name = \"arms\"")
        .replace(
            "methods = [\"ficl.toml\", \"hf-tscl.toml\", \"hf-noncl.toml\"]\nseeds = [1, 2]",
            &methods,
        );
    assert!(
        text.contains("recost"),
        "the smoke config's [compare] table changed: {text}"
    );
    let config = tmp.path().join("arms.toml");
    std::fs::write(&config, text).unwrap();
    let compare = |extra: &[&str]| {
        run_ok(
            ficl()
                .args(["compare", "--no-progress", "--config"])
                .arg(&config)
                .arg("--out")
                .arg(tmp.path())
                .args(extra),
        )
    };
    compare(&[]);
    let runs = run_dirs(&tmp.path().join("arms/runs"));
    let names: Vec<String> = runs
        .iter()
        .map(|r| {
            r.file_name()
                .unwrap()
                .to_string_lossy()
                .split("__")
                .next()
                .unwrap()
                .to_string()
        })
        .collect();
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(
        sorted,
        ["ficl", "hf-tscl", "hf-tscl-thesis"],
        "FICL is cost-aware: not re-costed"
    );
    for r in &runs {
        assert!(
            r.join("vision.csv").is_file(),
            "{}: evaluated or carried over",
            r.display()
        );
    }
    let report = std::fs::read_to_string(tmp.path().join("arms/report.md")).unwrap();
    assert!(report.contains("| hf-tscl-thesis |"), "{report}");
    // Resuming a finished comparison keeps every run and adds nothing.
    compare(&["--resume"]);
    assert_eq!(run_dirs(&tmp.path().join("arms/runs")).len(), 3);
    // A trained run whose post-run files are missing and whose checkpoints are gone (as in a
    // committed campaign) cannot be finished: resume removes it and trains that seed again, so
    // it is not counted twice; `--only` leaves the other methods alone.
    let stale = run_named(&runs, "hf-tscl__").clone();
    std::fs::remove_dir_all(stale.join("checkpoints")).unwrap();
    std::fs::remove_file(stale.join("trajectories.csv")).unwrap();
    let ficl_run = run_named(&runs, "ficl__").clone();
    std::fs::remove_file(ficl_run.join("vision.csv")).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1100)); // a new timestamped name
    compare(&["--resume", "--only", "hf-tscl"]);
    let after = run_dirs(&tmp.path().join("arms/runs"));
    assert_eq!(after.len(), 3, "{after:?}");
    assert!(!stale.exists(), "the stale directory is removed");
    let fresh = run_named(&after, "hf-tscl__");
    assert!(fresh.join("trajectories.csv").is_file() && fresh.join("vision.csv").is_file());
    assert!(
        !ficl_run.join("vision.csv").exists(),
        "--only hf-tscl left ficl alone"
    );
    let err = run_err(
        ficl()
            .args([
                "compare",
                "--no-progress",
                "--resume",
                "--only",
                "nope",
                "--config",
            ])
            .arg(&config)
            .arg("--out")
            .arg(tmp.path()),
    );
    assert!(
        err.contains("--only \"nope\" is not a method") && err.contains("hf-tscl, ficl"),
        "{err}"
    );
}

#[test]
fn compare_with_two_jobs_runs_every_cell() {
    let tmp = tempfile::tempdir().unwrap();
    run_ok(
        ficl()
            .args([
                "compare",
                "--no-progress",
                "--jobs",
                "2",
                "--seeds",
                "1",
                "--config",
            ])
            .arg(smoke())
            .arg("--out")
            .arg(tmp.path()),
    );
    let runs = run_dirs(&tmp.path().join("smoke/runs"));
    let names: Vec<String> = runs
        .iter()
        .map(|r| r.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
    for m in [
        "ficl__smoke__seed1__",
        "hf-tscl__smoke__seed1__",
        "hf-noncl__smoke__seed1__",
    ] {
        assert!(names.iter().any(|n| n.starts_with(m)), "{m} in {names:?}");
    }
    assert!(tmp.path().join("smoke/report.md").is_file());
}

#[test]
fn compare_resume_keeps_finished_runs_and_adds_missing_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let compare = |extra: &[&str]| {
        let mut cmd = ficl();
        cmd.args(["compare", "--no-progress", "--config"])
            .arg(smoke())
            .arg("--out")
            .arg(tmp.path())
            .args(extra);
        run_ok(&mut cmd);
    };
    compare(&["--seeds", "1"]);
    let first = run_dirs(&tmp.path().join("smoke/runs"));
    assert_eq!(first.len(), 3);
    let before: Vec<String> = first
        .iter()
        .map(|r| std::fs::read_to_string(r.join("iterations.csv")).unwrap())
        .collect();
    compare(&["--seeds", "2", "--resume"]);
    let all = run_dirs(&tmp.path().join("smoke/runs"));
    assert_eq!(all.len(), 6, "seed 2 added: {all:?}");
    for (r, text) in first.iter().zip(&before) {
        assert_eq!(
            &std::fs::read_to_string(r.join("iterations.csv")).unwrap(),
            text,
            "kept"
        );
    }
    let report = std::fs::read_to_string(tmp.path().join("smoke/report.md")).unwrap();
    assert!(report.contains("| ficl | 2 |"), "{report}");
    // One wall-time row a cell: the kept cells of seed 1 cost nothing the second time.
    let wall = std::fs::read_to_string(tmp.path().join("smoke/wall.csv")).unwrap();
    assert_eq!(wall.lines().count(), 1 + 6, "{wall}");
}

/// The run directory in `runs` whose name starts with `prefix` (e.g. `hf-tscl__`).
fn run_named<'a>(runs: &'a [PathBuf], prefix: &str) -> &'a PathBuf {
    runs.iter()
        .find(|r| r.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .unwrap_or_else(|| panic!("no run {prefix}* in {runs:?}"))
}

fn train_smoke(out: &Path, extra: &[&str]) -> PathBuf {
    let mut cmd = ficl();
    cmd.args(["train", "--no-progress", "--method", "ficl", "--config"])
        .arg(smoke())
        .arg("--out")
        .arg(out);
    cmd.args(extra);
    run_ok(&mut cmd);
    let dirs = run_dirs(out);
    dirs.last().unwrap().clone()
}

#[test]
fn same_seed_and_fixed_costs_give_identical_logs() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let ra = train_smoke(a.path(), &["--seed", "4", "--set", FIXED]);
    let rb = train_smoke(b.path(), &["--seed", "4", "--set", FIXED]);
    for f in ["iterations.csv", "eval.csv"] {
        let x = std::fs::read_to_string(ra.join(f)).unwrap();
        let y = std::fs::read_to_string(rb.join(f)).unwrap();
        assert_eq!(x, y, "{f} differs between two runs with the same seed");
    }
    let its = read_iterations(&ra.join("iterations.csv")).unwrap();
    for r in &its {
        let c = match r.fidelity.as_str() {
            "LF1" => 0.001,
            "LF2" => 0.002,
            _ => 0.005,
        };
        assert!(
            (r.cost_per_step - c).abs() < 1e-12,
            "modelled cost {}",
            r.cost_per_step
        );
    }
    // A different seed gives different logs.
    let c = tempfile::tempdir().unwrap();
    let rc = train_smoke(c.path(), &["--seed", "5", "--set", FIXED]);
    assert_ne!(
        std::fs::read_to_string(ra.join("iterations.csv")).unwrap(),
        std::fs::read_to_string(rc.join("iterations.csv")).unwrap()
    );
}

#[test]
fn resume_continues_the_iteration_count_without_duplicates() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = train_smoke(tmp.path(), &["--set", "run.budget.iterations=2"]);
    let before = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
    assert_eq!(before.lines().count(), 3);
    run_ok(
        ficl()
            .args(["train", "--no-progress", "--resume"])
            .arg(&dir)
            .args(["--set", "run.budget.iterations=4"]),
    );
    let after = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
    assert!(
        after.starts_with(&before),
        "rows up to the checkpoint are kept"
    );
    let its = read_iterations(&dir.join("iterations.csv")).unwrap();
    assert_eq!(
        its.iter().map(|r| r.iteration).collect::<Vec<_>>(),
        vec![1, 2, 3, 4]
    );
    for w in its.windows(2) {
        assert_eq!(
            w[1].cum_steps,
            w[0].cum_steps + w[1].steps,
            "cumulative counters continue"
        );
    }
    let evals = read_evals(&dir.join("eval.csv")).unwrap();
    let iters: Vec<u64> = evals.iter().map(|e| e.iteration).collect();
    assert_eq!(
        iters,
        vec![0, 2, 4],
        "the final evaluation of the first leg (2) is not repeated"
    );
    let s = Summary::read(&dir.join("summary.json")).unwrap();
    assert_eq!(s.totals.iterations, 4);
    // Only the budget may change on resume.
    let err = run_err(
        ficl()
            .args(["train", "--resume"])
            .arg(&dir)
            .args(["--set", "ppo.gamma=0.5"]),
    );
    assert!(err.contains("only for run.budget"), "{err}");
}

const NO_ANNEAL: &str = "ppo.anneal_lr=false";

/// Stopping at iteration 2 and resuming to 4 must write the same logs as running to 4 at once:
/// episodes are drawn from (seed, iteration), the agent's and the teacher's state (and, with the
/// episode schedule, the episodes in progress) are in the checkpoint, and fixed costs remove
/// the clock. (Learning-rate annealing is off: it follows the budget, which is what differs
/// between the two legs.)
fn assert_resume_equals_uninterrupted(extra: &[&str]) {
    let fixed_run = |dir: &Path, budget: &str| {
        let mut args = vec![
            "--seed", "6", "--set", FIXED, "--set", NO_ANNEAL, "--set", budget,
        ];
        args.extend_from_slice(extra);
        train_smoke(dir, &args)
    };
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let whole = fixed_run(a.path(), "run.budget.iterations=4");
    let split = fixed_run(b.path(), "run.budget.iterations=2");
    run_ok(
        ficl()
            .args(["train", "--no-progress", "--resume"])
            .arg(&split)
            .args(["--set", "run.budget.iterations=4"]),
    );
    for f in ["iterations.csv", "teacher.csv", "eval.csv"] {
        let x = std::fs::read_to_string(whole.join(f)).unwrap();
        let y = std::fs::read_to_string(split.join(f)).unwrap();
        for (k, (lx, ly)) in x.lines().zip(y.lines()).enumerate() {
            assert_eq!(
                lx,
                ly,
                "{f} line {}: resumed run differs from uninterrupted",
                k + 1
            );
        }
        assert_eq!(x.lines().count(), y.lines().count(), "{f}: row count");
    }
}

#[test]
fn resumed_run_with_fixed_costs_equals_an_uninterrupted_one() {
    assert_resume_equals_uninterrupted(&[]);
}

#[test]
fn episode_schedule_resumed_with_fixed_costs_equals_an_uninterrupted_one() {
    // Episodes of the drone (with its rendered camera) span the cut at iteration 2.
    assert_resume_equals_uninterrupted(&[
        "--set",
        "run.schedule=episode",
        "--set",
        "run.rollout_steps=48",
    ]);
}

/// Rewrites a run directory's `config.toml` into the shape older versions wrote: both
/// schedules' knobs, and a modelled clock as `run.fixed_cost` beside `cost_regime = "measured"`.
fn into_legacy_config(dir: &Path) {
    let path = dir.join("config.toml");
    let mut tree: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let run = tree.get_mut("run").unwrap().as_table_mut().unwrap();
    if let Some(table @ toml::Value::Table(_)) = run.remove("cost_regime") {
        run.insert("fixed_cost".into(), table);
    }
    run.insert("cost_regime".into(), "measured".into());
    run.entry("rollout_steps").or_insert(128.into());
    run.entry("min_steps_per_iteration").or_insert(1024.into());
    std::fs::write(&path, toml::to_string(&tree).unwrap()).unwrap();
}

#[test]
fn run_directories_of_older_config_shapes_resume_recost_and_evaluate() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cmd = ficl();
    cmd.args(["train", "--no-progress", "--method", "hf-noncl", "--config"])
        .arg(smoke())
        .arg("--out")
        .arg(tmp.path().join("runs"))
        .args(["--set", FIXED, "--set", "run.budget.iterations=2"]);
    run_ok(&mut cmd);
    let dir = run_dirs(&tmp.path().join("runs")).pop().unwrap();
    into_legacy_config(&dir);
    let legacy = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(legacy.contains("rollout_steps") && legacy.contains("fixed_cost"));
    run_ok(
        ficl()
            .args(["train", "--no-progress", "--resume"])
            .arg(&dir)
            .args(["--set", "run.budget.iterations=3"]),
    );
    let its = read_iterations(&dir.join("iterations.csv")).unwrap();
    assert_eq!(its.len(), 3, "resumed to the new budget");
    assert_eq!(
        its[2].cost_per_step, 0.005,
        "the legacy fixed_cost table still drives the clock"
    );
    let rewritten = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(
        !rewritten.contains("rollout_steps") && !rewritten.contains("fixed_cost"),
        "the resumed run's config.toml is written in today's shape: {rewritten}"
    );
    into_legacy_config(&dir);
    run_ok(ficl().args(["eval", "--episodes", "1", "--run"]).arg(&dir));
    run_ok(
        ficl()
            .args(["recost", "--regime", "thesis", "--run"])
            .arg(&dir)
            .arg("--out")
            .arg(tmp.path().join("thesis")),
    );
}

#[test]
fn recost_turns_a_cost_blind_run_into_the_thesis_regime_and_refuses_ficl() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cmd = ficl();
    cmd.args(["train", "--no-progress", "--method", "hf-tscl", "--config"])
        .arg(smoke())
        .arg("--out")
        .arg(tmp.path());
    run_ok(&mut cmd);
    let src = run_dirs(tmp.path()).pop().unwrap();
    let out = run_ok(
        ficl()
            .args(["recost", "--regime", "thesis", "--run"])
            .arg(&src)
            .arg("--out")
            .arg(tmp.path().join("thesis")),
    );
    let dir = PathBuf::from(String::from_utf8(out.stdout).unwrap().trim());
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(config.contains("method = \"hf-tscl-thesis\""), "{config}");
    let before = read_iterations(&src.join("iterations.csv")).unwrap();
    let after = read_iterations(&dir.join("iterations.csv")).unwrap();
    assert_eq!(before.len(), after.len());
    for (b, a) in before.iter().zip(&after) {
        assert_eq!(a.steps, b.steps, "the same run");
        assert_eq!(a.mean_return, b.mean_return);
        assert!(
            (a.cost_per_step - 0.035).abs() < 1e-12,
            "{}",
            a.cost_per_step
        );
        assert!((a.update_s - 0.00125 * a.steps as f64).abs() < 1e-12);
    }
    let task_steps = |d: &Path| std::fs::read(d.join("task_steps.csv")).unwrap();
    assert_eq!(
        task_steps(&dir),
        task_steps(&src),
        "decisions per task carry over"
    );
    // FICL's teacher divides by the costs: its decisions would change, so it is refused.
    let ficl_dir = train_smoke(&tmp.path().join("ficl"), &[]);
    let err = run_err(
        ficl()
            .args(["recost", "--regime", "thesis", "--run"])
            .arg(&ficl_dir),
    );
    assert!(err.contains("cost-aware"), "{err}");
}

#[test]
fn ctrl_c_flushes_logs_and_checkpoint_and_the_run_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let child = ficl()
        .args(["train", "--no-progress", "--method", "ficl", "--config"])
        .arg(smoke())
        .arg("--out")
        .arg(tmp.path())
        .args(["--set", "run.budget.iterations=100000"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let iters_file = loop {
        let found = std::fs::read_dir(tmp.path())
            .ok()
            .and_then(|mut d| d.next())
            .map(|e| e.unwrap().path().join("iterations.csv"));
        if let Some(f) = found.filter(|f| {
            std::fs::read_to_string(f)
                .map(|t| t.lines().count() >= 3)
                .unwrap_or(false)
        }) {
            break f;
        }
        assert!(
            Instant::now() < deadline,
            "no iterations logged within 60 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    // SIGINT, as Ctrl-C sends it (through sh's builtin `kill`: no extra package needed).
    let status = Command::new("sh")
        .args(["-c", &format!("kill -INT {}", child.id())])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("interrupted: continue with"), "{stdout}");
    let dir = iters_file.parent().unwrap().to_path_buf();
    let s = Summary::read(&dir.join("summary.json")).unwrap();
    assert_eq!(s.stop_reason, "interrupted");
    let n = read_iterations(&iters_file).unwrap().len() as u64;
    let (state, _) =
        ficl_experiment::run::checkpoint::read(&dir.join("checkpoints/last.ckpt")).unwrap();
    assert_eq!(
        state.iteration, n,
        "the checkpoint describes the last logged iteration"
    );
    let budget = format!("run.budget.iterations={}", n + 1);
    run_ok(
        ficl()
            .args(["train", "--no-progress", "--resume"])
            .arg(&dir)
            .args(["--set", &budget]),
    );
    let its = read_iterations(&iters_file).unwrap();
    assert_eq!(
        its.iter().map(|r| r.iteration).collect::<Vec<_>>(),
        (1..=n + 1).collect::<Vec<_>>()
    );
}

#[test]
fn eval_writes_the_generalisation_matrix() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = train_smoke(tmp.path(), &["--set", "run.budget.iterations=1"]);
    let out = run_ok(ficl().args(["eval", "--episodes", "1", "--run"]).arg(&dir));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("| difficulty | LF1 | LF2 | HF |"),
        "{stdout}"
    );
    let rows = ficl_run_dir::metrics::read_generalisation(&dir.join("generalisation.csv")).unwrap();
    assert_eq!(rows.len(), 9);
    assert!(rows
        .iter()
        .all(|r| r.checkpoint == "best_return" && r.episodes == 1));
    let err = run_err(
        ficl()
            .args(["eval", "--checkpoint", "nope", "--run"])
            .arg(&dir),
    );
    assert!(err.contains("no checkpoint \"nope\""), "{err}");
}

#[test]
fn eval_blank_camera_writes_vision_reliance_and_the_report_shows_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = train_smoke(tmp.path(), &["--set", "run.budget.iterations=1"]);
    let out = run_ok(
        ficl()
            .args(["eval", "--blank-camera", "--episodes", "2", "--run"])
            .arg(&dir),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("| checkpoint | camera on | camera blank | on − blank |"),
        "{stdout}"
    );
    let rows = ficl_run_dir::metrics::read_vision(&dir.join("vision.csv")).unwrap();
    let keys: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r.checkpoint.as_str(), r.camera.as_str()))
        .collect();
    assert_eq!(
        keys,
        [
            ("best_return", "on"),
            ("best_return", "blank"),
            ("last", "on"),
            ("last", "blank")
        ]
    );
    assert!(rows.iter().all(|r| r.episodes == 2));
    run_ok(ficl().arg("report").arg(tmp.path()));
    let report = std::fs::read_to_string(tmp.path().join("report.md")).unwrap();
    assert!(
        report.contains("## Is the camera used? Vision reliance"),
        "{report}"
    );
    assert!(
        report.contains("| ficl | best_return (selected) | 1 |"),
        "{report}"
    );
    // The first evaluation episodes of best_return with the camera, from the start (step 0,
    // at the origin, with the goal and the told target) step by step.
    let rows =
        ficl_run_dir::trajectories::read_trajectories(&dir.join("trajectories.csv")).unwrap();
    let paths = ficl_run_dir::trajectories::episode_paths(&rows);
    assert_eq!(paths.len(), 2, "2 episodes evaluated, both kept");
    for p in &paths {
        assert_eq!(p.points[0], [0.0, 0.0, 0.0]);
        assert!(p.points.len() > 1);
        assert!(p.goal[0] > 0.0, "goals lie ahead: {:?}", p.goal);
    }
    assert!(
        report.contains("## Behaviour: where the best runs fly"),
        "{report}"
    );
    assert!(tmp.path().join("trajectories.png").is_file());
}

#[test]
fn eval_video_films_the_target_difficulty_at_every_fidelity() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = train_smoke(tmp.path(), &["--set", "run.budget.iterations=1"]);
    let gif = tmp.path().join("policy.gif");
    let out = run_ok(
        ficl()
            .args(["eval", "--video-episodes", "1", "--run"])
            .arg(&dir)
            .arg("--video")
            .arg(&gif),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    for fidelity in ["far/LF1:", "far/LF2:", "far/HF:"] {
        assert!(stdout.contains(fidelity), "{stdout}");
    }
    let printed: usize = stdout
        .lines()
        .find_map(|l| l.strip_suffix(&format!(" frames written to {}", gif.display())))
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("frame count in {stdout}"));
    use image::AnimationDecoder;
    let file = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
    let frames = image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(frames.len(), printed);
    assert!(printed >= 3, "at least one frame per fidelity");
    let first = frames[0].buffer();
    assert_eq!(
        first.dimensions(),
        (512, 282),
        "camera and map side by side under a caption"
    );
    // The left half shows the camera (not the white background).
    let px = first.get_pixel(128, 26 + 128);
    assert_ne!(px.0[..3], [255, 255, 255]);
}

#[test]
fn bad_configs_fail_with_messages_that_name_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let typo = tmp.path().join("typo.toml");
    std::fs::write(
        &typo,
        format!(
            "base = \"{}\"\n[ppo]\nlerning_rate = 1e-4\n",
            configs().join("ficl.toml").display()
        ),
    )
    .unwrap();
    let err = run_err(
        ficl()
            .args(["train", "--config"])
            .arg(&typo)
            .arg("--out")
            .arg(tmp.path()),
    );
    assert!(err.contains("ppo") && err.contains("lerning_rate"), "{err}");
    assert!(err.contains("typo.toml"), "{err}");

    let err = run_err(ficl().args(["train", "--config", "/nonexistent/ficl.toml"]));
    assert!(
        err.contains("config file /nonexistent/ficl.toml not found"),
        "{err}"
    );

    let err = run_err(
        ficl()
            .args(["train", "--method", "nope", "--config"])
            .arg(smoke()),
    );
    assert!(
        err.contains("unknown method \"nope\"") && err.contains("ficl, hf-tscl, hf-noncl"),
        "{err}"
    );

    let err = run_err(
        ficl()
            .args(["train", "--config"])
            .arg(configs().join("ficl.toml"))
            .args(["--set", "run.budget.train_seconds=-5"]),
    );
    assert!(
        err.contains("run.budget.train_seconds must be finite and > 0 (got -5)"),
        "{err}"
    );

    let err = run_err(
        ficl()
            .args(["train", "--config"])
            .arg(configs().join("ficl.toml"))
            .args(["--set", "curriculum.fidelities=[\"LF9\"]"]),
    );
    assert!(
        err.contains("curriculum.fidelities[0]") && err.contains("LF9"),
        "{err}"
    );

    let err = run_err(
        ficl()
            .args(["compare", "--config"])
            .arg(configs().join("ficl.toml")),
    );
    assert!(err.contains("no [compare] table"), "{err}");
    assert!(
        run_dirs(tmp.path()).is_empty(),
        "no run directory is created for a bad config"
    );
}

/// `ficl report` on a copy of the committed comparison folder `committed` (run directories
/// without checkpoints) rebuilds its committed `report.md` line for line (bar the line naming
/// the folder it was rebuilt from), and its figures and `ranking.csv` byte for byte.
fn assert_report_reproduces(committed: &Path) {
    let tmp = tempfile::tempdir().unwrap();
    let copy = tmp.path().join(committed.file_name().unwrap()); // the report's title
    let status = Command::new("cp")
        .arg("-r")
        .arg(committed)
        .arg(&copy)
        .status()
        .unwrap();
    assert!(status.success());
    run_ok(ficl().arg("report").arg(&copy));
    let strip = |text: String| -> Vec<String> {
        text.lines()
            .filter(|l| !l.contains("rebuilt from the runs' CSV files"))
            .map(str::to_string)
            .collect()
    };
    let want = strip(std::fs::read_to_string(committed.join("report.md")).unwrap());
    let got = strip(std::fs::read_to_string(copy.join("report.md")).unwrap());
    assert_eq!(got, want, "{}", committed.display());
    for entry in std::fs::read_dir(committed).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".png") || name == "ranking.csv" {
            let same = std::fs::read(&path).unwrap() == std::fs::read(copy.join(&name)).unwrap();
            assert!(same, "{} is not what `ficl report` draws", path.display());
        }
    }
}

/// The committed comparison folders: a `report.md` beside a `compare.json`, under `docs/`.
fn committed_comparisons(dir: &Path, out: &mut Vec<PathBuf>) {
    if dir.join("report.md").is_file() && dir.join("compare.json").is_file() {
        out.push(dir.to_path_buf());
        return;
    }
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            committed_comparisons(&path, out);
        }
    }
}

#[test]
fn ficl_report_reproduces_every_committed_report() {
    let mut found = Vec::new();
    committed_comparisons(&configs().join("../docs"), &mut found);
    found.sort();
    let names: Vec<String> = found
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    // The pilot, the 2026-12-15 campaign, the student study's three rounds, the seeing study,
    // the transfer pilot, the seeing campaign, the thesis-task campaign (docs/results/README.md).
    for expected in [
        "pilot-2026-12-15",
        "campaign",
        "student",
        "seeing",
        "seeing-transfer",
        "seeing-campaign",
        "thesis-campaign",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} in {names:?}"
        );
    }
    for dir in &found {
        assert_report_reproduces(dir);
    }
}

#[test]
fn slurm_dry_run_writes_an_array_covering_every_cell_and_a_task_runs_one_cell() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run_ok(
        ficl()
            .args([
                "compare",
                "--launcher",
                "slurm",
                "--dry-run",
                "--slurm-partition",
                "short",
                "--slurm-extra=--gres=gpu:1",
                "--config",
            ])
            .arg(smoke())
            .arg("--out")
            .arg(tmp.path()),
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("(6 tasks)"));
    let sdir = tmp.path().join("smoke/slurm");
    let script = std::fs::read_to_string(sdir.join("array.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-5",
        "#SBATCH --partition=short",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --gres=gpu:1",
        "--job \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(script.contains(line), "{line} in\n{script}");
    }
    let cells = std::fs::read_to_string(sdir.join("cells.tsv")).unwrap();
    let mut got: Vec<String> = cells
        .lines()
        .skip(1)
        .map(|l| l.split('\t').skip(1).collect::<Vec<_>>().join(" "))
        .collect();
    got.sort();
    let mut want: Vec<String> = ["ficl", "hf-tscl", "hf-noncl"]
        .iter()
        .flat_map(|m| [1, 2].map(|s| format!("{m} {s}")))
        .collect();
    want.sort();
    assert_eq!(got, want, "one task per (method, seed)");
    assert!(std::fs::read_to_string(sdir.join("report.sbatch"))
        .unwrap()
        .contains(" report "));
    // What task 4 runs: its one cell, no report; the report then says what has not finished.
    let task = cells.lines().nth(5).unwrap().to_string();
    run_ok(
        ficl()
            .args(["compare", "--no-progress", "--job", "4", "--config"])
            .arg(smoke())
            .arg("--out")
            .arg(tmp.path()),
    );
    let runs = run_dirs(&tmp.path().join("smoke/runs"));
    assert_eq!(runs.len(), 1);
    let method = task.split('\t').nth(1).unwrap();
    assert!(runs[0]
        .file_name()
        .unwrap()
        .to_string_lossy()
        .starts_with(&format!("{method}__smoke__seed2__")));
    assert!(!tmp.path().join("smoke/report.md").exists());
    run_ok(ficl().arg("report").arg(tmp.path().join("smoke")));
    let report = std::fs::read_to_string(tmp.path().join("smoke/report.md")).unwrap();
    assert!(
        report.contains("**1 of 6 cells (methods × seeds) have finished**"),
        "{report}"
    );
    assert!(report.contains("not started: ficl seed 1"), "{report}");
    let err = run_err(
        ficl()
            .args(["compare", "--no-progress", "--job", "6", "--config"])
            .arg(smoke())
            .arg("--out")
            .arg(tmp.path()),
    );
    assert!(err.contains("--job 6 is out of range"), "{err}");
}

/// A new run writes `heldout.csv` (best_return and last × camera on, blanked, worker
/// removed, on the held-out stream); `ficl eval --heldout` re-runs one checkpoint and replaces
/// only its rows; `ficl reference` writes `references.csv`; `ficl report` shows both tables.
#[test]
fn heldout_after_training_eval_heldout_and_references_reach_the_report() {
    use ficl_run_dir::heldout::read_heldout;
    let tmp = tempfile::tempdir().unwrap();
    let dir = train_smoke(tmp.path(), &["--set", "run.budget.iterations=1"]);
    let rows = read_heldout(&dir.join("heldout.csv")).unwrap();
    let keys: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r.checkpoint.as_str(), r.condition.as_str()))
        .collect();
    assert_eq!(
        keys,
        vec![
            ("best_return", "camera_on"),
            ("best_return", "camera_blank"),
            ("best_return", "no_worker"),
            ("last", "camera_on"),
            ("last", "camera_blank"),
            ("last", "no_worker"),
        ]
    );
    let seed = ficl_experiment::run::runner::heldout_seed(1);
    for r in &rows {
        assert_eq!((r.episodes, r.seed), (2, seed), "{r:?}");
        assert!(r.success_lo <= r.success_rate && r.success_rate <= r.success_hi);
        assert_eq!(r.successes as f64, r.success_rate * 2.0);
    }
    run_ok(ficl().args(["eval", "--run"]).arg(&dir).args([
        "--heldout",
        "--checkpoint",
        "last",
        "--episodes",
        "3",
    ]));
    let again = read_heldout(&dir.join("heldout.csv")).unwrap();
    assert_eq!(&again[..3], &rows[..3], "best_return's rows are kept");
    assert_eq!(again.len(), 6);
    assert!(again[3..]
        .iter()
        .all(|r| r.checkpoint == "last" && r.episodes == 3));
    let out = run_ok(
        ficl()
            .args([
                "reference",
                "--all",
                "--episodes",
                "3",
                "--tune-episodes",
                "2",
            ])
            .arg("--config")
            .arg(configs().join("hf-noncl.toml"))
            .args([
                "--set",
                "drone.image.height=16",
                "--set",
                "drone.image.width=16",
            ])
            .arg("--out")
            .arg(tmp.path()),
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert_eq!(table.matches("| blind |").count(), 9, "{table}");
    assert_eq!(table.matches("| oracle |").count(), 9, "{table}");
    run_ok(ficl().arg("report").arg(tmp.path()));
    let md = std::fs::read_to_string(tmp.path().join("report.md")).unwrap();
    for want in [
        "## Held-out evaluation",
        "periodic best mean return (selected)",
        "| ficl | best_return | no_worker | 1 |",
        "## Scripted references",
        "| oracle | far/HF | 3 |",
    ] {
        assert!(md.contains(want), "report.md lacks {want:?}:\n{md}");
    }
}

#[test]
fn config_show_names_where_each_value_of_a_shipped_config_came_from() {
    let out = run_ok(
        ficl()
            .args(["config", "show", "--config"])
            .arg(configs().join("campaign-seeing.toml"))
            .args(["--method", "gated-thesis", "--set", "run.threads=1"]),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = |key: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("{key} = ")))
            .unwrap_or_else(|| panic!("no {key} in:\n{text}"))
            .to_string()
    };
    assert!(
        line("teacher.kind").contains("\"gated\"")
            && line("teacher.kind").ends_with("configs/seeing/campaign/gated-thesis.toml"),
        "{}",
        line("teacher.kind")
    );
    assert!(
        line("render.mount_pitch_deg").contains("# override in ")
            && line("render.mount_pitch_deg").ends_with("configs/campaign-seeing.toml"),
        "{}",
        line("render.mount_pitch_deg")
    );
    assert!(
        line("drone.decision_interval").ends_with("configs/base.toml"),
        "{}",
        line("drone.decision_interval")
    );
    assert!(line("render.fov_deg").ends_with("configs/scenario/seeing.toml"));
    assert!(line("run.threads").ends_with("# --set"));
    assert!(line("ppo.clip_coef").ends_with("# default"));
    let err = ficl()
        .args(["config", "show", "--config"])
        .arg(configs().join("campaign-seeing.toml"))
        .output()
        .unwrap();
    assert!(!err.status.success());
    assert!(String::from_utf8_lossy(&err.stderr).contains("--method"));
}

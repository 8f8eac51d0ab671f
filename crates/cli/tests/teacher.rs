//! Integration tests of `ficl teacher replay`, `sim` and `bench`: replay output against
//! docs/method.md §3's formulas recomputed independently, the shipped example configs, and the error
//! messages for bad configs and bad event lines.

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Writes `text` to a fresh file under the test temp dir and returns its path.
fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("teacher-tests");
    std::fs::create_dir_all(&dir).unwrap();
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let path = dir.join(format!("{}-{n}-{name}", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

fn ficl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ficl"))
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("run ficl")
}

fn replay(config: &str, events: &str) -> Output {
    let c = temp_file("replay.toml", config);
    let e = temp_file("events.jsonl", events);
    ficl(&[
        "teacher",
        "replay",
        "--config",
        c.to_str().unwrap(),
        "--events",
        e.to_str().unwrap(),
    ])
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json_lines(o: &Output) -> Vec<serde_json::Value> {
    assert!(o.status.success(), "ficl failed: {}", stderr(o));
    String::from_utf8(o.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

const CONFIG_2X2: &str = r#"
[curriculum]
difficulties = ["easy", "hard"]
fidelities = ["lo", "hi"]

[teacher]
kind = "window"
cost_aware = true
alpha = 0.5
beta = 2.0
window = 3
temperature = 0.5
"#;

/// Constant cost per task: task ids 0, 1 at fidelity "lo" cost 1, ids 2, 3 at "hi" cost 2.
const EVENTS_2X2: &str = r#"{"task": 0, "iteration": 0, "mean_return": 0.0, "cost": 1.0}
{"task": 0, "iteration": 1, "mean_return": 0.2, "cost": 1.0}
{"task": 2, "iteration": 2, "mean_return": 0.1, "cost": 2.0}

{"task": 2, "iteration": 3, "mean_return": 0.5, "cost": 2.0}
{"task": 0, "iteration": 4, "mean_return": 0.2, "cost": 1.0}
{"task": 1, "iteration": 5, "mean_return": 0.3, "cost": 1.0}
{"task": 1, "iteration": 6, "mean_return": 0.1, "cost": 1.0}
{"task": 0, "iteration": 7, "mean_return": 0.9, "cost": 1.0}
{"task": 0, "iteration": 9, "mean_return": 0.4, "cost": 1.0}
"#;

#[test]
fn replay_equals_hand_computed_formulas() {
    let out = json_lines(&replay(CONFIG_2X2, EVENTS_2X2));
    assert_eq!(out.len(), 9, "one line per event, blank lines skipped");
    let q = |k: usize| floats(&out[k]["q"]);
    let p = |k: usize| floats(&out[k]["p"]);
    assert_eq!(out[1]["iteration"], 1);
    assert_eq!(out[1]["task"], 0);
    // Event 1: one point, slope 0: Q = 0, p uniform.
    assert_eq!(q(0), vec![0.0; 4]);
    assert_eq!(p(0), vec![0.25; 4]);
    // Event 2: slope (0.2 − 0)/(1 − 0) = 0.2, r = 2·0.2/1 = 0.4, Q0 = 0.5·0.4 = 0.2.
    assert!((q(1)[0] - 0.2).abs() < 1e-15);
    // Event 4: task 2 slope 0.4, r = 2·0.4/2 = 0.4, Q2 = 0.2.
    assert!((q(3)[2] - 0.2).abs() < 1e-15);
    // Event 5: (0,0),(1,0.2),(4,0.2): Sxy = 1/3, Sxx = 78/9 → slope 1/26, r = 1/13,
    // Q0 = 0.5/13 + 0.5·0.2.
    let q0 = 0.5 / 13.0 + 0.1;
    assert!((q(4)[0] - q0).abs() < 1e-15);
    // p = exp(Q/τ)/Σ exp(Q/τ), τ = 0.5, Q = [q0, 0, 0.2, 0].
    let w = [(q0 / 0.5).exp(), 1.0, (0.2f64 / 0.5).exp(), 1.0];
    let total: f64 = w.iter().sum();
    for (i, wi) in w.iter().enumerate() {
        assert!((p(4)[i] - wi / total).abs() < 1e-15, "p[{i}]");
    }
    // Tasks 1 and 3 are not measured yet: they show the mean of the measured costs, 1.5.
    assert_eq!(floats(&out[4]["costs"]), vec![1.0, 1.5, 2.0, 1.5]);
}

/// An independent implementation of docs/method.md §3 for every event (plain formulas, no shared code).
#[test]
fn replay_equals_spec_formulas_on_every_event() {
    let (alpha, beta, tau, k) = (0.5, 2.0, 0.5, 3usize);
    let cost = [1.0, 1.0, 2.0, 2.0];
    let out = json_lines(&replay(CONFIG_2X2, EVENTS_2X2));
    let mut buffers: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 4];
    let mut q = [0.0f64; 4];
    let events: Vec<serde_json::Value> = EVENTS_2X2
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    for (event, line) in events.iter().zip(&out) {
        let a = event["task"].as_u64().unwrap() as usize;
        let b = &mut buffers[a];
        b.push((
            event["iteration"].as_f64().unwrap(),
            event["mean_return"].as_f64().unwrap(),
        ));
        if b.len() > k {
            b.remove(0);
        }
        let n = b.len() as f64;
        let c = if b.len() < 2 {
            0.0
        } else {
            let mx = b.iter().map(|p| p.0).sum::<f64>() / n;
            let my = b.iter().map(|p| p.1).sum::<f64>() / n;
            let sxy: f64 = b.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let sxx: f64 = b.iter().map(|p| (p.0 - mx).powi(2)).sum();
            sxy / sxx
        };
        let r = beta * c.abs() / cost[a];
        q[a] = alpha * r + (1.0 - alpha) * q[a];
        let z: f64 = q.iter().map(|v| (v / tau).exp()).sum();
        let got_q = floats(&line["q"]);
        let got_p = floats(&line["p"]);
        for i in 0..4 {
            assert!((got_q[i] - q[i]).abs() < 1e-12, "q[{i}] at {event}");
            assert!(
                (got_p[i] - (q[i] / tau).exp() / z).abs() < 1e-12,
                "p[{i}] at {event}"
            );
        }
    }
    // Task 1's return fell (0.3 → 0.1): forgetting made it more likely than untouched task 3.
    let last = floats(&out.last().unwrap()["p"]);
    assert!(last[1] > last[3], "{last:?}");
}

#[test]
fn shipped_replay_example_runs() {
    let o = ficl(&[
        "teacher",
        "replay",
        "--config",
        "configs/teacher/replay-ficl.toml",
        "--events",
        "configs/teacher/events-example.jsonl",
    ]);
    let out = json_lines(&o);
    assert_eq!(out.len(), 8);
    for line in &out {
        let p = floats(&line["p"]);
        assert_eq!(p.len(), 9);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn bad_teacher_configs_name_the_field() {
    let cases = [
        (
            "alpha = 0.5",
            "alpha = 1.5",
            "teacher.alpha must be in (0, 1] (got 1.5)",
        ),
        (
            "window = 3",
            "window = 1",
            "teacher.window must be >= 2 (got 1)",
        ),
        (
            "temperature = 0.5",
            "temperature = -1.0",
            "teacher.temperature must be finite and > 0 (got -1)",
        ),
        (
            "beta = 2.0",
            "beta = 0.0",
            "teacher.beta must be finite and > 0 (got 0)",
        ),
        (
            "beta = 2.0",
            "beta = 2.0\nepsilon = 1.5",
            "teacher.epsilon must be in [0, 1] (got 1.5)",
        ),
        (
            "beta = 2.0",
            "beta = 2.0\ncost = { fixed = [1.0, 2.0] }",
            "teacher.cost.fixed must have 4 entries, one per task id (got 2)",
        ),
        (
            "beta = 2.0",
            "beta = 2.0\ncost = { fixed = [1.0, 2.0, -3.0, 1.0] }",
            "teacher.cost.fixed[2] must be finite and > 0 (got -3)",
        ),
        (
            "temperature = 0.5",
            "temprature = 0.5",
            "unknown field `temprature`",
        ),
        (
            "kind = \"window\"",
            "kind = \"bandit\"",
            "unknown variant `bandit`",
        ),
        (
            "kind = \"window\"",
            "kind = \"fixed\"\ntask = 4",
            "teacher.task must be a task id in 0..=3 (got 4)",
        ),
        (
            "fidelities = [\"lo\", \"hi\"]",
            "fidelities = [\"lo\", \"hi\"]\ntarget = { difficulty = \"hard\", fidelity = \"HF\" }",
            "curriculum.target.fidelity must be one of [\"lo\", \"hi\"] (got \"HF\")",
        ),
        ("[teacher]", "[teachr]", "missing field `teacher`"),
    ];
    for (from, to, want) in cases {
        assert!(CONFIG_2X2.contains(from), "{from}");
        let o = replay(&CONFIG_2X2.replacen(from, to, 1), EVENTS_2X2);
        assert!(!o.status.success(), "{to} accepted");
        let e = stderr(&o);
        assert!(e.contains(want), "for `{to}` want `{want}` in: {e}");
        assert!(e.contains("replay.toml"), "names the file: {e}");
    }
    // The unknown kind lists the allowed values.
    let o = replay(
        &CONFIG_2X2.replacen("kind = \"window\"", "kind = \"bandit\"", 1),
        "",
    );
    let e = stderr(&o);
    for kind in ["window", "online", "naive", "sampling", "uniform", "fixed"] {
        assert!(e.contains(kind), "{kind} listed in: {e}");
    }
}

#[test]
fn bad_event_lines_name_the_line_and_the_problem() {
    let good = r#"{"task": 0, "iteration": 0, "mean_return": 0.0, "cost": 1.0}"#;
    let cases = [
        (
            r#"{"task": 4, "iteration": 1, "mean_return": 0.0, "cost": 1.0}"#,
            "line 2: task 4 is out of range (the curriculum has 4 tasks, ids 0..=3)",
        ),
        (
            r#"{"task": 0, "iteration": 1, "mean_return": 0.0}"#,
            "line 2: missing field `cost`",
        ),
        (
            r#"{"task": 0, "iteration": 1, "mean_return": 0.0, "cost": -1.0}"#,
            "line 2: cost must be finite and > 0 seconds per step (got -1)",
        ),
        (
            r#"{"task": 0, "iteration": 1, "mean_return": 0.0, "cost": 1.0, "reward": 1}"#,
            "line 2: unknown field `reward`",
        ),
        (
            r#"{"task": 0, "iteration": -1, "mean_return": 0.0, "cost": 1.0}"#,
            "line 2: invalid value: integer `-1`",
        ),
        (
            r#"{"task": 0, "iteration": 1, "mean_return": "high", "cost": 1.0}"#,
            "line 2: invalid type: string \"high\", expected f64",
        ),
        ("not json", "line 2: expected"),
    ];
    for (bad, want) in cases {
        let o = replay(CONFIG_2X2, &format!("{good}\n{bad}\n{good}\n"));
        assert!(!o.status.success(), "{bad} accepted");
        let e = stderr(&o);
        assert!(e.contains(want), "for `{bad}` want `{want}` in: {e}");
        assert!(
            e.contains("events.jsonl line 2"),
            "names file and line: {e}"
        );
        assert!(!e.contains("column"), "no confusing json column: {e}");
    }
    let o = ficl(&[
        "teacher",
        "replay",
        "--config",
        "configs/teacher/replay-ficl.toml",
        "--events",
        "no/such/file.jsonl",
    ]);
    assert!(
        stderr(&o).contains("cannot read events no/such/file.jsonl"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn sim_writes_csv_deterministically() {
    let run = || {
        ficl(&[
            "teacher",
            "sim",
            "--config",
            "configs/teacher/sim-ficl.toml",
            "--iterations",
            "120",
        ])
    };
    let (a, b) = (run(), run());
    assert!(a.status.success(), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout, "same seed, same CSV");
    let text = String::from_utf8(a.stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..5],
        &["iteration", "task", "mean_return", "cost", "p_0"]
    );
    assert_eq!(header[13], "q_0");
    assert_eq!(header.len(), 4 + 18);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 120);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], i as f64);
        assert!((row[4..13].iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let fidelity = row[1] as usize / 3;
        let base = [1.0, 2.0, 5.0][fidelity];
        assert!((row[3] / base - 1.0).abs() < 0.5, "cost noise is small");
    }
    // Another seed, another run; --out writes a file.
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("teacher-sim-out.csv");
    let o = ficl(&[
        "teacher",
        "sim",
        "--config",
        "configs/teacher/sim-ficl.toml",
        "--iterations",
        "120",
        "--seed",
        "7",
        "--out",
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success() && o.stdout.is_empty(), "{}", stderr(&o));
    let written = std::fs::read_to_string(&path).unwrap();
    assert_eq!(written.lines().count(), 121);
    assert_ne!(written, text);
}

#[test]
fn bad_sim_configs_name_the_field() {
    let shipped =
        std::fs::read_to_string(repo_root().join("configs/teacher/sim-ficl.toml")).unwrap();
    let cases = [
        (
            "costs = [1.0, 2.0, 5.0]",
            "costs = [1.0, 2.0]",
            "student.costs must have 3 entries, one per fidelity level (got 2)",
        ),
        (
            "forgetting = 0.0",
            "forgetting = 1.0",
            "student.forgetting must be in [0, 1) (got 1)",
        ),
        (
            "noise = 0.005",
            "noise = -0.1",
            "student.noise must be finite and >= 0 (got -0.1)",
        ),
        (
            "iterations = 1500",
            "iterations = 0",
            "iterations must be >= 1 (got 0)",
        ),
        (
            "forgetting = 0.0",
            "forgeting = 0.0",
            "unknown field `forgeting`",
        ),
        (
            "alpha = 0.1",
            "alpha = 2.0",
            "teacher.alpha must be in (0, 1] (got 2)",
        ),
    ];
    for (from, to, want) in cases {
        assert!(shipped.contains(from), "{from}");
        let c = temp_file("sim.toml", &shipped.replacen(from, to, 1));
        let o = ficl(&["teacher", "sim", "--config", c.to_str().unwrap()]);
        assert!(!o.status.success(), "{to} accepted");
        let e = stderr(&o);
        assert!(e.contains(want), "for `{to}` want `{want}` in: {e}");
    }
}

#[test]
fn bench_writes_csv_and_prints_the_table() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("teacher-bench-out");
    let _ = std::fs::remove_dir_all(&out);
    let run = || {
        ficl(&[
            "teacher",
            "bench",
            "--config",
            "configs/teacher/bench.toml",
            "--seeds",
            "2",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let a = run();
    assert!(a.status.success(), "{}", stderr(&a));
    let csv = std::fs::read_to_string(out.join("teacher-bench.csv")).unwrap();
    assert_eq!(run().stdout, a.stdout, "same seeds, same table");
    assert_eq!(
        std::fs::read_to_string(out.join("teacher-bench.csv")).unwrap(),
        csv
    );
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..6],
        &[
            "teacher",
            "seeds",
            "collapse_rate",
            "cost_to_target_median",
            "cost_to_target_iqr",
            "final_target_return_mean"
        ]
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let shipped = std::fs::read_to_string(repo_root().join("configs/teacher/bench.toml")).unwrap();
    let tables = |name: &str| shipped.lines().filter(|l| l.trim() == name).count();
    let (entries, regimes) = (tables("[[entry]]"), tables("[[regime]]"));
    assert_eq!(rows.len(), entries * regimes);
    let table = String::from_utf8(a.stdout).unwrap();
    assert_eq!(table.lines().count(), 2 + rows.len(), "{table}");
    for row in &rows {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[1], "2");
        assert!(
            table.contains(&format!("| {} | {} |", row[7], row[0])),
            "{row:?}"
        );
        let collapse: f64 = row[2].parse().unwrap();
        assert!((0.0..=1.0).contains(&collapse));
    }
}

#[test]
fn bad_bench_configs_name_the_field() {
    let shipped = std::fs::read_to_string(repo_root().join("configs/teacher/bench.toml")).unwrap();
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("teacher-bench-bad");
    let cases = [
        (
            "return_scale = 0.11",
            "return_scale = -0.1",
            "episodes.return_scale must be finite and > 0 (got -0.1)",
        ),
        (
            "budget = 800.0",
            "budget = 0.0",
            "regime[1].budget must be finite and > 0 (got 0)",
        ),
        (
            "progress_z = 2.0",
            "progress_z = -2.0",
            "entry[7].teacher.progress_z must be finite and >= 0 (got -2)",
        ),
        (
            "rollout_steps = 128",
            "rollout_steps = 0",
            "schedule.rollout_steps must be >= 1 (got 0)",
        ),
        (
            "schedule = \"iteration\"",
            "schedule = \"epoch\"",
            "unknown variant `epoch`",
        ),
    ];
    for (from, to, want) in cases {
        assert!(shipped.contains(from), "{from}");
        let c = temp_file("bench.toml", &shipped.replacen(from, to, 1));
        let o = ficl(&[
            "teacher",
            "bench",
            "--config",
            c.to_str().unwrap(),
            "--seeds",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{to} accepted");
        let e = stderr(&o);
        assert!(e.contains(want), "for `{to}` want `{want}` in: {e}");
        assert!(e.contains("bench.toml"), "names the file: {e}");
    }
}

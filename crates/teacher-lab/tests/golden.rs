//! Golden tests of ficl-core's teachers, driven here because the synthetic student lives here:
//! the teachers' Q-values and probabilities on the shipped example configs, compared
//! digit for digit with files captured from the code *before* the Q-value teachers were merged
//! into one generic teacher (and before the exploration and progress options existed), so that
//! the thesis teacher and its TSCL siblings provably did not move.
//!
//! Numbers are written with `{:e}` (shortest round-trip form), so equality of the text is
//! equality of the `f64`s. `FICL_BLESS=1 cargo test --release --workspace --test golden`
//! rewrites the files; never bless to make a failure go away without saying why in the commit.

use std::fmt::Write;

use ficl_core::curriculum::{Curriculum, CurriculumConfig};
use ficl_core::task::TaskId;
use ficl_core::teacher::{build_teacher, Outcome, PolicyKind, TeacherConfig, TeacherKind};
use ficl_teacher_lab::synthetic::{SimConfig, Simulation};

const SIM: &str = include_str!("../../../configs/teacher/sim-ficl.toml");
const REPLAY: &str = include_str!("../../../configs/teacher/replay-ficl.toml");
const EVENTS: &str = include_str!("../../../configs/teacher/events-example.jsonl");

/// Every `EVERY`th simulated iteration is written (and the last): the trajectory depends on all
/// of them, so a change anywhere shows, and the files stay small.
const EVERY: u64 = 25;

fn golden_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name)
}

fn check(name: &str, got: &str) {
    let path = golden_path(name);
    if std::env::var_os("FICL_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, got).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    for (k, (w, g)) in want.lines().zip(got.lines()).enumerate() {
        assert_eq!(w, g, "{name}: line {} differs", k + 1);
    }
    assert_eq!(want.lines().count(), got.lines().count(), "{name}: lines");
}

fn floats(out: &mut String, v: &[f64]) {
    for x in v {
        write!(out, ",{x:e}").unwrap();
    }
}

/// The sim config as shipped, with `edit` applied to its teacher.
fn sim_csv(edit: impl FnOnce(&mut TeacherConfig)) -> String {
    let mut config: SimConfig = toml::from_str(SIM).unwrap();
    edit(&mut config.teacher);
    let mut sim = Simulation::new(&config).unwrap();
    let mut out = String::from("iteration,task,mean_return,cost,p...,q...\n");
    for i in 0..config.iterations {
        let row = sim.step();
        if i % EVERY == 0 || i + 1 == config.iterations {
            write!(
                out,
                "{},{},{:e},{:e}",
                row.iteration, row.task, row.mean_return, row.cost
            )
            .unwrap();
            floats(&mut out, &row.p);
            floats(&mut out, &row.q);
            out.push('\n');
        }
    }
    out
}

#[test]
fn sim_window_thesis_ficl() {
    check("sim-window.csv", &sim_csv(|_| {}));
}

#[test]
fn sim_online() {
    check("sim-online.csv", &sim_csv(|t| t.kind = TeacherKind::Online));
}

#[test]
fn sim_naive() {
    check("sim-naive.csv", &sim_csv(|t| t.kind = TeacherKind::Naive));
}

#[test]
fn sim_sampling() {
    check(
        "sim-sampling.csv",
        &sim_csv(|t| t.kind = TeacherKind::Sampling),
    );
}

#[test]
fn sim_window_tscl_signed_epsilon_greedy() {
    check(
        "sim-window-tscl-signed-egreedy.csv",
        &sim_csv(|t| {
            t.cost_aware = false;
            t.signed = true;
            t.policy = PolicyKind::EpsilonGreedy;
            t.epsilon = 0.2;
        }),
    );
}

#[test]
fn replay_example_every_q_kind() {
    #[derive(serde::Deserialize)]
    struct Replay {
        curriculum: CurriculumConfig,
        teacher: TeacherConfig,
    }
    let config: Replay = toml::from_str(REPLAY).unwrap();
    let curriculum = Curriculum::from_config(&config.curriculum).unwrap();
    let mut out = String::new();
    for kind in [
        TeacherKind::Window,
        TeacherKind::Online,
        TeacherKind::Naive,
        TeacherKind::Sampling,
    ] {
        let cfg = TeacherConfig {
            kind,
            ..config.teacher.clone()
        };
        let mut teacher = build_teacher(&cfg, &curriculum).unwrap();
        for line in EVENTS.lines().filter(|l| !l.trim().is_empty()) {
            let o: Event = serde_json_line(line);
            teacher.observe(&Outcome {
                task: TaskId(o.task),
                iteration: o.iteration,
                mean_return: o.mean_return,
                cost: o.cost,
            });
            write!(out, "{},{},{}", kind.as_str(), o.iteration, o.task).unwrap();
            floats(&mut out, &teacher.q_values());
            floats(&mut out, &teacher.probabilities());
            floats(&mut out, &teacher.costs());
            out.push('\n');
        }
    }
    check("replay-example.csv", &out);
}

#[derive(serde::Deserialize)]
struct Event {
    task: usize,
    iteration: u64,
    mean_return: f64,
    cost: f64,
}

/// The example's lines are flat `{"key": number, ...}` objects; ficl-core has no JSON parser,
/// and TOML's inline tables read them once `":` becomes `" =`.
fn serde_json_line(line: &str) -> Event {
    #[derive(serde::Deserialize)]
    struct Wrap {
        e: Event,
    }
    let w: Wrap = toml::from_str(&format!("e = {}", line.replace("\":", "\" ="))).unwrap();
    w.e
}

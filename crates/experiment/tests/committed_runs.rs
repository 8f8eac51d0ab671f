//! The committed run directories (docs/) stay usable as the config rules change: every
//! `config.toml` under docs/ loads as a resolved config, and re-costing a committed cost-blind
//! run reproduces the committed re-costed copy (the committed runs hold no checkpoints, so
//! resume and evaluation of an older config shape are tested on a fresh run in the cli tests:
//! `run_directories_of_older_config_shapes_resume_recost_and_evaluate`).

use std::path::{Path, PathBuf};

use ficl_experiment::campaign::recost::recost;
use ficl_experiment::config::load::load_resolved;
use ficl_experiment::config::CostRegime;

fn docs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs")
}

fn run_configs(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            run_configs(&p, out);
        } else if p.file_name().is_some_and(|n| n == "config.toml") {
            out.push(p);
        }
    }
}

#[test]
fn every_committed_run_config_loads() {
    let mut found = Vec::new();
    run_configs(&docs(), &mut found);
    assert!(
        found.len() >= 50,
        "committed run directories: {}",
        found.len()
    );
    for p in &found {
        let cfg = load_resolved(p, &[]).unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
        let knobs = (
            cfg.run.min_steps_per_iteration.is_some(),
            cfg.run.rollout_steps.is_some(),
        );
        assert!(
            knobs == (true, false) || knobs == (false, true),
            "{}: one schedule knob",
            p.display()
        );
    }
}

fn campaign_run(prefix: &str) -> PathBuf {
    let runs = docs().join("results/2026-12-15/campaign/runs");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&runs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .collect();
    found.sort();
    assert_eq!(found.len(), 1, "{prefix}: {found:?}");
    found.pop().unwrap()
}

#[test]
fn recosting_a_committed_run_reproduces_its_committed_copy() {
    let source = campaign_run("hf-noncl-measured__campaign__seed1__");
    let committed = campaign_run("hf-noncl-thesis__campaign__seed1__");
    let mut target = load_resolved(&source.join("config.toml"), &[]).unwrap();
    target.run.cost_regime = CostRegime::Thesis;
    target.run.method = "hf-noncl-thesis".into();
    let out = tempfile::tempdir().unwrap();
    let made = recost(&source, &target, out.path()).unwrap();
    for f in ["iterations.csv", "teacher.csv", "eval.csv", "summary.json"] {
        let want = std::fs::read_to_string(committed.join(f)).unwrap();
        let got = std::fs::read_to_string(made.join(f)).unwrap();
        assert!(got == want, "{f} differs from the committed re-costed run");
    }
    let want = load_resolved(&committed.join("config.toml"), &[]).unwrap();
    let got = load_resolved(&made.join("config.toml"), &[]).unwrap();
    assert_eq!(
        got.resolved_toml().unwrap(),
        want.resolved_toml().unwrap(),
        "the same config, in today's shape"
    );
}

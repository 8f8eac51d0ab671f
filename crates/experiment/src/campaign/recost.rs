//! Re-costing: a finished run as if it had been made under another cost regime (docs/method.md §8.3).
//!
//! The decisions of a method whose teacher ignores costs (HF TSCL, HF non-CL) do not depend on
//! the regime, so it is run once and its logs are recomputed from their step counts under each
//! modelled table instead of running it again: every time column of `iterations.csv`,
//! `teacher.csv` and `eval.csv`, and `summary.json`. The result is the run the regime would have
//! produced, bit for bit (tested), provided nothing in the run followed the clock: its budget
//! and evaluation cadence must be on iterations or env steps, not training seconds (learning-
//! rate annealing follows the budget, so it is then on steps too). With the episode schedule the
//! logs keep steps per iteration, not per task, so a run re-costs only if all its tasks share one
//! fidelity.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use ficl_core::curriculum::Curriculum;
use ficl_core::teacher::TeacherKind;
use ficl_core::TaskId;
use ficl_run_dir::layout::{
    write_atomic, RunDir, GENERALISATION_FILE, HELDOUT_FILE, TASK_STEPS_FILE, TRAJECTORIES_FILE,
    VISION_FILE,
};
use ficl_run_dir::metrics::{
    eval_columns, iteration_columns, read_evals, read_iterations_and_header, read_teacher,
    teacher_columns, CsvSink,
};
use ficl_run_dir::summary::Summary;

use crate::config::{ExperimentConfig, Schedule, TeacherCost};
use crate::run::clock::Clock;

/// Re-costs the finished run in `run` under the cost regime of `target` (a copy of the run's
/// config with `run.cost_regime` and, usually, `run.method` changed), into a
/// new run directory under `out`. Returns that directory.
pub fn recost(run: &Path, target: &ExperimentConfig, out: &Path) -> Result<PathBuf> {
    let dir = RunDir::open(run)?;
    let source = crate::config::load::load_resolved(&dir.config(), &[])?;
    check_recostable(&source, target)
        .with_context(|| format!("{} cannot be re-costed", run.display()))?;
    let summary = Summary::read(&dir.summary())
        .with_context(|| format!("{} has not finished (no summary.json)", run.display()))?;
    let curriculum = Curriculum::from_config(&target.curriculum)?;
    let Some(table) = target.run.cost_table() else {
        bail!("re-costing needs a modelled cost regime (run.cost_regime = \"thesis\" or a cost table)");
    };
    let clock = Clock::modelled(&table, &curriculum)?;

    // A run written before some columns existed is re-costed in its own columns.
    let (layout, mut iterations) = read_iterations_and_header(&dir.iterations())?;
    let (mut cum_sample_s, mut cum_update_s) = (0.0, 0.0);
    for r in &mut iterations {
        r.sample_s = match r.task {
            Some(task) => clock.sample_s(0.0, TaskId(task), r.steps),
            None => clock.mixed_sample_s(0.0, &[r.steps]),
        };
        r.update_s = clock.update_s(0.0, r.steps);
        r.cost_per_step = r.sample_s / r.steps.max(1) as f64;
        cum_sample_s += r.sample_s;
        cum_update_s += r.update_s;
        r.cum_sample_s = cum_sample_s;
        r.cum_update_s = cum_update_s;
        r.cum_train_s = cum_sample_s + cum_update_s;
        r.steps_per_s = r.steps as f64 / (r.sample_s + r.update_s).max(1e-12);
    }
    let by_iteration = |i: u64| iterations.iter().find(|r| r.iteration == i);

    let mut teacher = read_teacher(&dir.teacher())?;
    for t in &mut teacher {
        let it = by_iteration(t.iteration)
            .context("teacher.csv names an iteration that iterations.csv lacks")?;
        let sampling = match it.task {
            Some(_) => it.cost_per_step,
            None => clock.fixed_step_s(TaskId(t.task)).unwrap_or(f64::NAN),
        };
        t.cost_per_step = match target.run.teacher_cost {
            TeacherCost::Sampling => sampling,
            TeacherCost::SamplingAndUpdate => sampling + it.update_s / it.steps.max(1) as f64,
        };
    }

    let mut evals = read_evals(&dir.eval())?;
    let target_cost = clock.fixed_step_s(curriculum.target()).unwrap_or(f64::NAN);
    for e in &mut evals {
        let (sample, update) =
            by_iteration(e.iteration).map_or((0.0, 0.0), |r| (r.cum_sample_s, r.cum_update_s));
        e.cum_sample_s = sample;
        e.cum_train_s = sample + update;
        let steps = (e.mean_length * e.episodes as f64).round() as u64;
        e.eval_s = target_cost * steps as f64;
    }

    let rc = &target.run;
    let new = RunDir::create(out, &rc.method, &summary.config, rc.seed)?;
    let text = toml::to_string(target).context("while serialising the re-costed config")?;
    write_atomic(&new.config(), text.as_bytes())?;
    let n = curriculum.len();
    let mut sink = CsvSink::create_in_layout(&new.iterations(), &iteration_columns(n), &layout)?;
    for r in &iterations {
        sink.write_iteration(r)?;
    }
    let mut sink = CsvSink::create(&new.teacher(), &teacher_columns(n))?;
    for t in &teacher {
        sink.write_teacher(t)?;
    }
    let mut sink = CsvSink::create(&new.eval(), &eval_columns())?;
    for e in &evals {
        sink.write_eval(e)?;
    }
    // Evaluations after training and the decisions per task do not depend on costs: they carry
    // over as they are.
    for (file, to) in [
        (TASK_STEPS_FILE, new.root().join(TASK_STEPS_FILE)),
        (GENERALISATION_FILE, new.generalisation()),
        (VISION_FILE, new.vision()),
        (TRAJECTORIES_FILE, new.trajectories()),
        (HELDOUT_FILE, new.root().join(HELDOUT_FILE)),
    ] {
        let from = dir.root().join(file);
        if from.is_file() {
            std::fs::copy(&from, to)?;
        }
    }
    let resummed = Summary::from_rows(
        &rc.method,
        &summary.config,
        rc.seed,
        summary.machine.clone(),
        &summary.stop_reason,
        &iterations,
        &evals,
    );
    write_atomic(&new.summary(), resummed.to_json().as_bytes())?;
    Ok(new.root().to_path_buf())
}

/// Whether a run of `config` can be re-costed: nothing it decides follows the costs or the clock.
pub fn cost_blind(config: &ExperimentConfig) -> bool {
    why_not_cost_blind(config).is_none()
}

/// Why a run of `config` cannot be re-costed, if it cannot.
fn why_not_cost_blind(config: &ExperimentConfig) -> Option<&'static str> {
    let t = &config.teacher;
    let rc = &config.run;
    if t.cost_aware
        && !matches!(
            t.kind,
            TeacherKind::Fixed | TeacherKind::Uniform | TeacherKind::Gated
        )
    {
        Some("its teacher is cost-aware, so its decisions depend on the costs: run it under each regime instead")
    } else if rc.budget.train_seconds.is_some() {
        Some("its budget is in training seconds (run.budget.train_seconds), which follow the clock; use env_steps or iterations")
    } else if rc.eval_every_train_s.is_some() {
        Some("its evaluations follow the training seconds (run.eval_every_train_s); use run.eval_every_env_steps")
    } else if rc.schedule == Schedule::Episode && config.curriculum.fidelities.len() > 1 {
        Some("it mixes fidelities on the episode schedule, whose logs do not keep steps per fidelity")
    } else {
        None
    }
}

/// Why `source` cannot be re-costed into `target`, if it cannot.
fn check_recostable(source: &ExperimentConfig, target: &ExperimentConfig) -> Result<()> {
    if let Some(why) = why_not_cost_blind(source) {
        bail!("{why}");
    }
    let (mut a, mut b) = (source.clone(), target.clone());
    for c in [&mut a, &mut b] {
        c.run.method = String::new();
        c.run.cost_regime = Default::default();
        c.run.teacher_cost = Default::default();
        c.run.progress = true;
    }
    if toml::to_string(&a)? != toml::to_string(&b)? {
        bail!("the target config differs from the run's in more than run.method, run.cost_regime and run.teacher_cost");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Budget, CostRegime, FixedCost};
    use crate::run::runner::{run, RunOptions, Start};
    use crate::test_support::{config, setup, NudgeStudent};

    fn table(lf: f64, hf: f64, update: f64) -> FixedCost {
        FixedCost {
            sample_s_per_step: [("LF1".to_string(), lf), ("HF".to_string(), hf)].into(),
            update_s_per_step: update,
        }
    }

    fn made_under(cfg: &ExperimentConfig, fixed: FixedCost, out: &Path) -> PathBuf {
        let mut cfg = cfg.clone();
        cfg.run.cost_regime = CostRegime::Table(fixed);
        run(
            setup(cfg, NudgeStudent::new(1)),
            Start::Fresh(out.into()),
            RunOptions::default(),
        )
        .unwrap()
        .dir
    }

    fn assert_recost_equals_run_made_under_it(cfg: ExperimentConfig) {
        let (a, b, c) = (
            tempfile::tempdir().unwrap(),
            tempfile::tempdir().unwrap(),
            tempfile::tempdir().unwrap(),
        );
        let cheap = made_under(&cfg, table(0.001, 0.005, 0.0001), a.path());
        let costly = made_under(&cfg, table(0.007, 0.035, 0.00125), b.path());
        let mut target = cfg.clone();
        target.run.cost_regime = CostRegime::Table(table(0.007, 0.035, 0.00125));
        let recosted = recost(&cheap, &target, c.path()).unwrap();
        for f in [
            "config.toml",
            "iterations.csv",
            "teacher.csv",
            "eval.csv",
            "summary.json",
        ] {
            let want = std::fs::read_to_string(costly.join(f)).unwrap();
            let got = std::fs::read_to_string(recosted.join(f)).unwrap();
            assert_eq!(got, want, "{f}");
        }
        let before = std::fs::read_to_string(cheap.join("iterations.csv")).unwrap();
        assert_ne!(
            before,
            std::fs::read_to_string(costly.join("iterations.csv")).unwrap()
        );
    }

    fn tscl(schedule: Schedule) -> ExperimentConfig {
        let budget = Budget {
            env_steps: Some(150),
            ..Budget::default()
        };
        let mut cfg = config(budget, true);
        cfg.teacher.cost_aware = false;
        if schedule == Schedule::Episode {
            crate::test_support::on_episode_schedule(&mut cfg, 10);
        }
        cfg.run.eval_every_env_steps = Some(40);
        cfg
    }

    #[test]
    fn a_recosted_run_equals_the_run_made_under_that_regime() {
        // Thesis schedule, two fidelities: each iteration has one task, so its cost is known.
        assert_recost_equals_run_made_under_it(tscl(Schedule::Iteration));
        // Episode schedule on one fidelity (HF TSCL's shape).
        let mut cfg = tscl(Schedule::Episode);
        cfg.curriculum.fidelities = vec!["HF".into()];
        assert_recost_equals_run_made_under_it(cfg);
    }

    #[test]
    fn runs_whose_decisions_follow_the_costs_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let ok = tscl(Schedule::Iteration);
        let target = |cfg: &ExperimentConfig| {
            let mut t = cfg.clone();
            t.run.cost_regime = CostRegime::Table(table(0.007, 0.035, 0.00125));
            t
        };
        let refusal = |source: &ExperimentConfig, target: &ExperimentConfig| {
            let made = made_under(source, table(0.001, 0.005, 0.0001), dir.path());
            format!("{:#}", recost(&made, target, dir.path()).unwrap_err())
        };
        let mut aware = ok.clone();
        aware.teacher.cost_aware = true;
        let err = refusal(&aware, &target(&aware));
        assert!(
            err.contains("cannot be re-costed") && err.contains("cost-aware"),
            "{err}"
        );
        let mut timed = ok.clone();
        timed.run.budget.train_seconds = Some(1.0);
        let err = refusal(&timed, &target(&timed));
        assert!(err.contains("training seconds"), "{err}");
        let mut other = target(&ok);
        other.ppo.learning_rate *= 2.0;
        let err = refusal(&ok, &other);
        assert!(err.contains("differs from the run's"), "{err}");
    }
}

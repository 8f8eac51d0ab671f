//! Rows to build test run directories from, for this crate's tests and, with the `testing`
//! feature, other crates' (the report's): one definition of a plausible row.

use crate::metrics::{EvalRow, IterationRow, UpdateMetrics};

/// An `iterations.csv` row of iteration `i` on `task` of `n` tasks.
pub fn iter_row(i: u64, task: usize, n: usize) -> IterationRow {
    IterationRow {
        iteration: i,
        task: Some(task),
        difficulty: "near".into(),
        fidelity: "LF1".into(),
        steps: 100,
        episodes: 2,
        mean_return: 0.5 * i as f64,
        mean_length: 50.0,
        success_rate: 0.5,
        cost_per_step: 0.001,
        sample_s: 0.1,
        update_s: 0.05,
        cum_sample_s: 0.1 * i as f64,
        cum_update_s: 0.05 * i as f64,
        cum_train_s: 0.15 * i as f64,
        cum_steps: 100 * i,
        steps_per_s: 666.5,
        update: UpdateMetrics {
            policy_loss: -0.01,
            ..UpdateMetrics::default()
        },
        q: vec![0.25; n],
        p: vec![1.0 / n as f64; n],
    }
}

/// An `eval.csv` row of iteration `i`.
pub fn eval_row(i: u64, ret: f64, frac: f64) -> EvalRow {
    EvalRow {
        iteration: i,
        cum_train_s: 2.0 * i as f64,
        cum_sample_s: 1.5 * i as f64,
        cum_steps: 100 * i,
        episodes: 4,
        mean_return: ret,
        std_return: 0.0,
        mean_frac_tmax: frac,
        success_rate: 0.0,
        mean_length: 0.0,
        eval_s: 0.5,
    }
}

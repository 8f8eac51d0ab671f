//! One resume path for every way a run continues — `ficl train --resume`, `ficl compare
//! --resume` and a Slurm array task: the run goes on under its own `config.toml`, never under
//! a config re-resolved from today's files, and anything that would change it is either a
//! `--set` from the short list of [`RESUME_SETTABLE`] or refused by name.
//!
//! A comparison also hands [`resume_config`] the cell's config as the compare config resolves
//! it *now*. Both are normalised (each parsed into today's typed config, so a field added
//! since the cell started takes its default on both sides, and serialised again) and compared
//! key by key, leaving out the keys of [`RESULT_NEUTRAL`]. A difference stops the resume with a
//! message that names every differing key with both values, unless the caller accepts the
//! changes: then the cell continues under the new values, its `config.toml` is rewritten and
//! each accepted key is a row of its `settings.csv` (from which iteration it applies).

use std::path::Path;

use anyhow::{bail, Context, Result};
use ficl_run_dir::layout::{write_atomic, CONFIG_FILE};
use ficl_run_dir::lock::RunLock;

use crate::config::load::load_resolved;
use crate::config::ExperimentConfig;
use crate::run::run_logs::record_settings;

/// What a `--set` may change on resume: the budget (to extend or shorten a run), the learning
/// rate (to continue past a NaN more carefully), and what never changes results.
pub const RESUME_SETTABLE: &str = "run.budget.*, ppo.learning_rate, run.threads and run.progress";

/// Keys whose values never change what a run computes (the thread count, the progress bar)
/// or that a comparison sets per cell (its seed and method label): left out of the check.
pub const RESULT_NEUTRAL: [&str; 4] = ["run.threads", "run.progress", "run.seed", "run.method"];

/// How a run is to be resumed.
#[derive(Clone, Copy, Debug)]
pub struct ResumeRequest<'a> {
    /// The run directory.
    pub dir: &'a Path,
    /// `--set` assignments for the rest of the run (each checked against [`RESUME_SETTABLE`]).
    pub sets: &'a [String],
    /// The cell's config as its comparison resolves it today; `None` for `ficl train --resume`.
    pub expected: Option<&'a ExperimentConfig>,
    /// Continue under the differing values of `expected` instead of stopping.
    pub accept_changes: bool,
    /// Take over the directory's lock from a writer that seems alive (`--break-lock`).
    pub break_lock: bool,
}

/// Whether `key` (a dotted path) may be `--set` on resume.
fn settable(key: &str) -> bool {
    key.starts_with("run.budget.")
        || key == "ppo.learning_rate"
        || key == "run.threads"
        || key == "run.progress"
}

/// The config the run in `request.dir` continues under: its own `config.toml`, with the
/// request's `--set`s, or (a comparison's cell) the compare config's values where they differ
/// and the request accepts them. A `--set` outside [`RESUME_SETTABLE`] or an unaccepted
/// difference is an error naming the keys. When the result differs from the stored config, the
/// stored one is rewritten (under the run's lock) and the changes that can change results are
/// appended to `settings.csv`.
pub fn resume_config(request: ResumeRequest<'_>) -> Result<ExperimentConfig> {
    for s in request.sets {
        let key = s.split('=').next().unwrap_or_default().trim();
        if !settable(key) {
            bail!(
                "--resume accepts --set only for {RESUME_SETTABLE} (got {key:?}): other changes would make the run inconsistent"
            );
        }
    }
    let path = request.dir.join(CONFIG_FILE);
    let context = || format!("while loading the run's config ({})", path.display());
    let stored = load_resolved(&path, &[]).with_context(context)?;
    let mut changes: Vec<String> = request.sets.to_vec();
    let config = match request.expected {
        None => load_resolved(&path, request.sets).with_context(context)?,
        Some(expected) => {
            let differing = config_differences(&stored, expected)?;
            if !differing.is_empty() && !request.accept_changes {
                bail!(
                    "{} was started under another config than the comparison's files resolve to now: {}. \
                     Restore the files (or the defaults) it started with, or pass --accept-config-changes \
                     to continue it under the new values (recorded in its settings.csv)",
                    request.dir.display(),
                    listed(&differing)
                );
            }
            changes.extend(differing.iter().map(|d| format!("{}={}", d.key, d.now)));
            expected.clone()
        }
    };
    let text = config.resolved_toml()?;
    if text != stored.resolved_toml()? {
        // Under the run's lock, so a live writer's config is never rewritten; released again
        // for the run, which takes it for its whole length.
        let _lock = RunLock::acquire(request.dir, request.break_lock)?;
        write_atomic(&path, text.as_bytes())?;
        changes.retain(|set| {
            let key = set.split('=').next().unwrap_or_default().trim();
            !RESULT_NEUTRAL.contains(&key)
        });
        record_settings(request.dir, &changes)?;
    }
    Ok(config)
}

/// One key whose value differs between a run's stored config and today's.
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    /// Dotted path, e.g. `ppo.learning_rate`.
    pub key: String,
    /// The stored value as a TOML literal (`absent` where the key is missing).
    pub stored: String,
    /// Today's value as a TOML literal (`absent` where the key is missing).
    pub now: String,
}

/// `key (run: A, now: B); …`: the differences as a refusal names them.
pub fn listed(differing: &[Difference]) -> String {
    let items: Vec<String> = differing
        .iter()
        .map(|d| format!("{} (run: {}, now: {})", d.key, d.stored, d.now))
        .collect();
    items.join("; ")
}

/// The keys (outside [`RESULT_NEUTRAL`]) whose values differ between two configs, compared
/// as normalised trees: tables key by key, every other value whole.
pub fn config_differences(
    stored: &ExperimentConfig,
    now: &ExperimentConfig,
) -> Result<Vec<Difference>> {
    let tree = |c: &ExperimentConfig| -> Result<toml::Table> {
        let mut resolved = c.clone();
        resolved.run.resolve();
        Ok(toml::Table::try_from(&resolved)?)
    };
    let mut out = Vec::new();
    diff_tables("", &tree(stored)?, &tree(now)?, &mut out);
    out.retain(|d| !RESULT_NEUTRAL.contains(&d.key.as_str()));
    Ok(out)
}

fn diff_tables(prefix: &str, a: &toml::Table, b: &toml::Table, out: &mut Vec<Difference>) {
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(ta)), Some(toml::Value::Table(tb))) => {
                diff_tables(&key, ta, tb, out)
            }
            (va, vb) if va != vb => {
                let literal =
                    |v: Option<&toml::Value>| v.map_or("absent".to_string(), |v| v.to_string());
                out.push(Difference {
                    key,
                    stored: literal(va),
                    now: literal(vb),
                });
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load::parse_tree;

    fn config(extra: &str) -> ExperimentConfig {
        let text = format!(
            "[run]\nmethod = \"ficl\"\nbudget = {{ iterations = 1 }}\n[curriculum]\ndifficulties = [\"near\", \"far\"]\nfidelities = [\"LF1\", \"HF\"]\n{extra}"
        );
        let cfg: ExperimentConfig = parse_tree(toml::from_str(&text).unwrap()).unwrap();
        cfg.validate().unwrap();
        cfg
    }

    #[test]
    fn differences_name_each_key_with_both_values_and_skip_the_neutral_ones() {
        let a = config("[ppo]\nlearning_rate = 0.0003\n");
        let mut b = config("[ppo]\nlearning_rate = 0.0001\n[teacher]\ntemperature = 0.5\n");
        b.run.threads = 1;
        b.run.seed = 99;
        b.run.method = "other".into();
        let d = config_differences(&a, &b).unwrap();
        let keys: Vec<&str> = d.iter().map(|d| d.key.as_str()).collect();
        assert_eq!(keys, ["ppo.learning_rate", "teacher.temperature"], "{d:?}");
        assert_eq!(d[0].stored, "0.0003");
        assert_eq!(d[0].now, "0.0001");
        assert!(config_differences(&a, &a.clone()).unwrap().is_empty());
    }

    #[test]
    fn only_the_listed_keys_may_be_set_on_resume() {
        for ok in [
            "run.budget.env_steps",
            "ppo.learning_rate",
            "run.threads",
            "run.progress",
        ] {
            assert!(settable(ok), "{ok}");
        }
        for refused in [
            "ppo.clip_coef",
            "run.seed",
            "teacher.temperature",
            "run.budgetx",
        ] {
            assert!(!settable(refused), "{refused}");
        }
    }
}

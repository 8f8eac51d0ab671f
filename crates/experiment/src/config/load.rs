//! Reading config files: `base` inheritance, `--set` overrides, and typed errors naming the field.
//!
//! The pipeline works on the TOML value tree, and only the final tree is deserialised:
//!
//! 1. **Inheritance.** A document may start with `base = "base.toml"` (or a list of files,
//!    merged left to right), paths relative to the document; `"scenario:NAME"` is a scenario
//!    preset compiled into the binary (`ficl_drone::presets`: `thesis`, `seeing`). The bases are loaded recursively,
//!    then the document is merged over them *table-wise*: tables merge key by key, any other
//!    value (numbers, strings, arrays) is replaced whole. A cycle is an error. The `base` key
//!    itself never reaches the typed config.
//! 2. **Compare overrides.** A compare document's `[override]` table is merged the same way
//!    over every method's tree.
//! 3. **`--set a.b.c=v`**, in command-line order. `v` is parsed as a TOML literal (`1e-4`,
//!    `true`, `[1, 2]`, `"x"`, `{ LF1 = 0.01 }`); anything that does not parse is taken as a
//!    string, so `--set run.method=ficl` works without quotes. Missing tables are created.
//! 4. **Deserialise** with `deny_unknown_fields` everywhere; the error names the field's full
//!    path, e.g. `ppo.lerning_rate: unknown field ...`, and the file it came from.
//!
//! **A budget is written whole** (the tables of [`REPLACED_WHOLE`]): a `run.budget` in a file
//! or in a compare config's `[override.run]` replaces the inherited budget instead of merging
//! with it, since the run stops at the first limit reached and a limit kept from a base would
//! silently cut it short. On the command line, the first `--set run.budget…` replaces the
//! budget the files give, and further ones add limits to it:
//! `--set run.budget.iterations=5 --set run.budget.env_steps=1000` is the budget
//! `{ iterations = 5, env_steps = 1000 }`.
//!
//! **The layer that chooses the schedule owns its knobs**: a file, override or `--set` that
//! writes `run.schedule` drops the other schedule's knob (`min_steps_per_iteration` or
//! `rollout_steps`) inherited from below it, so `ficl-improved.toml` (episode) can build on a
//! base written for the iteration schedule; a knob the chosen schedule does not use that is
//! written in the same layer or above it is an error.
//!
//! Two entry points: [`load_experiment`] for configs a user writes (a knob the chosen schedule
//! does not use is an error, legacy fields are refused with what replaces them) and
//! [`load_resolved`] for a run directory's `config.toml`, which also accepts what older
//! versions wrote there.
//!
//! What it deliberately does not do: environment-variable expansion or includes of sub-tables.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde::de::DeserializeOwned;

use crate::config::sweep::Variant;
use crate::config::{CompareConfig, ExperimentConfig, Schedule};

/// Reads `path` and its `base` chain into one merged tree (without the `base` key).
pub fn load_tree(path: &Path) -> Result<toml::Table> {
    let mut stack = Vec::new();
    load_tree_inner(path, &mut stack)
}

fn load_tree_inner(path: &Path, stack: &mut Vec<PathBuf>) -> Result<toml::Table> {
    let canonical = path
        .canonicalize()
        .with_context(|| format!("config file {} not found", path.display()))?;
    if stack.contains(&canonical) {
        bail!(
            "config {} inherits from itself (base cycle)",
            path.display()
        );
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("while reading config {}", path.display()))?;
    let mut doc: toml::Table = toml::from_str(&text)
        .with_context(|| format!("while parsing config {}", path.display()))?;
    let bases = match doc.remove("base") {
        None => Vec::new(),
        Some(toml::Value::String(s)) => vec![s],
        Some(toml::Value::Array(a)) => a
            .into_iter()
            .map(|v| match v {
                toml::Value::String(s) => Ok(s),
                other => Err(anyhow!("base entries must be file names (got {other})")),
            })
            .collect::<Result<_>>()
            .with_context(|| format!("in config {}", path.display()))?,
        Some(other) => bail!(
            "base must be a file name or a list of file names (got {other}) in config {}",
            path.display()
        ),
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    stack.push(canonical);
    let mut merged = toml::Table::new();
    for base in bases {
        if let Some(preset) = scenario_base(&base) {
            let tree = preset.with_context(|| format!("base of config {}", path.display()))?;
            merge_tables(&mut merged, tree);
            continue;
        }
        let base_path = dir.join(&base);
        let tree = load_tree_inner(&base_path, stack)
            .with_context(|| format!("base of config {}", path.display()))?;
        merge_tables(&mut merged, tree);
    }
    stack.pop();
    merge_tables(&mut merged, doc);
    Ok(merged)
}

/// How a `base` entry names a scenario preset instead of a file.
pub const SCENARIO_BASE: &str = "scenario:";

/// The tables of the scenario preset a `base` entry names (`scenario:seeing`), `None` for a
/// file name.
pub fn scenario_base(base: &str) -> Option<Result<toml::Table>> {
    let name = base.strip_prefix(SCENARIO_BASE)?;
    Some(
        ficl_drone::presets::preset(name)
            .map(|p| p.tables())
            .map_err(|e| anyhow!("base {base:?}: {e}")),
    )
}

/// Tables that a config writes whole: merging replaces them instead of merging key by key.
pub const REPLACED_WHOLE: &[&[&str]] = &[&["run", "budget"]];

/// Merges `over` into `dst`: tables recursively (but those of [`REPLACED_WHOLE`] replaced),
/// everything else replaced.
pub fn merge_tables(dst: &mut toml::Table, over: toml::Table) {
    if let Some(schedule) = over
        .get("run")
        .and_then(|r| r.get("schedule"))
        .and_then(|s| s.as_str())
    {
        drop_unused_knob(dst, schedule);
    }
    merge_at(dst, over, &mut Vec::new());
}

/// Removes from `tree` the `[run]` knob that the schedule named `schedule` does not use.
fn drop_unused_knob(tree: &mut toml::Table, schedule: &str) {
    if let (Some(knob), Some(toml::Value::Table(run))) =
        (Schedule::unused_knob(schedule), tree.get_mut("run"))
    {
        run.remove(knob);
    }
}

fn merge_at(dst: &mut toml::Table, over: toml::Table, path: &mut Vec<String>) {
    for (key, value) in over {
        path.push(key.clone());
        let whole = REPLACED_WHOLE.iter().any(|p| p.iter().eq(path.iter()));
        match (dst.get_mut(&key), value) {
            (Some(toml::Value::Table(d)), toml::Value::Table(o)) if !whole => merge_at(d, o, path),
            (_, v) => {
                dst.insert(key, v);
            }
        }
        path.pop();
    }
}

/// Applies `--set` assignments in order; the first that writes into a table of
/// [`REPLACED_WHOLE`] (`run.budget`, `run.budget.iterations`, …) first removes the table the
/// files gave, so the command line's budget is the whole budget.
pub fn apply_sets(tree: &mut toml::Table, sets: &[String]) -> Result<()> {
    let mut replaced = vec![false; REPLACED_WHOLE.len()];
    for assignment in sets {
        let key = assignment.split_once('=').map_or("", |(k, _)| k.trim());
        let parts: Vec<&str> = key.split('.').collect();
        for (i, whole) in REPLACED_WHOLE.iter().enumerate() {
            if !replaced[i] && parts.len() >= whole.len() && parts[..whole.len()] == whole[..] {
                remove_path(tree, whole);
                replaced[i] = true;
            }
        }
        if key == "run.schedule" {
            if let Some((_, value)) = assignment.split_once('=') {
                if let toml::Value::String(name) = parse_literal(value.trim()) {
                    drop_unused_knob(tree, &name);
                }
            }
        }
        apply_set(tree, assignment)?;
    }
    Ok(())
}

fn remove_path(tree: &mut toml::Table, path: &[&str]) {
    let Some((last, parents)) = path.split_last() else {
        return;
    };
    let mut table = tree;
    for p in parents {
        match table.get_mut(*p) {
            Some(toml::Value::Table(t)) => table = t,
            _ => return,
        }
    }
    table.remove(*last);
}

/// Parses a `--set` value: a TOML literal, else a plain string.
pub fn parse_literal(text: &str) -> toml::Value {
    let doc = format!("v = {text}");
    match toml::from_str::<toml::Table>(&doc) {
        Ok(mut t) => t
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(text.to_string())),
        Err(_) => toml::Value::String(text.to_string()),
    }
}

/// Applies one `a.b.c=value` assignment to the tree.
pub fn apply_set(tree: &mut toml::Table, assignment: &str) -> Result<()> {
    let (key, value) = assignment.split_once('=').ok_or_else(|| {
        anyhow!("--set expects KEY=VALUE, e.g. ppo.learning_rate=1e-4 (got {assignment:?})")
    })?;
    let key = key.trim();
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        bail!("--set key {key:?} has an empty component");
    }
    let mut table = tree;
    for (depth, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = table
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match entry {
            toml::Value::Table(t) => t,
            _ => bail!("--set {key}: {} is not a table", parts[..=depth].join(".")),
        };
    }
    let last = parts[parts.len() - 1];
    table.insert(last.to_string(), parse_literal(value.trim()));
    Ok(())
}

/// Deserialises a tree into `T`; errors carry the full field path (`ppo.lerning_rate: …`).
pub fn parse_tree<T: DeserializeOwned>(tree: toml::Table) -> Result<T> {
    let value = toml::Value::Table(tree);
    serde_path_to_error::deserialize(value).map_err(|err| {
        let path = err.path().to_string();
        let inner = err.into_inner();
        if path == "." || path.is_empty() {
            anyhow!("{inner}")
        } else {
            anyhow!("{path}: {inner}")
        }
    })
}

/// Loads one run's config as a user wrote it: file (with bases), then `--set`s, then typed and
/// validated (a knob the chosen schedule does not use is an error).
pub fn load_experiment(path: &Path, sets: &[String]) -> Result<ExperimentConfig> {
    let mut tree = load_tree(path)?;
    if tree.contains_key("compare") {
        bail!(
            "{} is a compare config; use `ficl compare`, or `ficl train --method NAME` to train one of its methods",
            path.display()
        );
    }
    apply_sets(&mut tree, sets)?;
    experiment_from_tree(tree).with_context(|| format!("in config {}", path.display()))
}

/// Loads a run directory's resolved `config.toml` (for resume, re-costing, evaluation): as
/// [`load_experiment`], but also what older versions wrote — a `run.fixed_cost` table (now
/// `run.cost_regime = { … }`) and both schedules' knobs (the unused one is dropped).
pub fn load_resolved(path: &Path, sets: &[String]) -> Result<ExperimentConfig> {
    let mut tree = load_tree(path)?;
    ficl_run_dir::migrate::migrate_legacy(&mut tree)
        .with_context(|| format!("in config {}", path.display()))?;
    apply_sets(&mut tree, sets)?;
    let mut cfg: ExperimentConfig =
        parse_tree(tree).with_context(|| format!("in config {}", path.display()))?;
    cfg.run.drop_dead_knob();
    cfg.validate()
        .with_context(|| format!("in config {}", path.display()))?;
    cfg.run.resolve();
    Ok(cfg)
}

/// Types and validates a tree a user wrote; the schedule's own knob gets its effective value.
pub fn experiment_from_tree(tree: toml::Table) -> Result<ExperimentConfig> {
    if tree
        .get("run")
        .and_then(|r| r.as_table())
        .is_some_and(|r| r.contains_key("fixed_cost"))
    {
        bail!(
            "run.fixed_cost: replaced by run.cost_regime = {{ sample_s_per_step = {{ … }}, update_s_per_step = … }} (one fixed-cost mechanism)"
        );
    }
    let mut cfg: ExperimentConfig = parse_tree(tree)?;
    cfg.validate()?;
    cfg.run.resolve();
    Ok(cfg)
}

/// A compare document with each method's resolved config.
#[derive(Clone, Debug)]
pub struct CompareSetup {
    pub config: CompareConfig,
    /// Per method, in the order listed: its file and resolved config (overrides and `--set`s
    /// applied, seed not yet set).
    pub methods: Vec<(PathBuf, ExperimentConfig)>,
}

/// Loads a compare document and every method config it lists.
pub fn load_compare(path: &Path, sets: &[String]) -> Result<CompareSetup> {
    let tree = load_tree(path)?;
    if !tree.contains_key("compare") {
        bail!(
            "{} has no [compare] table; it is a single-run config (use `ficl train`)",
            path.display()
        );
    }
    let config: CompareConfig =
        parse_tree(tree).with_context(|| format!("in compare config {}", path.display()))?;
    config
        .compare
        .validate()
        .and_then(|()| config.report.validate())
        .with_context(|| format!("in compare config {}", path.display()))?;
    let variants = if config.sweep.is_empty() {
        vec![Variant {
            label: String::new(),
            sets: Vec::new(),
        }]
    } else {
        config
            .sweep
            .variants(&config.compare.seeds)
            .with_context(|| format!("in compare config {}", path.display()))?
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut methods: Vec<(PathBuf, ExperimentConfig)> = Vec::new();
    for m in &config.compare.methods {
        let mpath = dir.join(m);
        let base_tree = load_tree(&mpath)
            .with_context(|| format!("method {m} of compare config {}", path.display()))?;
        for variant in &variants {
            let mut tree = base_tree.clone();
            merge_tables(&mut tree, config.overrides.clone());
            apply_sets(&mut tree, &variant.sets)?;
            apply_sets(&mut tree, sets)?;
            let mut cfg = experiment_from_tree(tree).with_context(|| {
                format!(
                    "in config {} (with the overrides of {}{})",
                    mpath.display(),
                    path.display(),
                    if variant.label.is_empty() {
                        String::new()
                    } else {
                        format!(", sweep variant {}", variant.label)
                    }
                )
            })?;
            cfg.run.method = variant.method_label(&cfg.run.method);
            if methods.iter().any(|(_, c)| c.run.method == cfg.run.method) {
                bail!(
                    "compare.methods: two configs share run.method = {:?}; labels must differ",
                    cfg.run.method
                );
            }
            methods.push((mpath.clone(), cfg));
        }
    }
    Ok(CompareSetup { config, methods })
}

impl CompareSetup {
    /// The resolved config of the method labelled `name`.
    pub fn method(&self, name: &str) -> Result<&ExperimentConfig> {
        self.methods
            .iter()
            .map(|(_, c)| c)
            .find(|c| c.run.method == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self
                    .methods
                    .iter()
                    .map(|(_, c)| c.run.method.as_str())
                    .collect();
                anyhow!(
                    "unknown method {name:?}; this compare config has {}",
                    known.join(", ")
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Budget, FixedCost};

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn literals_fall_back_to_strings() {
        assert_eq!(parse_literal("1e-4"), toml::Value::Float(1e-4));
        assert_eq!(parse_literal("3"), toml::Value::Integer(3));
        assert_eq!(parse_literal("true"), toml::Value::Boolean(true));
        assert_eq!(parse_literal("ficl"), toml::Value::String("ficl".into()));
        assert_eq!(parse_literal("\"a b\""), toml::Value::String("a b".into()));
        let arr = parse_literal("[1, 2]");
        assert_eq!(arr.as_array().unwrap().len(), 2);
    }

    #[test]
    fn set_creates_tables_and_rejects_non_tables() {
        let mut t = toml::Table::new();
        apply_set(&mut t, "run.budget.iterations=7").unwrap();
        assert_eq!(t["run"]["budget"]["iterations"].as_integer(), Some(7));
        apply_set(&mut t, "run.x=1").unwrap();
        let err = apply_set(&mut t, "run.x.y=2").unwrap_err().to_string();
        assert!(err.contains("run.x is not a table"), "{err}");
        assert!(apply_set(&mut t, "novalue").is_err());
    }

    #[test]
    fn base_chain_merges_table_wise() {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            "a.toml",
            "[ppo]\nlr = 1\nepochs = 4\n[run]\nmethod = \"a\"\n",
        );
        write(dir.path(), "b.toml", "base = \"a.toml\"\n[ppo]\nlr = 2\n");
        let c = write(
            dir.path(),
            "c.toml",
            "base = [\"b.toml\"]\n[run]\nseed = 3\n",
        );
        let t = load_tree(&c).unwrap();
        assert_eq!(t["ppo"]["lr"].as_integer(), Some(2));
        assert_eq!(t["ppo"]["epochs"].as_integer(), Some(4));
        assert_eq!(t["run"]["method"].as_str(), Some("a"));
        assert_eq!(t["run"]["seed"].as_integer(), Some(3));
        assert!(!t.contains_key("base"));
    }

    #[test]
    fn base_cycle_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "a.toml", "base = \"b.toml\"\n");
        let b = write(dir.path(), "b.toml", "base = \"a.toml\"\n");
        let err = format!("{:#}", load_tree(&b).unwrap_err());
        assert!(err.contains("base cycle"), "{err}");
    }

    #[test]
    fn unknown_field_error_names_the_path_and_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "x.toml",
            "[run]\nmethod = \"ficl\"\nbudget = { iterations = 2, iteratons = 3 }\n",
        );
        let err = format!("{:#}", load_experiment(&p, &[]).unwrap_err());
        assert!(err.contains("run.budget"), "{err}");
        assert!(err.contains("unknown field `iteratons`"), "{err}");
        assert!(err.contains("x.toml"), "{err}");
    }

    #[test]
    fn compare_overrides_apply_to_every_method_before_set() {
        let dir = tempfile::tempdir().unwrap();
        let cur = "[curriculum]\ndifficulties = [\"far\"]\nfidelities = [\"HF\"]\n";
        write(
            dir.path(),
            "a.toml",
            &format!("[run]\nmethod = \"a\"\nseed = 7\n{cur}"),
        );
        write(
            dir.path(),
            "b.toml",
            &format!("[run]\nmethod = \"b\"\n{cur}"),
        );
        let c = write(
            dir.path(),
            "c.toml",
            "[compare]\nname = \"x\"\nmethods = [\"a.toml\", \"b.toml\"]\n[override.run]\nbudget = { iterations = 3 }\nnum_envs = 2\n",
        );
        let setup = load_compare(&c, &["run.num_envs=4".into()]).unwrap();
        assert_eq!(setup.config.compare.seeds, vec![1, 2, 3]);
        let a = setup.method("a").unwrap();
        assert_eq!(
            (a.run.seed, a.run.num_envs, a.run.budget.iterations),
            (7, 4, Some(3))
        );
        assert_eq!(setup.method("b").unwrap().run.num_envs, 4);
        assert!(setup
            .method("z")
            .unwrap_err()
            .to_string()
            .contains("has a, b"));
        // Two methods with one label are refused.
        let d = write(dir.path(), "d.toml", "[compare]\nname = \"x\"\nmethods = [\"a.toml\", \"a.toml\"]\n[override.run]\nbudget = { iterations = 3 }\n");
        assert!(format!("{:#}", load_compare(&d, &[]).unwrap_err()).contains("labels must differ"));
        // A run config is not a compare config, and the other way round.
        assert!(format!(
            "{:#}",
            load_compare(&dir.path().join("a.toml"), &[]).unwrap_err()
        )
        .contains("no [compare] table"));
        assert!(
            format!("{:#}", load_experiment(&c, &[]).unwrap_err()).contains("is a compare config")
        );
    }

    /// The preset's `[drone]` and `[render]` as typed configs.
    fn preset_env(name: &str) -> (ficl_drone::DroneConfig, ficl_drone::RenderConfig) {
        let mut tree = scenario_base(&format!("scenario:{name}")).unwrap().unwrap();
        let drone = tree.remove("drone").unwrap().try_into().unwrap();
        let render = tree
            .remove("render")
            .map_or(Default::default(), |v| v.try_into().unwrap());
        (drone, render)
    }

    #[test]
    fn scenario_presets_are_the_environments_of_the_studies_they_name() {
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let thesis = load_experiment(&configs.join("hf-noncl.toml"), &[]).unwrap();
        assert_eq!((thesis.drone, thesis.render), preset_env("thesis"));
        let seeing = preset_env("seeing");
        let campaign = load_compare(&configs.join("campaign-seeing.toml"), &[]).unwrap();
        for (file, arm) in campaign.methods {
            assert_eq!(
                (arm.drone, arm.render),
                seeing.clone(),
                "{}",
                file.display()
            );
        }
    }

    #[test]
    fn a_config_starts_from_a_scenario_preset_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let hf = configs.join("hf-noncl.toml").canonicalize().unwrap();
        let text = format!(
            "base = [{:?}, \"scenario:seeing\"]\n[render]\nfov_deg = 90.0\n",
            hf
        );
        let c = load_experiment(&write(dir.path(), "s.toml", &text), &[]).unwrap();
        let (drone, render) = preset_env("seeing");
        assert_eq!(c.drone, drone);
        assert_eq!(
            (c.render.fov_deg, c.render.mount_pitch_deg),
            (90.0, render.mount_pitch_deg)
        );
        assert_eq!(c.run.method, "hf-noncl");
        let bad = write(dir.path(), "b.toml", "base = \"scenario:forest\"\n");
        let e = format!("{:#}", load_experiment(&bad, &[]).unwrap_err());
        assert!(
            e.contains("scenario must be one of thesis, seeing (got \"forest\")"),
            "{e}"
        );
    }

    #[test]
    fn a_training_run_refuses_camera_planes_naming_the_field() {
        let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let sets = ["drone.observations=[\"rgb\", \"depth\"]".to_string()];
        let e = format!(
            "{:#}",
            load_experiment(&configs.join("hf-noncl.toml"), &sets).unwrap_err()
        );
        assert!(
            e.contains("drone.observations must be [\"rgb\"] in a training run"),
            "{e}"
        );
    }

    #[test]
    fn every_shipped_config_loads_and_validates() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        for name in [
            "ficl.toml",
            "ficl-improved.toml",
            "hf-tscl.toml",
            "hf-noncl.toml",
            "paper/ficl.toml",
            "paper/hf-tscl.toml",
            "paper/hf-noncl.toml",
        ] {
            let cfg =
                load_experiment(&root.join(name), &[]).unwrap_or_else(|e| panic!("{name}: {e:#}"));
            let expected = match name {
                "ficl-improved.toml" => crate::config::Schedule::Episode,
                _ => crate::config::Schedule::Iteration,
            };
            assert_eq!(cfg.run.schedule, expected, "{name}");
        }
        let base = load_experiment(&root.join("ficl.toml"), &[]).unwrap();
        assert!(base.run.budget.env_steps.is_some(), "a clock-free budget");
        let paper = load_experiment(&root.join("paper/ficl.toml"), &[]).unwrap();
        assert_eq!(
            (paper.drone.image.height, paper.run.method.as_str()),
            (256, "ficl")
        );
        assert_eq!(paper.curriculum.fidelities.len(), 3);
        for name in ["compare.toml", "smoke.toml", "paper/compare.toml"] {
            let setup =
                load_compare(&root.join(name), &[]).unwrap_or_else(|e| panic!("{name}: {e:#}"));
            let labels: Vec<&str> = setup
                .methods
                .iter()
                .map(|(_, c)| c.run.method.as_str())
                .collect();
            assert_eq!(labels, ["ficl", "hf-tscl", "hf-noncl"], "{name}");
        }
        // The campaign: every arm its own label, cost-blind arms re-costable, the rest per regime.
        let campaign = load_compare(&root.join("campaign.toml"), &[]).unwrap();
        assert_eq!(campaign.methods.len(), 7);
        for (path, c) in &campaign.methods {
            let blind = crate::campaign::recost::cost_blind(c);
            assert_eq!(blind, c.run.method.starts_with("hf-"), "{}", path.display());
            let regime = c.run.regime_name();
            assert!(
                c.run.method.ends_with(regime),
                "{} under {regime}",
                c.run.method
            );
            assert_eq!(c.run.budget, Budget::env_steps(300_000));
        }
        // The three methods differ only in [run].method, [curriculum] and [teacher].
        let f = load_experiment(&root.join("ficl.toml"), &[]).unwrap();
        let h = load_experiment(&root.join("hf-noncl.toml"), &[]).unwrap();
        assert_eq!(
            toml::to_string(&f.drone).unwrap(),
            toml::to_string(&h.drone).unwrap()
        );
        assert_eq!(
            toml::to_string(&f.render).unwrap(),
            toml::to_string(&h.render).unwrap()
        );
        assert_eq!(
            toml::to_string(&f.network).unwrap(),
            toml::to_string(&h.network).unwrap()
        );
        assert_eq!(
            toml::to_string(&f.ppo).unwrap(),
            toml::to_string(&h.ppo).unwrap()
        );
        assert_eq!(f.run.budget, h.run.budget);
    }

    #[test]
    fn missing_file_is_a_clear_error() {
        let err = format!(
            "{:#}",
            load_experiment(Path::new("/nonexistent/f.toml"), &[]).unwrap_err()
        );
        assert!(
            err.contains("config file /nonexistent/f.toml not found"),
            "{err}"
        );
    }

    #[test]
    fn set_overrides_after_base() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "x.toml", "[run]\nmethod = \"ficl\"\nbudget = { iterations = 2 }\n[curriculum]\ndifficulties = [\"far\"]\nfidelities = [\"HF\"]\n");
        let cfg =
            load_experiment(&p, &["run.budget.iterations=9".into(), "run.seed=4".into()]).unwrap();
        assert_eq!(cfg.run.budget.iterations, Some(9));
        assert_eq!(cfg.run.seed, 4);
        let err = format!(
            "{:#}",
            load_experiment(&p, &["run.budget.iterations=-1".into()]).unwrap_err()
        );
        assert!(
            err.contains("run.budget.iterations must be >= 1 (got -1)"),
            "{err}"
        );
    }

    fn budget_of(tree_text: &str, sets: &[&str]) -> Budget {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            "base.toml",
            "[run]\nmethod = \"a\"\nbudget = { env_steps = 300000 }\n[curriculum]\ndifficulties = [\"far\"]\nfidelities = [\"HF\"]\n",
        );
        let p = write(dir.path(), "x.toml", tree_text);
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        load_experiment(&p, &sets).unwrap().run.budget
    }

    #[test]
    fn a_budget_written_anywhere_is_the_whole_budget() {
        let secs = |t| Budget {
            train_seconds: Some(t),
            ..Budget::default()
        };
        // A file's budget replaces its base's: no env_steps limit survives from base.toml.
        let derived = "base = \"base.toml\"\n[run]\nbudget = { train_seconds = 60 }\n";
        assert_eq!(budget_of(derived, &[]), secs(60.0));
        // Also written as a table.
        let as_table = "base = \"base.toml\"\n[run.budget]\ntrain_seconds = 60\n";
        assert_eq!(budget_of(as_table, &[]), secs(60.0));
        // A file that does not write one inherits it.
        let silent = "base = \"base.toml\"\n[run]\nseed = 2\n";
        assert_eq!(budget_of(silent, &[]), Budget::env_steps(300_000));
        // The first --set run.budget… replaces the files' budget, later ones add limits.
        assert_eq!(
            budget_of(silent, &["run.budget.train_seconds=60"]),
            secs(60.0)
        );
        assert_eq!(
            budget_of(
                silent,
                &[
                    "run.budget.iterations=5",
                    "run.seed=3",
                    "run.budget.env_steps=100"
                ]
            ),
            Budget {
                iterations: Some(5),
                env_steps: Some(100),
                train_seconds: None,
                eval_success: None,
                eval_success_window: None,
            }
        );
        assert_eq!(
            budget_of(silent, &["run.budget={ iterations = 7 }"]),
            Budget {
                iterations: Some(7),
                ..Budget::default()
            }
        );
    }

    #[test]
    fn a_compare_override_budget_replaces_each_methods_budget() {
        let dir = tempfile::tempdir().unwrap();
        write(
            dir.path(),
            "a.toml",
            "[run]\nmethod = \"a\"\nbudget = { env_steps = 300000 }\n[curriculum]\ndifficulties = [\"far\"]\nfidelities = [\"HF\"]\n",
        );
        let c = write(
            dir.path(),
            "c.toml",
            "[compare]\nname = \"x\"\nmethods = [\"a.toml\"]\n[override.run]\nbudget = { train_seconds = 300 }\n",
        );
        let setup = load_compare(&c, &[]).unwrap();
        let a = setup.method("a").unwrap();
        assert_eq!(a.run.budget.env_steps, None, "no hidden step cap");
        assert_eq!(a.run.budget.train_seconds, Some(300.0));
        let setup = load_compare(&c, &["run.budget.iterations=2".into()]).unwrap();
        assert_eq!(
            setup.method("a").unwrap().run.budget,
            Budget {
                iterations: Some(2),
                ..Budget::default()
            }
        );
    }

    #[test]
    fn a_knob_the_schedule_does_not_use_is_an_error_naming_field_and_schedule() {
        let dir = tempfile::tempdir().unwrap();
        let cur = "[curriculum]\ndifficulties = [\"far\"]\nfidelities = [\"HF\"]\n";
        write(
            dir.path(),
            "iter.toml",
            &format!("[run]\nmethod = \"a\"\nbudget = {{ iterations = 2 }}\nmin_steps_per_iteration = 64\n{cur}"),
        );
        let err = |name: &str, text: &str, sets: &[&str]| {
            let p = write(dir.path(), name, text);
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            load_experiment(&p, &sets).map_err(|e| format!("{e:#}"))
        };
        // Written in the same file as the schedule: refused.
        let e = err(
            "e1.toml",
            &format!("[run]\nmethod = \"a\"\nbudget = {{ iterations = 2 }}\nschedule = \"episode\"\nmin_steps_per_iteration = 64\n{cur}"),
            &[],
        )
        .unwrap_err();
        assert!(
            e.contains("run.min_steps_per_iteration does nothing under run.schedule = \"episode\"")
                && e.contains("e1.toml"),
            "{e}"
        );
        let e = err(
            "e2.toml",
            "base = \"iter.toml\"\n[run]\nrollout_steps = 16\n",
            &[],
        )
        .unwrap_err();
        assert!(
            e.contains("run.rollout_steps does nothing under run.schedule = \"iteration\""),
            "{e}"
        );
        // A file that chooses the episode schedule over an iteration base drops the base's knob.
        let c = err(
            "e3.toml",
            "base = \"iter.toml\"\n[run]\nschedule = \"episode\"\n",
            &[],
        )
        .unwrap();
        assert_eq!(
            (c.run.min_steps_per_iteration, c.run.rollout_steps),
            (None, Some(128)),
            "the episode schedule's default is written"
        );
        // So does --set run.schedule; a dead knob set after it is refused.
        let c = err(
            "e4.toml",
            "base = \"iter.toml\"\n",
            &["run.schedule=episode"],
        )
        .unwrap();
        assert_eq!(c.run.min_steps_per_iteration, None);
        let e = err(
            "e5.toml",
            "base = \"iter.toml\"\n",
            &["run.schedule=episode", "run.min_steps_per_iteration=8"],
        )
        .unwrap_err();
        assert!(e.contains("does nothing under"), "{e}");
        // The iteration schedule's knob is written at its value.
        let c = err("e6.toml", "base = \"iter.toml\"\n", &[]).unwrap();
        assert_eq!(
            (c.run.min_steps_per_iteration, c.run.rollout_steps),
            (Some(64), None)
        );
    }

    #[test]
    fn resolved_configs_of_older_runs_still_load() {
        let dir = tempfile::tempdir().unwrap();
        let old = "[run]\nmethod = \"a\"\nschedule = \"episode\"\nmin_steps_per_iteration = 1024\nrollout_steps = 16\ncost_regime = \"measured\"\n\n[run.budget]\niterations = 2\n\n[run.fixed_cost]\nupdate_s_per_step = 0.0001\n\n[run.fixed_cost.sample_s_per_step]\nHF = 0.005\n\n[curriculum]\ndifficulties = [\"far\"]\nfidelities = [\"HF\"]\n";
        let p = write(dir.path(), "config.toml", old);
        let c = load_resolved(&p, &[]).unwrap();
        assert_eq!(
            (c.run.min_steps_per_iteration, c.run.rollout_steps),
            (None, Some(16))
        );
        assert_eq!(c.run.regime_name(), "fixed");
        assert_eq!(c.run.cost_table().unwrap().sample_s_per_step["HF"], 0.005);
        // A user config may not use the old field: the error says what replaces it.
        let e = format!("{:#}", load_experiment(&p, &[]).unwrap_err());
        assert!(
            e.contains("run.fixed_cost: replaced by run.cost_regime = {"),
            "{e}"
        );
        // Both regimes at once cannot be migrated.
        let both = old.replace("cost_regime = \"measured\"", "cost_regime = \"thesis\"");
        let p = write(dir.path(), "both.toml", &both);
        let e = format!("{:#}", load_resolved(&p, &[]).unwrap_err());
        assert!(e.contains("are both set"), "{e}");
    }

    #[test]
    fn the_cost_regime_is_the_one_fixed_cost_mechanism() {
        let dir = tempfile::tempdir().unwrap();
        let cur = "[curriculum]\ndifficulties = [\"far\"]\nfidelities = [\"HF\"]\n";
        let load = |name: &str, run: &str, extra: &str| {
            let p = write(
                dir.path(),
                name,
                &format!(
                    "[run]\nmethod = \"a\"\nbudget = {{ iterations = 1 }}\n{run}\n{cur}{extra}"
                ),
            );
            load_experiment(&p, &[]).map_err(|e| format!("{e:#}"))
        };
        let c = load(
            "t.toml",
            "cost_regime = { sample_s_per_step = { HF = 0.01 }, update_s_per_step = 0.001 }",
            "",
        )
        .unwrap();
        assert_eq!(c.run.regime_name(), "fixed");
        assert_eq!(c.run.cost_table().unwrap().update_s_per_step, 0.001);
        assert_eq!(
            load("th.toml", "cost_regime = \"thesis\"", "")
                .unwrap()
                .run
                .cost_table(),
            Some(FixedCost::thesis())
        );
        let e = load("bad.toml", "cost_regime = \"thesys\"", "").unwrap_err();
        assert!(
            e.contains("run.cost_regime") && e.contains("\"measured\", \"thesis\", or a table"),
            "{e}"
        );
        let e = load(
            "typo.toml",
            "cost_regime = { sample_s_per_stp = { HF = 0.01 } }",
            "",
        )
        .unwrap_err();
        assert!(
            e.contains("run.cost_regime") && e.contains("sample_s_per_stp"),
            "{e}"
        );
        let e = load(
            "missing.toml",
            "cost_regime = { sample_s_per_step = { LF1 = 0.01 } }",
            "",
        )
        .unwrap_err();
        assert!(e.contains("no entry for fidelity \"HF\""), "{e}");
        let e = load("teacher.toml", "", "[teacher]\ncost = { fixed = [1.0] }\n").unwrap_err();
        assert!(
            e.contains("teacher.cost.fixed") && e.contains("run.cost_regime"),
            "{e}"
        );
        // The resolved text round-trips.
        let c = load(
            "rt.toml",
            "cost_regime = { sample_s_per_step = { HF = 0.01 } }",
            "",
        )
        .unwrap();
        let text = c.resolved_toml().unwrap();
        let p = write(dir.path(), "config.toml", &text);
        assert_eq!(
            load_resolved(&p, &[]).unwrap().run.cost_regime,
            c.run.cost_regime
        );
    }

    #[test]
    fn shipped_budgets_are_what_their_files_say() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let paper = load_experiment(&root.join("paper/ficl.toml"), &[]).unwrap();
        assert_eq!(
            paper.run.budget,
            Budget {
                train_seconds: Some(36000.0),
                ..Budget::default()
            }
        );
        let compare = load_compare(&root.join("compare.toml"), &[]).unwrap();
        for (path, c) in &compare.methods {
            assert_eq!(
                c.run.budget,
                Budget {
                    train_seconds: Some(300.0),
                    ..Budget::default()
                },
                "{}",
                path.display()
            );
        }
    }
}

//! Reading config files: `base` inheritance, `--set` overrides, and typed errors naming the field.
//!
//! The pipeline works on the TOML value tree, and only the final tree is deserialised:
//!
//! 1. **Inheritance.** A document may start with `base = "base.toml"` (or a list of files,
//!    merged left to right), paths relative to the document. The bases are loaded recursively,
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
//! What it deliberately does not do: environment-variable expansion or includes of sub-tables.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde::de::DeserializeOwned;

use crate::config::{CompareConfig, ExperimentConfig};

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
        let base_path = dir.join(&base);
        let tree = load_tree_inner(&base_path, stack)
            .with_context(|| format!("base of config {}", path.display()))?;
        merge_tables(&mut merged, tree);
    }
    stack.pop();
    merge_tables(&mut merged, doc);
    Ok(merged)
}

/// Merges `over` into `dst`: tables recursively, everything else replaced.
pub fn merge_tables(dst: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (dst.get_mut(&key), value) {
            (Some(toml::Value::Table(d)), toml::Value::Table(o)) => merge_tables(d, o),
            (_, v) => {
                dst.insert(key, v);
            }
        }
    }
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

/// Loads one run's config: file (with bases), then `--set`s, then typed and validated.
pub fn load_experiment(path: &Path, sets: &[String]) -> Result<ExperimentConfig> {
    let mut tree = load_tree(path)?;
    if tree.contains_key("compare") {
        bail!(
            "{} is a compare config; use `ficl compare`, or `ficl train --method NAME` to train one of its methods",
            path.display()
        );
    }
    for s in sets {
        apply_set(&mut tree, s)?;
    }
    experiment_from_tree(tree).with_context(|| format!("in config {}", path.display()))
}

/// Types and validates a resolved tree.
pub fn experiment_from_tree(tree: toml::Table) -> Result<ExperimentConfig> {
    let cfg: ExperimentConfig = parse_tree(tree)?;
    cfg.validate()?;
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
        .with_context(|| format!("in compare config {}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut methods: Vec<(PathBuf, ExperimentConfig)> = Vec::new();
    for m in &config.compare.methods {
        let mpath = dir.join(m);
        let mut tree = load_tree(&mpath)
            .with_context(|| format!("method {m} of compare config {}", path.display()))?;
        merge_tables(&mut tree, config.overrides.clone());
        for s in sets {
            apply_set(&mut tree, s)?;
        }
        let cfg = experiment_from_tree(tree).with_context(|| {
            format!(
                "in config {} (with the overrides of {})",
                mpath.display(),
                path.display()
            )
        })?;
        if methods.iter().any(|(_, c)| c.run.method == cfg.run.method) {
            bail!(
                "compare.methods: two configs share run.method = {:?}; labels must differ",
                cfg.run.method
            );
        }
        methods.push((mpath, cfg));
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
            let blind = crate::recost::cost_blind(c);
            assert_eq!(blind, c.run.method.starts_with("hf-"), "{}", path.display());
            let regime = c.run.regime_name();
            assert!(
                c.run.method.ends_with(regime),
                "{} under {regime}",
                c.run.method
            );
            assert_eq!(c.run.budget.env_steps, Some(300_000));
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
}

//! `ficl config show`: a run's resolved config with, for every value, the layer it came from —
//! a struct default, one of the files of the `base` chain, a compare config's `[override]`, a
//! sweep variant, or a `--set`.
//!
//! The layers are applied with `load`'s own functions, one at a time, in the order the loader
//! applies them (each file of the chain after its bases, depth first; the overrides; the
//! variant's assignments; the command line's), and a value's source is the last layer after
//! which it changed. Values no layer wrote are the typed config's defaults (`default`), among
//! them the schedule knob that `RunConfig::resolve` fills in. The tree the layers build is
//! checked against the loader's own, so the attribution cannot drift from what a run uses.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};

use crate::config::load::{apply_sets, experiment_from_tree, load_tree, merge_tables};
use crate::config::ExperimentConfig;

/// One resolved value and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Sourced {
    /// Dotted path, e.g. `ppo.learning_rate` (arrays, tables of arrays included, are one value).
    pub key: String,
    /// The value as a TOML literal.
    pub value: String,
    /// `default`, a file path, `override in <file>`, `sweep variant <label>` or `--set`.
    pub source: String,
}

/// A layer of the pipeline: what it is called and how it changes the tree.
enum Layer {
    File(PathBuf, toml::Table),
    Override(PathBuf, toml::Table),
    Sets(String, Vec<String>),
}

impl Layer {
    fn name(&self) -> String {
        match self {
            Layer::File(p, _) => tidy(p),
            Layer::Override(p, _) => format!("override in {}", tidy(p)),
            Layer::Sets(name, _) => name.clone(),
        }
    }

    fn apply(&self, tree: &mut toml::Table) -> Result<()> {
        match self {
            Layer::File(_, t) | Layer::Override(_, t) => merge_tables(tree, t.clone()),
            Layer::Sets(_, sets) => apply_sets(tree, sets)?,
        }
        Ok(())
    }
}

/// `path` with its `dir/..` pairs folded (`configs/seeing/../base.toml` → `configs/base.toml`).
fn tidy(path: &Path) -> String {
    let mut parts: Vec<std::path::Component> = Vec::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir
                if matches!(parts.last(), Some(std::path::Component::Normal(_))) =>
            {
                parts.pop();
            }
            std::path::Component::CurDir => {}
            other => parts.push(other),
        }
    }
    parts.iter().collect::<PathBuf>().display().to_string()
}

/// The files of `path`'s `base` chain in the order the loader merges them (each file after its
/// bases, depth first), each without its `base` key.
fn chain(path: &Path, out: &mut Vec<Layer>, depth: usize) -> Result<()> {
    if depth > 32 {
        bail!("config {} inherits too deep (base cycle?)", path.display());
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("while reading config {}", path.display()))?;
    let mut doc: toml::Table = toml::from_str(&text)
        .with_context(|| format!("while parsing config {}", path.display()))?;
    let bases: Vec<String> = match doc.remove("base") {
        None => Vec::new(),
        Some(toml::Value::String(s)) => vec![s],
        Some(toml::Value::Array(a)) => a
            .into_iter()
            .filter_map(|v| v.as_str().map(str::to_string))
            .collect(),
        Some(other) => bail!("base must be a file name or a list (got {other})"),
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    for base in bases {
        if let Some(preset) = crate::config::load::scenario_base(&base) {
            out.push(Layer::File(PathBuf::from(&base), preset?));
            continue;
        }
        chain(&dir.join(base), out, depth + 1)?;
    }
    out.push(Layer::File(path.to_path_buf(), doc));
    Ok(())
}

/// Every value of the config `path` resolves to (with `sets` from the command line), sorted by
/// key, with its source. A compare config needs `method`, the label of one of its methods
/// (a sweep variant's label included).
pub fn show(path: &Path, method: Option<&str>, sets: &[String]) -> Result<Vec<Sourced>> {
    let top = load_tree(path)?;
    let mut layers = Vec::new();
    if top.contains_key("compare") {
        let setup = crate::config::load::load_compare(path, sets)?;
        let label = method.ok_or_else(|| {
            let known: Vec<&str> = setup
                .methods
                .iter()
                .map(|(_, c)| c.run.method.as_str())
                .collect();
            anyhow!(
                "{} is a compare config: name one of its methods with --method ({})",
                path.display(),
                known.join(", ")
            )
        })?;
        setup.method(label)?;
        let (file, variant) = method_source(&setup, path, label)?;
        chain(&file, &mut layers, 0)?;
        layers.push(Layer::Override(
            path.to_path_buf(),
            setup.config.overrides.clone(),
        ));
        if let Some(v) = variant {
            layers.push(Layer::Sets(format!("sweep variant {}", v.label), v.sets));
        }
    } else {
        if method.is_some() {
            bail!(
                "--method is for compare configs; {} is a run config",
                path.display()
            );
        }
        chain(path, &mut layers, 0)?;
    }
    layers.push(Layer::Sets("--set".into(), sets.to_vec()));

    let mut trees = vec![toml::Table::new()];
    for layer in &layers {
        let mut next = trees.last().cloned().unwrap_or_default();
        layer.apply(&mut next)?;
        trees.push(next);
    }
    let built = trees.last().cloned().unwrap_or_default();
    let config: ExperimentConfig = experiment_from_tree(built.clone())?;
    if method.is_none() {
        let mut want = load_tree(path)?;
        apply_sets(&mut want, sets)?;
        if want != built {
            bail!(
                "internal: the layers of {} do not add up to the loader's tree",
                path.display()
            );
        }
    }
    let mut resolved = config.clone();
    resolved.run.resolve();
    let final_tree = toml::Table::try_from(&resolved)?;
    let mut out = Vec::new();
    flatten("", &final_tree, &mut |key, value| {
        let source = (0..layers.len())
            .rev()
            .find(|&k| lookup(&trees[k + 1], key) != lookup(&trees[k], key))
            .filter(|&k| lookup(&trees[k + 1], key).is_some())
            .map_or("default".to_string(), |k| layers[k].name());
        out.push(Sourced {
            key: key.to_string(),
            value: value.to_string(),
            source,
        });
    });
    out.sort_by(|a, b| a.key.cmp(&b.key));
    Ok(out)
}

/// The method file and sweep variant (if any) behind the compare method labelled `label`.
fn method_source(
    setup: &crate::config::load::CompareSetup,
    path: &Path,
    label: &str,
) -> Result<(PathBuf, Option<crate::config::sweep::Variant>)> {
    let variants = if setup.config.sweep.is_empty() {
        Vec::new()
    } else {
        setup.config.sweep.variants(&setup.config.compare.seeds)?
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    for m in &setup.config.compare.methods {
        let file = dir.join(m);
        let base: ExperimentConfig = crate::config::load::load_experiment(&file, &[])
            .with_context(|| format!("method {m} of {}", path.display()))?;
        if variants.is_empty() && base.run.method == label {
            return Ok((file, None));
        }
        for v in &variants {
            if v.method_label(&base.run.method) == label {
                return Ok((file, Some(v.clone())));
            }
        }
    }
    bail!("no method of {} is labelled {label:?}", path.display())
}

/// Calls `f(key, value)` for every leaf of `table` (arrays are leaves).
fn flatten(prefix: &str, table: &toml::Table, f: &mut dyn FnMut(&str, &toml::Value)) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, f),
            other => f(&key, other),
        }
    }
}

/// The value at dotted `key` in `tree`, if any.
fn lookup<'a>(tree: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut value = tree.get(parts.next()?)?;
    for p in parts {
        value = value.as_table()?.get(p)?;
    }
    Some(value)
}

/// `key = value  # source` lines, the values aligned.
pub fn render(values: &[Sourced]) -> String {
    let width = values
        .iter()
        .map(|v| v.key.len() + v.value.len() + 3)
        .max()
        .unwrap_or(0)
        .min(72);
    let mut out = String::new();
    for v in values {
        let line = format!("{} = {}", v.key, v.value);
        out.push_str(&format!("{line:<width$}  # {}\n", v.source));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn configs() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs")
    }

    fn source_of<'a>(values: &'a [Sourced], key: &str) -> &'a Sourced {
        values
            .iter()
            .find(|v| v.key == key)
            .unwrap_or_else(|| panic!("no {key}"))
    }

    #[test]
    fn a_shipped_run_config_names_each_values_file_default_and_set() {
        let path = configs().join("seeing/hf-noncl.toml");
        let v = show(&path, None, &["ppo.learning_rate=1e-4".into()]).unwrap();
        let src = |k: &str| source_of(&v, k).source.clone();
        assert!(
            src("run.method").ends_with("configs/hf-noncl.toml"),
            "{}",
            src("run.method")
        );
        assert!(src("drone.decision_interval").ends_with("configs/base.toml"));
        assert!(src("render.fov_deg").ends_with("configs/scenario/seeing.toml"));
        assert!(src("drone.episode.offset_range").ends_with("scenario/seeing.toml"));
        assert_eq!(src("ppo.learning_rate"), "--set");
        assert_eq!(source_of(&v, "ppo.learning_rate").value, "0.0001");
        assert_eq!(src("ppo.clip_coef"), "default");
        // Every value of the resolved config is listed once.
        let resolved =
            crate::config::load::load_experiment(&path, &["ppo.learning_rate=1e-4".into()])
                .unwrap();
        let mut n = 0;
        flatten(
            "",
            &toml::Table::try_from(&resolved).unwrap(),
            &mut |_, _| n += 1,
        );
        assert_eq!(v.len(), n);
    }

    #[test]
    fn a_compare_configs_method_names_its_override_and_variant() {
        let path = configs().join("study/seeing.toml");
        let v = show(&path, Some("hf-noncl+mount_pitch_deg=-30.0"), &[]).unwrap();
        let src = |k: &str| source_of(&v, k).source.clone();
        assert!(
            src("run.budget.env_steps").starts_with("override in "),
            "{}",
            src("run.budget.env_steps")
        );
        assert!(
            src("render.mount_pitch_deg").starts_with("sweep variant "),
            "{}",
            src("render.mount_pitch_deg")
        );
        let err = show(&path, None, &[]).unwrap_err().to_string();
        assert!(
            err.contains("--method") && err.contains("hf-noncl"),
            "{err}"
        );
        let err = show(&path, Some("nope"), &[]).unwrap_err().to_string();
        assert!(err.contains("nope"), "{err}");
    }
}

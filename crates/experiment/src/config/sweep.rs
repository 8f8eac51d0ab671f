//! Sweeps: a compare config's `[sweep]` table turns each method into variants, each a list of
//! `--set`-style assignments, and ranks them when their runs are done.
//!
//! ```toml
//! [sweep]
//! grid = { "drone.decision_interval" = [2, 4], "ppo.gamma" = [0.99, 0.995] }  # cross product
//! variants = [{}, { "ppo.ent_coef" = 0.01 }]   # listed variants, after the grid's; {} = as is
//! max_machine_hours = 3.0                       # stop starting runs past this machine time
//! confirm = { top = 2, seeds = [11, 12, 13, 14, 15] }
//! ```
//!
//! Every variant is applied to every method of `[compare]` after `[override]` and before the
//! command line's `--set`. A variant's label joins its assignments as `key=value` with `+`
//! (the key's last segment, unless two swept keys share it); the run's label is
//! `<method>+<variant>` (the method's own label for `{}`), e.g.
//! `hf-noncl+decision_interval=4+gamma=0.995`: no commas, so `--only` can list labels. The cells are variants × seeds as
//! in any comparison, so `--resume`, `--jobs` and `--launcher slurm` work unchanged.
//!
//! The ranking (`ficl_report::sections::ranking`) orders variants by the final checkpoint's
//! held-out success. The confirmation round (`ficl compare --confirm`) runs the `top` variants of a
//! finished first round on `confirm.seeds` in a comparison folder of its own, `<name>-confirm`.
//! The machine-hour cap counts the comparison's `wall.csv` (`ficl_run_dir::wall`).
//!
//! This file is the config's part: it depends on nothing of the crate, so `config` can hold it.

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// `[sweep]` of a compare config (see the module doc).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepSection {
    /// `"key" = [values]`: one variant per combination (keys in name order, the last varying
    /// fastest).
    pub grid: toml::Table,
    /// Listed variants, after the grid's: each a table of `"key" = value`; `{}` is the method
    /// as configured.
    pub variants: Vec<toml::Table>,
    /// Start no run once this comparison's runs have taken this many hours of the machine: each
    /// run's wall time × the share of the cores it used (`ficl_run_dir::wall::machine_hours`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_machine_hours: Option<f64>,
    /// The confirmation round (`ficl compare --confirm`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub confirm: Option<ConfirmSection>,
}

/// `[sweep.confirm]`: the top variants of the first round on fresh seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfirmSection {
    /// How many of the first round's best variants continue (≥ 1).
    pub top: usize,
    /// Their seeds in the confirmation round (none shared with the first round).
    pub seeds: Vec<u64>,
}

/// One variant: its label and its assignments (`key=value`, as `--set` takes them).
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub label: String,
    pub sets: Vec<String>,
}

impl Variant {
    /// The run label of `method` under this variant.
    pub fn method_label(&self, method: &str) -> String {
        if self.label.is_empty() {
            method.to_string()
        } else {
            format!("{method}+{}", self.label)
        }
    }
}

impl SweepSection {
    /// Whether the config has a sweep at all.
    pub fn is_empty(&self) -> bool {
        self.grid.is_empty() && self.variants.is_empty()
    }

    /// The variants in order: the grid's combinations, then the listed ones. Errors name the
    /// field: a grid entry that is not a non-empty list, two variants with the same label, a
    /// cap that is not positive, a confirmation round of no variant or reusing no fresh seed.
    pub fn variants(&self, first_round_seeds: &[u64]) -> Result<Vec<Variant>> {
        let mut axes: Vec<(&str, &Vec<toml::Value>)> = Vec::new();
        for (key, values) in &self.grid {
            match values {
                toml::Value::Array(v) if !v.is_empty() => axes.push((key, v)),
                _ => {
                    bail!("sweep.grid.\"{key}\" must be a non-empty list of values (got {values})")
                }
            }
        }
        let keys: Vec<&str> = self
            .grid
            .keys()
            .map(String::as_str)
            .chain(
                self.variants
                    .iter()
                    .flat_map(|v| v.keys().map(String::as_str)),
            )
            .collect();
        let short = |key: &str| -> String {
            let last = key.rsplit('.').next().unwrap_or(key);
            let shared = keys
                .iter()
                .any(|k| *k != key && k.rsplit('.').next() == Some(last));
            if shared { key } else { last }.to_string()
        };
        let variant = |pairs: &[(&str, &toml::Value)]| Variant {
            label: pairs
                .iter()
                .map(|(k, v)| format!("{}={}", short(k), literal(v)))
                .collect::<Vec<_>>()
                .join("+"),
            sets: pairs.iter().map(|(k, v)| format!("{k}={v}")).collect(),
        };
        let mut out = Vec::new();
        if !axes.is_empty() {
            let mut index = vec![0usize; axes.len()];
            'grid: loop {
                let pairs: Vec<(&str, &toml::Value)> = axes
                    .iter()
                    .zip(&index)
                    .map(|((k, v), &i)| (*k, &v[i]))
                    .collect();
                out.push(variant(&pairs));
                for a in (0..axes.len()).rev() {
                    index[a] += 1;
                    if index[a] < axes[a].1.len() {
                        continue 'grid;
                    }
                    index[a] = 0;
                }
                break;
            }
        }
        for listed in &self.variants {
            let pairs: Vec<(&str, &toml::Value)> =
                listed.iter().map(|(k, v)| (k.as_str(), v)).collect();
            out.push(variant(&pairs));
        }
        for (i, v) in out.iter().enumerate() {
            if out[..i].iter().any(|w| w.label == v.label) {
                bail!(
                    "sweep: two variants are both {:?}; every variant must differ",
                    v.label
                );
            }
            if let Some(c) = v
                .label
                .chars()
                .find(|c| !(c.is_ascii_alphanumeric() || "-_.=+".contains(*c)))
            {
                bail!(
                    "sweep: variant {:?} has {c:?} in its label (it names run directories); use numbers, booleans or plain words as values",
                    v.label
                );
            }
        }
        if let Some(h) = self.max_machine_hours {
            if !(h.is_finite() && h > 0.0) {
                bail!("sweep.max_machine_hours must be > 0 hours (got {h})");
            }
        }
        if let Some(c) = &self.confirm {
            if c.top == 0 || c.top > out.len() {
                bail!(
                    "sweep.confirm.top must be in 1..={} (the number of variants; got {})",
                    out.len(),
                    c.top
                );
            }
            if c.seeds.is_empty() {
                bail!("sweep.confirm.seeds must list at least one seed");
            }
            if let Some(s) = c.seeds.iter().find(|s| first_round_seeds.contains(s)) {
                bail!(
                    "sweep.confirm.seeds must be fresh: seed {s} is also in compare.seeds {first_round_seeds:?}"
                );
            }
        }
        Ok(out)
    }
}

/// A value as it reads in a label: strings without their quotes.
fn literal(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> SweepSection {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn a_grid_is_the_cross_product_then_the_listed_variants() {
        let s = sweep(
            r#"
            grid = { "ppo.gamma" = [0.99, 0.995], "drone.decision_interval" = [1, 4] }
            variants = [{}, { "ppo.ent_coef" = 0.01, "run.schedule" = "episode" }]
            "#,
        );
        let v = s.variants(&[1, 2]).unwrap();
        let labels: Vec<&str> = v.iter().map(|v| v.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "decision_interval=1+gamma=0.99",
                "decision_interval=1+gamma=0.995",
                "decision_interval=4+gamma=0.99",
                "decision_interval=4+gamma=0.995",
                "",
                "ent_coef=0.01+schedule=episode",
            ]
        );
        assert_eq!(v[3].sets, ["drone.decision_interval=4", "ppo.gamma=0.995"]);
        assert_eq!(v[5].sets, ["ppo.ent_coef=0.01", "run.schedule=\"episode\""]);
        assert_eq!(v[4].method_label("hf-noncl"), "hf-noncl");
        assert_eq!(
            v[2].method_label("hf-noncl"),
            "hf-noncl+decision_interval=4+gamma=0.99"
        );
    }

    #[test]
    fn keys_sharing_a_last_segment_keep_their_full_path() {
        let s =
            sweep(r#"grid = { "ppo.learning_rate" = [1e-4], "teacher.learning_rate" = [0.5] }"#);
        let v = s.variants(&[]).unwrap();
        assert_eq!(
            v[0].label,
            "ppo.learning_rate=0.0001+teacher.learning_rate=0.5"
        );
    }

    #[test]
    fn bad_sweeps_name_the_field() {
        let err = |text: &str, seeds: &[u64]| sweep(text).variants(seeds).unwrap_err().to_string();
        assert!(err(r#"grid = { "ppo.gamma" = 0.99 }"#, &[]).contains("sweep.grid.\"ppo.gamma\""));
        assert!(err(r#"grid = { "ppo.gamma" = [] }"#, &[]).contains("non-empty list"));
        assert!(err(r#"variants = [{ "a.b" = 1 }, { "a.b" = 1 }]"#, &[]).contains("both"));
        assert!(err(r#"variants = [{ "a.b" = "x y" }]"#, &[]).contains("label"));
        assert!(err("variants = [{}]\nmax_machine_hours = 0", &[]).contains("max_machine_hours"));
        let confirm = |c: &str| format!("variants = [{{}}]\nconfirm = {c}");
        assert!(err(&confirm("{ top = 2, seeds = [9] }"), &[1]).contains("1..=1"));
        assert!(err(&confirm("{ top = 1, seeds = [1, 9] }"), &[1, 2]).contains("fresh"));
        assert!(err(&confirm("{ top = 1, seeds = [] }"), &[1]).contains("at least one"));
        assert!(toml::from_str::<SweepSection>("gird = {}").is_err());
    }
}

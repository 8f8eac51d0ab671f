//! The one place where what older versions wrote into a run directory is read as today's
//! format: the fields of older resolved `config.toml` files, and the values the report falls
//! back on where an older file lacks them. The engine's `load_resolved` and the report's run
//! reader both go through here.

use anyhow::{bail, Result};

/// ε_g (`drone.reward.goal_radius`, m) of a run whose `config.toml` does not state it: the
/// default every version of FICL has had.
pub const LEGACY_GOAL_RADIUS: f64 = 8.0;

/// Rewrites the fields older resolved configs hold into today's: `run.fixed_cost = T` (with
/// `run.cost_regime` absent or `"measured"`) becomes `run.cost_regime = T`.
pub fn migrate_legacy(tree: &mut toml::Table) -> Result<()> {
    let Some(toml::Value::Table(run)) = tree.get_mut("run") else {
        return Ok(());
    };
    if let Some(table) = run.remove("fixed_cost") {
        match run.get("cost_regime").and_then(|v| v.as_str()) {
            None | Some("measured") => {
                run.insert("cost_regime".into(), table);
            }
            Some(other) => {
                bail!("run.fixed_cost and run.cost_regime = {other:?} are both set; use one")
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn a_fixed_cost_table_becomes_the_cost_regime_and_both_set_is_refused() {
        let mut t = tree("[run]\nfixed_cost = { update_s_per_step = 0.5 }\n");
        migrate_legacy(&mut t).unwrap();
        assert_eq!(
            t,
            tree("[run]\ncost_regime = { update_s_per_step = 0.5 }\n")
        );
        let mut both =
            tree("[run]\ncost_regime = \"thesis\"\nfixed_cost = { update_s_per_step = 0.5 }\n");
        let err = migrate_legacy(&mut both).unwrap_err().to_string();
        assert!(
            err.contains("run.fixed_cost") && err.contains("thesis"),
            "{err}"
        );
        let mut today = tree("[run]\ncost_regime = \"measured\"\n");
        let before = today.clone();
        migrate_legacy(&mut today).unwrap();
        assert_eq!(today, before);
    }
}

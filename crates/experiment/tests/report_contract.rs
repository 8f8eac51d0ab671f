//! What the report reads from a run's `config.toml` without the engine's types agrees with the
//! engine: the name of each cost regime (and the names `[report.primary]` accepts), and the goal
//! radius it falls back on where an older file does not state one.

use ficl_experiment::config::{CostRegime, FixedCost};

#[test]
fn the_report_names_every_cost_regime_as_the_engine_does() {
    let regimes = [
        CostRegime::Measured,
        CostRegime::Thesis,
        CostRegime::Table(FixedCost::thesis()),
    ];
    let n = regimes.len();
    for regime in regimes {
        let value = toml::Value::try_from(&regime).unwrap();
        let read = ficl_report::runs::regime_name(Some(&value)).unwrap();
        assert_eq!(read, regime.name(), "{value}");
        // `[report.primary] regime` accepts exactly these names.
        assert!(ficl_run_dir::layout::REGIME_NAMES.contains(&regime.name()));
    }
    assert_eq!(ficl_run_dir::layout::REGIME_NAMES.len(), n);
    assert_eq!(ficl_report::runs::regime_name(None).unwrap(), "measured");
    let err = ficl_report::runs::regime_name(Some(&toml::Value::String("fast".into())))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("run.cost_regime") && err.contains("fast"),
        "{err}"
    );
}

#[test]
fn the_reports_fallback_goal_radius_is_the_drone_default() {
    assert_eq!(
        ficl_run_dir::migrate::LEGACY_GOAL_RADIUS,
        ficl_drone::DroneConfig::default().reward.goal_radius,
        "the drone's default changed: keep LEGACY_GOAL_RADIUS at 8 m (what older config.toml files \
         without the key were written under), correct its doc and drop this test"
    );
}

//! `build_report`: every section of `report.md` in order, the title block and the footer each
//! figure carries.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use ficl_run_dir::layout::{CompareManifest, CONFIG_FILE, EVAL_FILE};
use ficl_run_dir::machine::Machine;

use crate::runs::{self, find_runs, RunData};
use crate::sections::{figures, heldout, ranking, tables, task_shares, thresholds, vision};
use crate::stats::{BOOTSTRAP_REPS, BOOTSTRAP_SEED};

/// Writes `report.md` and the figures into `dir`; `order` lists methods to put first.
/// Thresholds and the cells of the comparison come from `dir/compare.json` when there is one.
/// Returns the report's path.
pub fn build_report(dir: &Path, order: &[String]) -> Result<PathBuf> {
    let paths = find_runs(dir)?;
    if paths.is_empty() {
        bail!(
            "no run directories (with {CONFIG_FILE} and {EVAL_FILE}) under {}",
            dir.display()
        );
    }
    let mut runs: Vec<RunData> = paths
        .iter()
        .map(|p| RunData::load(p))
        .collect::<Result<_>>()?;
    let manifest: Option<CompareManifest> = std::fs::read_to_string(dir.join("compare.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let cells_md = match &manifest {
        Some(m) => runs::completeness(m, &mut runs),
        None => String::new(),
    };
    if runs.is_empty() {
        bail!("no finished runs under {} yet\n{cells_md}", dir.display());
    }
    let sweep = manifest.as_ref().is_some_and(|m| m.sweep);
    let declared = manifest.map(|m| m.report).unwrap_or_default();
    let groups = runs::group(&runs, order);
    let (mut md, footer) = preamble(dir, &runs, &groups)?;
    md.push_str(&cells_md);
    thresholds::primary_section(&mut md, &groups, &declared)?;
    thresholds::headline_section(&mut md, dir, &groups, &declared, &footer)?;
    tables::final_and_best_section(&mut md, &groups)?;
    tables::improvement_section(&mut md, &groups)?;
    tables::convergence_section(&mut md, &groups)?;
    vision::vision_section(&mut md, &groups)?;
    let dirs: Vec<(String, Vec<&Path>)> = groups
        .iter()
        .map(|(m, rs)| (m.clone(), rs.iter().map(|r| r.dir.as_path()).collect()))
        .collect();
    md.push_str(&heldout::sections(dir, &dirs)?);
    if sweep {
        ranking::ranking_section(&mut md, dir, &groups)?;
    }
    figures::behaviour_section(&mut md, dir, &groups, &footer)?;
    tables::quality_section(&mut md, &groups)?;
    tables::runs_section(&mut md, &groups, dir)?;
    tables::cost_per_step_section(&mut md, &groups)?;
    figures::figures_section(&mut md, dir, &groups, &footer)?;
    figures::generalisation_section(&mut md, dir, &groups, &footer)?;
    if declared.task_shares {
        task_shares::task_shares_section(&mut md, dir, &groups, &footer)?;
    }
    let path = dir.join("report.md");
    ficl_run_dir::layout::write_atomic(&path, md.as_bytes())?;
    Ok(path)
}

/// The report's title block, and the footer every figure carries (machine, configs, seeds).
fn preamble(
    dir: &Path,
    runs: &[RunData],
    groups: &[(String, Vec<&RunData>)],
) -> Result<(String, Vec<String>)> {
    let machine = runs.iter().find_map(|r| r.machine.clone());
    let machine_line = match &machine {
        Some(m) => format!("machine: {}", m.describe()),
        None => format!(
            "machine: {} (of the report; runs did not record theirs)",
            Machine::current().describe()
        ),
    };
    let mut config_names: Vec<String> = runs.iter().map(|r| r.config_name.clone()).collect();
    config_names.sort();
    config_names.dedup();
    let seeds_line = groups
        .iter()
        .map(|(m, v)| format!("{m}: {} seed(s)", v.len()))
        .collect::<Vec<_>>()
        .join(", ");
    let footer = vec![
        machine_line.clone(),
        format!("config: {} — {seeds_line}", config_names.join(", ")),
    ];
    let mut md = String::new();
    let title = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    writeln!(md, "# FICL comparison: {title}\n")?;
    writeln!(md, "- {machine_line}")?;
    writeln!(
        md,
        "- config: {} (each run's resolved config is its `config.toml`)",
        config_names.join(", ")
    )?;
    writeln!(md, "- runs: {} ({seeds_line})", runs.len())?;
    writeln!(
        md,
        "- rebuilt from the runs' CSV files by `ficl report {}`; IQM over seeds with 95% \
         stratified-bootstrap intervals ({BOOTSTRAP_REPS} resamples, seed {BOOTSTRAP_SEED}) \
         unless a table says mean ± 95% CI (Student t); a value alone where there is one seed\n",
        dir.display()
    )?;
    Ok((md, footer))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curves::{band, interpolate, same_on_the_steps_axis};
    use ficl_run_dir::layout::TASK_STEPS_FILE;
    use ficl_run_dir::layout::{
        PrimaryAnalysis, ReportSection, GENERALISATION_FILE, ITERATIONS_FILE,
    };
    use ficl_run_dir::metrics::{
        eval_columns, iteration_columns, task_steps_columns, CsvSink, GenRow, TaskStepsRow,
    };
    use ficl_run_dir::testing::{eval_row, iter_row};

    /// A synthetic run directory: `final_ret` reached linearly over 4 evaluations.
    fn fake_run(
        root: &Path,
        method: &str,
        seed: u64,
        final_ret: f64,
        secs_per_iter: f64,
    ) -> PathBuf {
        let dir = root.join(format!("{method}__smoke__seed{seed}__20260101T000000Z"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join(CONFIG_FILE),
            format!("[run]\nmethod = \"{method}\"\nseed = {seed}\n[curriculum]\ndifficulties = [\"near\", \"far\"]\nfidelities = [\"LF\", \"HF\"]\n"),
        )
        .unwrap();
        let mut it = CsvSink::create(&dir.join(ITERATIONS_FILE), &iteration_columns(4)).unwrap();
        let mut ev = CsvSink::create(&dir.join(EVAL_FILE), &eval_columns()).unwrap();
        for i in 0..=6u64 {
            let t = secs_per_iter * i as f64;
            if i > 0 {
                let mut row = iter_row(i, (i % 4) as usize, 4);
                row.cum_train_s = t;
                row.cost_per_step = 0.001 * (1 + i % 4) as f64;
                it.write_iteration(&row).unwrap();
            }
            if i % 2 == 0 {
                let mut e = eval_row(i, final_ret * i as f64 / 6.0, 1.0 - 0.1 * i as f64);
                e.cum_train_s = t;
                ev.write_eval(&e).unwrap();
            }
        }
        dir
    }

    #[test]
    fn interpolation_by_hand() {
        let pts = [(0.0, 0.0), (2.0, 1.0), (4.0, 5.0)];
        assert_eq!(interpolate(&pts, 1.0), 0.5);
        assert_eq!(interpolate(&pts, 3.0), 3.0);
        assert_eq!(interpolate(&pts, 9.0), 5.0);
        assert_eq!(interpolate(&pts, -1.0), 0.0);
        assert!(interpolate(&[], 1.0).is_nan());
    }

    #[test]
    fn report_from_synthetic_runs_has_tables_and_figures() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("cmp");
        // ficl: best returns 0.6 and 0.8 at iteration 6 (train s 6 and 12): mean 0.7,
        // CI half width t(1) * s / √2 = 12.7062 * 0.141421 / 1.414214 = 1.27062.
        fake_run(&root.join("runs"), "ficl", 1, 0.6, 1.0);
        fake_run(&root.join("runs"), "ficl", 2, 0.8, 2.0);
        fake_run(&root.join("runs"), "hf-noncl", 1, 0.2, 3.0);
        let report = build_report(&root, &["hf-noncl".to_string()]).unwrap();
        let md = std::fs::read_to_string(report).unwrap();
        assert!(md.contains("| ficl | 2 | measured | 9.0 ± 38.1 |"), "{md}");
        assert!(md.contains("| ficl | 2 | 0.7000 ± 1.2706 |"), "{md}");
        assert!(md.contains("| hf-noncl | 1 | 0.2000 |"), "{md}");
        // Headline: IQM of two final returns (0.6, 0.8) is their mean; resamples span both.
        assert!(
            md.contains("| ficl | 2 | measured | 0.7000 [0.6000, 0.8000] |"),
            "{md}"
        );
        assert!(md.contains("| P(row > column) | hf-noncl | ficl |"), "{md}");
        // Equal cost c = 6 s (ficl seed 1's last evaluation): seed 1 returns 0.3 at 3 s and 0.6
        // at 6 s, seed 2 (0.8 at 12 s) 0.2 and 0.4; hf-noncl (0.2 at 18 s) 1/30 and 1/15. The
        // curves are straight from 0, so their mean over [0, 6] is half the return at 6 s; at
        // 6 s ficl seed 1 has 600 env steps, seed 2 300 (IQM of two = mean 450).
        assert!(
            md.contains(
                "| ficl | 2 | measured | 6.0 | 0.2500 [0.2000, 0.3000] | 0.2500 [0.2000, 0.3000] | 0.5000 [0.4000, 0.6000] | 450 [300, 600] | n/a |"
            ),
            "{md}"
        );
        assert!(
            md.contains("| hf-noncl | 1 | measured | 6.0 | 0.0333 [0.0333, 0.0333] | 0.0333 [0.0333, 0.0333] | 0.0667 [0.0667, 0.0667] | 200 [200, 200] | n/a |"),
            "{md}"
        );
        // The env-steps axis: c = 600 steps, straight curves to 0.6 and 0.8: means 0.3 and 0.4.
        assert!(
            md.contains("| ficl | 2 | 600 | 0.3500 [0.3000, 0.4000] | 0.7000 [0.6000, 0.8000] |"),
            "{md}"
        );
        // Thresholds (trailing 3-evaluation average). hf-noncl evaluates 0, 1/15, 2/15, 0.2 at
        // 0, 6, 12, 18 s (0, 200, 400, 600 steps): averages 0, 1/30, 1/15 → return 0.03 at 6 s,
        // 0.06 at 12 s; raw, 1/15 ≥ 0.06 already at 6 s. ficl seed 1 (0, 0.2 at 2 s) and seed 2
        // (0, 0.267 at 4 s) cross both at their second evaluation: IQM 3 s.
        assert!(md.contains("| return ≥ 0.06 | hf-noncl | 1/1 [0.21, 1.00] | 12 [12, 12] | 400 [400, 400] | n/a |"), "{md}");
        assert!(
            md.contains(
                "| return ≥ 0.06 | ficl | 2/2 [0.34, 1.00] | 3 [2, 4] | 200 [200, 200] | n/a |"
            ),
            "{md}"
        );
        assert!(
            md.contains(
                "| return ≥ 0.06 | hf-noncl | 1/1 [0.21, 1.00] | 6 [6, 6] | 200 [200, 200] | n/a |"
            ),
            "raw: {md}"
        );
        // Nobody succeeds: censored, ∞, 0 of n reached.
        assert!(
            md.contains(
                "| success ≥ 0.5 | ficl | 0/2 [0.00, 0.66] | ∞ [∞, ∞] | ∞ [∞, ∞] | ∞ [∞, ∞] |"
            ),
            "{md}"
        );
        // The split: hf-noncl's 12 s to 0.06 are 4× ficl's 3 s = 2× the price (30 vs 15 ms per
        // step) × 2× the steps (400 vs 200).
        assert!(md.contains("| return ≥ 0.06 | hf-noncl | 1 | 12 | 400 | 30.000 | 4.00 [3.00, 6.00] | 2.00 [1.50, 3.00] | 2.00 [2.00, 2.00] |"), "{md}");
        assert!(
            md.contains("| return ≥ 0.06 | ficl | 2 | 3 | 200 | 15.000 | ref | ref | ref |"),
            "{md}"
        );
        for f in [
            "threshold_cost_measured.png",
            "threshold_steps.png",
            "threshold_reached.png",
        ] {
            assert!(root.join(f).is_file(), "{f}");
        }
        assert!(md.contains("| ficl | 1.00 [1.00, 1.00] | – |"), "{md}");
        assert!(md.contains("| hf-noncl | – | 0.00 [0.00, 0.00] |"), "{md}");
        let noncl = md.find("| hf-noncl | 1 | measured").unwrap();
        assert!(
            noncl < md.find("| ficl | 2 | measured").unwrap(),
            "order given first"
        );
        assert!(
            md.contains("| ficl | far/LF | "),
            "cost table names tasks: {md}"
        );
        for f in [
            "eval_return.png",
            "eval_return_iqm.png",
            "eval_return_iqm_steps.png",
            "frac_tmax.png",
            "teacher_probs.png",
            "cost_per_step.png",
        ] {
            assert!(root.join(f).is_file(), "{f}");
        }
        assert!(!root.join("generalisation.png").exists());
    }

    /// A `compare.json` declaring `report` beside synthetic runs (its cells list none of them,
    /// so that the runs, which have no summary, count).
    fn declare(root: &Path, report: ReportSection) {
        let manifest = CompareManifest {
            name: "cmp".into(),
            methods: Vec::new(),
            seeds: Vec::new(),
            source: "compare.toml".into(),
            machine: Machine::current(),
            report,
            sweep: false,
        };
        let json = serde_json::to_string_pretty(&manifest).unwrap();
        std::fs::write(root.join("compare.json"), json).unwrap();
    }

    #[test]
    fn the_declared_primary_analysis_comes_first() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("cmp");
        // Trailing averages cross return 0.06 at ficl seed 1's 2 s and seed 2's 4 s, and at
        // hf-noncl's 12 s (see the test above): ficl's seeds are cheaper in every pair, and
        // hf-noncl's never, so P(ficl cheaper) = 1 in every resample. Nobody succeeds: both
        // censored, a win for neither, P = 0.
        fake_run(&root.join("runs"), "ficl", 1, 0.6, 1.0);
        fake_run(&root.join("runs"), "ficl", 2, 0.8, 2.0);
        fake_run(&root.join("runs"), "hf-noncl", 1, 0.2, 3.0);
        let primary = |reference: &str| ReportSection {
            p_cheaper: true,
            primary: Some(PrimaryAnalysis {
                regime: "measured".into(),
                reference: reference.into(),
                success_thresholds: vec![0.5],
                return_thresholds: vec![0.06],
            }),
            ..ReportSection::default()
        };
        declare(&root, primary("ficl"));
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        let at = |s: &str| md.find(s).unwrap_or_else(|| panic!("{s:?} missing: {md}"));
        assert!(at("## Primary analysis") < at("## Headline"), "first");
        assert!(at("**success ≥ 0.5** (`measured` costs)") < at("**return ≥ 0.06**"));
        assert!(md.contains("| arm | reached | train s to it | decisions to it | HF frames to it | P(ficl cheaper) |"), "{md}");
        assert!(
            md.contains("| hf-noncl | 1/1 [0.21, 1.00] | 12 [12, 12] | 400 [400, 400] | n/a | 1.00 [1.00, 1.00] |"),
            "{md}"
        );
        assert!(
            md.contains("| ficl | 2/2 [0.34, 1.00] | 3 [2, 4] | 200 [200, 200] | n/a | – |"),
            "{md}"
        );
        assert!(
            md.contains("| hf-noncl | 0/1 [0.00, 0.79] | ∞ [∞, ∞] | ∞ [∞, ∞] | ∞ [∞, ∞] | 0.00 [0.00, 0.00] |"),
            "{md}"
        );
        // The other way round: hf-noncl is never cheaper.
        declare(&root, primary("hf-noncl"));
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        assert!(
            md.contains(
                "| ficl | 2/2 [0.34, 1.00] | 3 [2, 4] | 200 [200, 200] | n/a | 0.00 [0.00, 0.00] |"
            ),
            "{md}"
        );
        // A reference without runs in the regime is said, not guessed.
        declare(&root, primary("uniform"));
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        assert!(
            md.contains("*uniform has no finished run in `measured` costs yet, so no P(cheaper).*"),
            "{md}"
        );
        assert!(md.contains("| ficl | 2/2 [0.34, 1.00] | 3 [2, 4] | 200 [200, 200] | n/a | – |"));
        // Without the declaration there is no such section.
        declare(&root, ReportSection::default());
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        assert!(!md.contains("Primary analysis"), "{md}");
    }

    #[test]
    fn task_shares_count_the_decisions_each_task_got() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("cmp");
        // Iterations 1–6 train tasks 1, 2, 3, 0, 1, 2 (100 decisions each): shares 1/6, 1/3,
        // 1/3, 1/6 of near/LF, far/LF, near/HF, far/HF (task id = fidelity · 2 + difficulty).
        let a = fake_run(&root.join("runs"), "ficl", 1, 0.6, 1.0);
        fake_run(&root.join("runs"), "ficl", 2, 0.8, 2.0);
        // hf-noncl's task_steps.csv says where its decisions went: all on far/HF but iteration
        // 2's, split 30/70 between near/LF and far/HF: 30 of 600 and 570 of 600.
        let b = fake_run(&root.join("runs"), "hf-noncl", 1, 0.2, 3.0);
        let mut sink = CsvSink::create(&b.join(TASK_STEPS_FILE), &task_steps_columns(4)).unwrap();
        for i in 1..=6u64 {
            let steps = if i == 2 {
                vec![30, 0, 0, 70]
            } else {
                vec![0, 0, 0, 100]
            };
            sink.write_task_steps(&TaskStepsRow {
                iteration: i,
                steps,
            })
            .unwrap();
        }
        drop(sink);
        declare(
            &root,
            ReportSection {
                task_shares: true,
                ..ReportSection::default()
            },
        );
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        assert!(
            md.contains("| arm | n | near/LF | far/LF | near/HF | far/HF |"),
            "{md}"
        );
        assert!(
            md.contains("| ficl | 2 | 0.17 | 0.33 | 0.33 | 0.17 |"),
            "{md}"
        );
        assert!(
            md.contains("| hf-noncl | 1 | 0.05 | 0.00 | 0.00 | 0.95 |"),
            "{md}"
        );
        assert!(root.join("task_shares.png").is_file());
        // Over the run: 20 windows of 0.3 s of ficl seed 1's 6 s; iteration i ends at i s, in
        // window ⌊i / 0.3⌋ (the last second in the last window), alone there.
        let run = RunData::load(&a).unwrap();
        let w = crate::sections::task_shares::windowed_shares(&run, 4, 6.0);
        assert_eq!(w.len(), 20);
        assert_eq!(w[3], Some(vec![0.0, 1.0, 0.0, 0.0]));
        assert_eq!(w[13], Some(vec![1.0, 0.0, 0.0, 0.0]));
        assert_eq!(w[19], Some(vec![0.0, 0.0, 1.0, 0.0]));
        assert_eq!(w.iter().filter(|s| s.is_some()).count(), 6);
        // Not declared: no section.
        declare(&root, ReportSection::default());
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        assert!(!md.contains("task shares"), "{md}");
    }

    #[test]
    fn each_cost_regime_gets_its_own_seconds_figures() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("cmp");
        fake_run(&root, "ficl-measured", 1, 0.6, 1.0);
        let thesis = fake_run(&root, "ficl-thesis", 1, 0.5, 100.0);
        let cfg = std::fs::read_to_string(thesis.join(CONFIG_FILE)).unwrap();
        let cfg = cfg.replace("[run]\n", "[run]\ncost_regime = \"thesis\"\n");
        std::fs::write(thesis.join(CONFIG_FILE), cfg).unwrap();
        let md = std::fs::read_to_string(build_report(&root, &[]).unwrap()).unwrap();
        assert!(md.contains("| ficl-thesis | 1 | thesis | "), "{md}");
        // Equal cost: the measured run's last evaluation is at 6 s, where it returns 0.6 (0.3
        // at 3 s); the thesis run's is at 600 s, where it returns 0.5 (0.25 at 300 s).
        assert!(
            md.contains("| ficl-measured | 1 | measured | 6.0 | 0.3000 [0.3000, 0.3000] | 0.3000 [0.3000, 0.3000] | 0.6000 [0.6000, 0.6000] | 600 [600, 600] | n/a |"),
            "{md}"
        );
        assert!(
            md.contains("| ficl-thesis | 1 | thesis | 600.0 | 0.2500 [0.2500, 0.2500] | 0.2500 [0.2500, 0.2500] | 0.5000 [0.5000, 0.5000] | 600 [600, 600] | n/a |"),
            "{md}"
        );
        assert!(root.join("threshold_cost_thesis.png").is_file());
        assert!(md.contains("| ficl-measured | 1 | measured | "), "{md}");
        for f in [
            "eval_return_iqm_measured.png",
            "eval_return_iqm_thesis.png",
            "eval_return_thesis.png",
            "frac_tmax_measured.png",
            "eval_return_iqm_steps.png",
        ] {
            assert!(root.join(f).is_file(), "{f}");
            assert!(md.contains(&format!("({f})")), "{f} linked: {md}");
        }
        assert!(!root.join("eval_return_iqm.png").exists());
    }

    #[test]
    fn runs_identical_on_the_steps_axis_become_one_curve() {
        let dir = tempfile::tempdir().unwrap();
        let a = RunData::load(&fake_run(dir.path(), "hf-noncl-measured", 1, 0.6, 1.0)).unwrap();
        let b = RunData::load(&fake_run(dir.path(), "hf-noncl-thesis", 1, 0.6, 9.0)).unwrap();
        let c = RunData::load(&fake_run(dir.path(), "ficl", 1, 0.5, 1.0)).unwrap();
        let groups = vec![
            ("hf-noncl-measured".to_string(), vec![&a]),
            ("ficl".to_string(), vec![&c]),
            ("hf-noncl-thesis".to_string(), vec![&b]),
        ];
        let merged = same_on_the_steps_axis(&groups);
        let labels: Vec<&str> = merged.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(labels, ["hf-noncl-measured = hf-noncl-thesis", "ficl"]);
    }

    #[test]
    fn band_averages_interpolated_seeds() {
        let dir = tempfile::tempdir().unwrap();
        let a = RunData::load(&fake_run(dir.path(), "ficl", 1, 0.6, 1.0)).unwrap();
        let b = RunData::load(&fake_run(dir.path(), "ficl", 2, 0.8, 2.0)).unwrap();
        let c = band("ficl", &[&a, &b], |e| e.mean_return);
        // Grid ends at the shorter run's last eval (6 s); there a = 0.6, b(6 s) = 0.4. The grid
        // holds every evaluation time: a's 2 s evaluation (0.2) with b(2 s) = 0.1333.
        let k = c.x.iter().position(|&x| x == 2.0).unwrap();
        assert!((c.mean[k] - (0.2 + 0.8 / 6.0) / 2.0).abs() < 1e-12);
        assert_eq!(*c.x.last().unwrap(), 6.0);
        assert!((c.mean.last().unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(c.label, "ficl (n=2)");
    }

    #[test]
    fn generalisation_rows_become_a_table_and_a_heatmap() {
        let dir = tempfile::tempdir().unwrap();
        let run = fake_run(dir.path(), "ficl", 1, 0.5, 1.0);
        let row = |d: &str, f: &str, task: usize, ret: f64| GenRow {
            checkpoint: "best_return".into(),
            task,
            difficulty: d.into(),
            fidelity: f.into(),
            episodes: 4,
            mean_return: ret,
            std_return: 0.0,
            mean_frac_tmax: 0.5,
            success_rate: 0.25,
        };
        let rows = [
            row("near", "LF", 0, 0.1),
            row("far", "LF", 1, 0.2),
            row("near", "HF", 2, 0.3),
        ];
        ficl_run_dir::metrics::write_generalisation(&run.join(GENERALISATION_FILE), &rows).unwrap();
        let md = std::fs::read_to_string(build_report(dir.path(), &[]).unwrap()).unwrap();
        assert!(md.contains("## Generalisation matrix"), "{md}");
        assert!(md.contains("| difficulty | LF | HF |"), "{md}");
        assert!(
            md.contains("| near | 0.1000 (0.500) | 0.3000 (0.500) |"),
            "{md}"
        );
        assert!(md.contains("| far | 0.2000 (0.500) | n/a (n/a) |"), "{md}");
        assert!(dir.path().join("generalisation.png").is_file());
    }

    #[test]
    fn hf_frames_count_the_target_fidelitys_steps() {
        let dir = tempfile::tempdir().unwrap();
        let run = fake_run(dir.path(), "ficl", 1, 0.5, 1.0);
        // Iterations 1–6 alternate tasks 1, 2, 3, 0 (near/LF, far/LF, near/HF, far/HF: task
        // id = fidelity · 2 + difficulty); give them their fidelities and 100 steps each.
        let mut its = ficl_run_dir::metrics::read_iterations(&run.join(ITERATIONS_FILE)).unwrap();
        let mut sink = CsvSink::create(&run.join(ITERATIONS_FILE), &iteration_columns(4)).unwrap();
        for r in &mut its {
            let task = r.task.unwrap();
            r.fidelity = ["LF", "HF"][task / 2].into();
            r.steps = 100;
            sink.write_iteration(r).unwrap();
        }
        drop(sink);
        let data = RunData::load(&run).unwrap();
        // Evaluations after iterations 0, 2, 4, 6: HF iterations are 2 and 3 (tasks 2, 3) and 6
        // (task 2): 0, 100, 200, 300 frames.
        assert_eq!(data.target_frames, Some(vec![0.0, 100.0, 200.0, 300.0]));
    }

    #[test]
    fn empty_folder_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = build_report(dir.path(), &[]).unwrap_err().to_string();
        assert!(err.contains("no run directories"), "{err}");
    }
}

//! `ficl compare --launcher slurm`: a comparison as a Slurm job array, one task per
//! (method, seed) cell, for clusters.
//!
//! Written into `<out>/<name>/slurm/`:
//!
//! ```text
//! array.sbatch    #SBATCH header ([slurm] table / --slurm-* flags), --array=0-(N-1); each task
//!                 runs `ficl compare … --job $SLURM_ARRAY_TASK_ID`: its one cell, resumed
//!                 from `last` if a checkpoint is there, kept if finished, started otherwise
//! report.sbatch   `ficl report <out>/<name>`, submitted to run after the array (afterany)
//! cells.tsv       task index → method, seed
//! logs/           one %A_%a.out per task
//! ```
//!
//! A task that dies (time limit, pre-emption, node failure) is resumed by submitting the
//! array again (or `sbatch --array=K array.sbatch` for one task): finished cells are kept.
//! `ficl report` merges whatever has finished and lists the cells that have not.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use ficl_run_dir::layout::write_atomic;

use crate::campaign::compare::{plan, prepare_dir, CompareOptions};
use crate::config::SlurmSection;

/// `--slurm-*` flags: each replaces its `[slurm]` field when given.
#[derive(Clone, Debug, Default)]
pub struct SlurmFlags {
    pub partition: Option<String>,
    pub time: Option<String>,
    pub cpus_per_task: Option<u32>,
    pub mem: Option<String>,
    pub extra: Vec<String>,
}

impl SlurmFlags {
    fn apply(&self, mut s: SlurmSection) -> SlurmSection {
        if let Some(p) = &self.partition {
            s.partition = Some(p.clone());
        }
        if let Some(t) = &self.time {
            s.time = t.clone();
        }
        if let Some(c) = self.cpus_per_task {
            s.cpus_per_task = c;
        }
        if let Some(m) = &self.mem {
            s.mem = m.clone();
        }
        s.extra.extend(self.extra.iter().cloned());
        s
    }
}

/// What `launch` wrote (and submitted).
pub struct SlurmLaunch {
    pub array_script: PathBuf,
    pub report_script: PathBuf,
    pub tasks: usize,
    /// Job ids of the array and of the report job; `None` with `dry_run`.
    pub submitted: Option<(String, String)>,
}

/// A word for a bash script: as it is when it is plainly safe, else single-quoted.
fn shell_word(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("while resolving {}", p.display()))
}

/// Writes the array and report scripts for the comparison `path` (with `options`' --seeds,
/// --set, --only, --out) and, unless `dry_run`, submits both with `sbatch`.
pub fn launch(
    path: &Path,
    options: &CompareOptions,
    flags: &SlurmFlags,
    ficl: &Path,
    dry_run: bool,
) -> Result<SlurmLaunch> {
    let plan = plan(path, options)?;
    if plan.jobs.is_empty() {
        bail!("the comparison has no runs to launch");
    }
    prepare_dir(path, &plan, true)?;
    let slurm = flags.apply(plan.slurm.clone());
    let dir = absolute(&plan.dir)?;
    let sdir = dir.join("slurm");
    std::fs::create_dir_all(sdir.join("logs"))
        .with_context(|| format!("while creating {}", sdir.display()))?;
    let cwd = std::env::current_dir().context("the current directory")?;

    // The command every task runs: the comparison itself, narrowed to one cell.
    let mut args: Vec<String> = vec![
        absolute(ficl)?.display().to_string(),
        "compare".into(),
        "--config".into(),
        absolute(path)?.display().to_string(),
        "--out".into(),
        absolute(&options.out)?.display().to_string(),
        "--no-progress".into(),
    ];
    if let Some(n) = options.seeds {
        args.extend(["--seeds".into(), n.to_string()]);
    }
    if !options.only.is_empty() {
        args.extend(["--only".into(), options.only.join(",")]);
    }
    if options.confirm {
        args.push("--confirm".into());
    }
    for s in &options.sets {
        args.extend(["--set".into(), s.clone()]);
    }
    let command: Vec<String> = args.iter().map(|a| shell_word(a)).collect();

    let header = |job_name: &str, extra: &[String]| -> Result<String> {
        let mut h = String::from("#!/bin/bash\n");
        writeln!(h, "#SBATCH --job-name={}", shell_word(job_name))?;
        if let Some(p) = &slurm.partition {
            writeln!(h, "#SBATCH --partition={}", shell_word(p))?;
        }
        writeln!(h, "#SBATCH --time={}", shell_word(&slurm.time))?;
        writeln!(h, "#SBATCH --cpus-per-task={}", slurm.cpus_per_task)?;
        writeln!(h, "#SBATCH --mem={}", shell_word(&slurm.mem))?;
        for line in extra {
            writeln!(h, "#SBATCH {line}")?;
        }
        for line in &slurm.extra {
            writeln!(h, "#SBATCH {line}")?;
        }
        Ok(h)
    };
    let logs = sdir.join("logs");
    let n = plan.jobs.len();
    let mut array = header(
        &format!("ficl-{}", plan.name),
        &[
            format!("--array=0-{}", n - 1),
            format!("--output={}/%A_%a.out", logs.display()),
        ],
    )?;
    writeln!(array, "# One task per (method, seed) cell of {}: see cells.tsv. A task resumes its cell from its last checkpoint; resubmit this script to continue what died.", path.display())?;
    writeln!(array, "set -euo pipefail")?;
    writeln!(array, "cd {}", shell_word(&cwd.display().to_string()))?;
    writeln!(
        array,
        "exec {} --job \"$SLURM_ARRAY_TASK_ID\"",
        command.join(" ")
    )?;

    let mut report = header(
        &format!("ficl-{}-report", plan.name),
        &[format!("--output={}/report_%j.out", logs.display())],
    )?;
    writeln!(
        report,
        "# The report of whatever has finished (after the array, afterany)."
    )?;
    writeln!(report, "set -euo pipefail")?;
    writeln!(report, "cd {}", shell_word(&cwd.display().to_string()))?;
    writeln!(
        report,
        "exec {} report {}",
        command[0],
        shell_word(&dir.display().to_string())
    )?;

    let mut cells = String::from("task\tmethod\tseed\n");
    for (k, j) in plan.jobs.iter().enumerate() {
        writeln!(cells, "{k}\t{}\t{}", j.method, j.seed)?;
    }
    let array_script = sdir.join("array.sbatch");
    let report_script = sdir.join("report.sbatch");
    write_atomic(&array_script, array.as_bytes())?;
    write_atomic(&report_script, report.as_bytes())?;
    write_atomic(&sdir.join("cells.tsv"), cells.as_bytes())?;

    let submitted = if dry_run {
        None
    } else {
        let array_id = sbatch(&[], &array_script)?;
        let report_id = sbatch(
            &[format!("--dependency=afterany:{array_id}")],
            &report_script,
        )?;
        Some((array_id, report_id))
    };
    Ok(SlurmLaunch {
        array_script,
        report_script,
        tasks: n,
        submitted,
    })
}

/// `sbatch --parsable [args] script` → the job id.
fn sbatch(args: &[String], script: &Path) -> Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .context("while running sbatch (is Slurm installed and on PATH? --dry-run only writes the scripts)")?;
    if !out.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // --parsable prints `id` or `id;cluster`.
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() {
        bail!("sbatch {} printed no job id", script.display());
    }
    Ok(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_words_quote_only_what_needs_it() {
        assert_eq!(
            shell_word("run.budget.iterations=3"),
            "run.budget.iterations=3"
        );
        assert_eq!(shell_word("/a/b c"), "'/a/b c'");
        assert_eq!(shell_word("it's"), r"'it'\''s'");
        assert_eq!(shell_word(""), "''");
    }

    #[test]
    fn flags_replace_the_table_and_add_extra_lines() {
        let table = SlurmSection {
            extra: vec!["--account=a".into()],
            ..SlurmSection::default()
        };
        let flags = SlurmFlags {
            partition: Some("gpu".into()),
            cpus_per_task: Some(8),
            extra: vec!["--gres=gpu:1".into()],
            ..SlurmFlags::default()
        };
        let s = flags.apply(table);
        assert_eq!(s.partition.as_deref(), Some("gpu"));
        assert_eq!(s.cpus_per_task, 8);
        assert_eq!(s.time, "02:00:00");
        assert_eq!(s.extra, ["--account=a", "--gres=gpu:1"]);
    }
}

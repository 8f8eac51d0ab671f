//! The run's metrics files: `iterations.csv`, `teacher.csv` and `eval.csv` — their columns,
//! writing, reading.
//!
//! Column names follow CleanRL's where one exists (`policy_loss`, `value_loss`, `entropy`,
//! `approx_kl`, `clipfrac`, `explained_variance`, `learning_rate`, `old_approx_kl`,
//! `steps_per_s` ≈ SPS).
//! Times are seconds. `cum_train_s = cum_sample_s + cum_update_s`: the training cost of docs/method.md §5;
//! evaluation time is never part of it.
//!
//! `iterations.csv`, one row per outer iteration (iterations count from 1):
//!
//! | column | meaning |
//! | --- | --- |
//! | iteration | outer iteration index `i` |
//! | task, difficulty, fidelity | the task the teacher picked: id and level names (iteration schedule); empty, `mixed`, `mixed` with the episode schedule |
//! | steps, episodes | env steps collected and whole episodes finished this iteration |
//! | mean_return, mean_length, success_rate | over this iteration's finished episodes |
//! | cost_per_step | sampling seconds per step (rollout incl. inference and rendering / steps) |
//! | sample_s, update_s | this iteration's rollout and PPO-update seconds |
//! | cum_sample_s, cum_update_s, cum_train_s, cum_steps | running totals after this iteration |
//! | steps_per_s | `steps / (sample_s + update_s)` |
//! | policy_loss … learning_rate | the PPO update's metrics (CleanRL's) |
//! | old_approx_kl, grad_norm, epochs, reward_std | the rest of them: CleanRL's `mean(−log r)`, the mean global gradient norm before clipping, epochs run (fewer after a target-KL stop), the reward scaler's divisor; `NaN` when read from a file written before they were columns |
//! | q_0 … q_{n−1}, p_0 … p_{n−1} | teacher Q-values and sampling probabilities per task id *after* observing this iteration |
//!
//! `teacher.csv`, one row per observation of the teacher — one per iteration with the
//! iteration schedule, one per task that finished episodes in the iteration with the episode
//! schedule: `iteration, cum_steps, task, difficulty, fidelity, episodes, mean_return,
//! cost_per_step` (that task's own seconds per step, what the teacher saw), then `q_*`, `p_*`
//! right after the observation. A resumed run rebuilds its teacher by replaying this file.
//!
//! `eval.csv`, one row per evaluation (iteration 0 = before training):
//! `iteration, cum_train_s, cum_sample_s, cum_steps, episodes, mean_return, std_return,
//! mean_frac_tmax, success_rate, mean_length, eval_s`, where `mean_frac_tmax` is docs/method.md §5's
//! `Σ (T_w / Tmax_w) / W` (lower is better).
//!
//! **Durability.** Rows are appended whole and handed to the OS at once (a killed process keeps
//! them) and fsynced at the points that matter ([`CsvSink::sync`]). **Invariant (ordering):**
//! every row a checkpoint describes is fsynced before that checkpoint is written — the run
//! syncs `iterations.csv`, `teacher.csv`, `eval.csv` (and the TensorBoard file) right before
//! every checkpoint write (`RunLogs::checkpoint`), and a checkpoint is a temp file fsynced,
//! renamed and its folder fsynced — so after a kill *or a lost host* the CSVs hold at least the
//! rows through the checkpoint's iteration; what follows them (rows of an iteration the
//! checkpoint does not describe, a torn last row) is dropped on resume ([`CsvSink::resume`]).
//! A checkpoint can therefore never be ahead of its rows (the lost campaign run of
//! docs/results/2026-12-15 had 39 rows against a checkpoint of 47 iterations). Readers skip a
//! torn last row, so `ficl report` works on a run being written.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize, Serializer};

use crate::durable::AppendFile;
use crate::layout::write_atomic;

/// Writes a float as Rust's `Display` does (`0`, `50`, `0.0002`): the files' format, which the
/// golden and committed CSVs pin byte for byte. The csv crate's own float format (`0.0`, `2e-4`)
/// would change their bytes.
fn display_float<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(x)
}

/// [`display_float`] for each of a sequence: the per-task `q_*`/`p_*` tails.
fn display_floats<S: Serializer>(xs: &[f64], s: S) -> Result<S::Ok, S::Error> {
    struct Display(f64);
    impl Serialize for Display {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.collect_str(&self.0)
        }
    }
    s.collect_seq(xs.iter().map(|&x| Display(x)))
}

/// The PPO update's columns of an `iterations.csv` row (CleanRL names), what
/// `Student::update` returns: the log's own record, with the log's `f64`s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct UpdateMetrics {
    #[serde(serialize_with = "display_float")]
    pub policy_loss: f64,
    #[serde(serialize_with = "display_float")]
    pub value_loss: f64,
    #[serde(serialize_with = "display_float")]
    pub entropy: f64,
    #[serde(serialize_with = "display_float")]
    pub approx_kl: f64,
    #[serde(serialize_with = "display_float")]
    pub clipfrac: f64,
    #[serde(serialize_with = "display_float")]
    pub explained_variance: f64,
    #[serde(serialize_with = "display_float")]
    pub learning_rate: f64,
    // After CleanRL's set, so that files from before these columns keep their column order.
    #[serde(serialize_with = "display_float")]
    pub old_approx_kl: f64,
    #[serde(serialize_with = "display_float")]
    pub grad_norm: f64,
    #[serde(serialize_with = "display_float")]
    pub epochs: f64,
    #[serde(serialize_with = "display_float")]
    pub reward_std: f64,
}

/// One row of `iterations.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterationRow {
    pub iteration: u64,
    /// The iteration's task (thesis schedule); `None` when every environment drew its own
    /// (episode schedule), and then `difficulty` and `fidelity` read `mixed`.
    pub task: Option<usize>,
    pub difficulty: String,
    pub fidelity: String,
    pub steps: u64,
    pub episodes: u64,
    #[serde(serialize_with = "display_float")]
    pub mean_return: f64,
    #[serde(serialize_with = "display_float")]
    pub mean_length: f64,
    #[serde(serialize_with = "display_float")]
    pub success_rate: f64,
    #[serde(serialize_with = "display_float")]
    pub cost_per_step: f64,
    #[serde(serialize_with = "display_float")]
    pub sample_s: f64,
    #[serde(serialize_with = "display_float")]
    pub update_s: f64,
    #[serde(serialize_with = "display_float")]
    pub cum_sample_s: f64,
    #[serde(serialize_with = "display_float")]
    pub cum_update_s: f64,
    #[serde(serialize_with = "display_float")]
    pub cum_train_s: f64,
    pub cum_steps: u64,
    #[serde(serialize_with = "display_float")]
    pub steps_per_s: f64,
    pub update: UpdateMetrics,
    #[serde(serialize_with = "display_floats")]
    pub q: Vec<f64>,
    #[serde(serialize_with = "display_floats")]
    pub p: Vec<f64>,
}

/// One row of `eval.csv`. Its columns, [`EVAL_COLUMNS`], are the field names (tested).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    pub iteration: u64,
    #[serde(serialize_with = "display_float")]
    pub cum_train_s: f64,
    #[serde(serialize_with = "display_float")]
    pub cum_sample_s: f64,
    pub cum_steps: u64,
    pub episodes: u64,
    #[serde(serialize_with = "display_float")]
    pub mean_return: f64,
    #[serde(serialize_with = "display_float")]
    pub std_return: f64,
    #[serde(serialize_with = "display_float")]
    pub mean_frac_tmax: f64,
    #[serde(serialize_with = "display_float")]
    pub success_rate: f64,
    #[serde(serialize_with = "display_float")]
    pub mean_length: f64,
    #[serde(serialize_with = "display_float")]
    pub eval_s: f64,
}

/// One row of `gate.csv`: a periodic evaluation of the task a gated teacher decides by
/// (`Teacher::gate_task`), on its own seed stream, beside the target's in `eval.csv`. Its
/// columns, [`GATE_COLUMNS`], are the field names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GateRow {
    pub iteration: u64,
    pub task: usize,
    /// Decisions trained when it was evaluated.
    pub cum_steps: u64,
    pub episodes: u64,
    #[serde(serialize_with = "display_float")]
    pub success_rate: f64,
    #[serde(serialize_with = "display_float")]
    pub mean_return: f64,
}

/// One row of `task_steps.csv`: an iteration's decisions per task id (columns `steps_<id>`),
/// so that the frames rendered at each fidelity are known where an iteration mixes tasks (the
/// episode schedule), whose `iterations.csv` row says only `mixed`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TaskStepsRow {
    pub iteration: u64,
    pub steps: Vec<u64>,
}

/// The columns of `task_steps.csv` for `n_tasks` tasks.
pub fn task_steps_columns(n_tasks: usize) -> Vec<String> {
    let mut cols = vec!["iteration".to_string()];
    cols.extend((0..n_tasks).map(|i| format!("steps_{i}")));
    cols
}

/// The rows of a `task_steps.csv` (a torn last row dropped).
pub fn read_task_steps(path: &Path) -> Result<Vec<TaskStepsRow>> {
    let bytes = complete_rows(path)?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    let mut out = Vec::new();
    for (k, record) in r.records().enumerate() {
        let record = record.with_context(|| format!("{} row {}", path.display(), k + 1))?;
        let mut fields = record.iter().map(|f| f.parse::<u64>());
        let bad = || anyhow::anyhow!("{} row {}: not whole numbers", path.display(), k + 1);
        let iteration = fields.next().ok_or_else(bad)?.map_err(|_| bad())?;
        let steps = fields
            .collect::<std::result::Result<Vec<u64>, _>>()
            .map_err(|_| bad())?;
        out.push(TaskStepsRow { iteration, steps });
    }
    Ok(out)
}

/// The columns of `gate.csv`, in order.
pub const GATE_COLUMNS: [&str; 6] = [
    "iteration",
    "task",
    "cum_steps",
    "episodes",
    "success_rate",
    "mean_return",
];

/// [`GATE_COLUMNS`] as owned strings (a `CsvSink` header).
pub fn gate_columns() -> Vec<String> {
    GATE_COLUMNS.iter().map(|s| s.to_string()).collect()
}

/// The rows of a `gate.csv`.
pub fn read_gates(path: &Path) -> Result<Vec<GateRow>> {
    read_derived(path)
}

const ITER_FIXED: [&str; 28] = [
    "iteration",
    "task",
    "difficulty",
    "fidelity",
    "steps",
    "episodes",
    "mean_return",
    "mean_length",
    "success_rate",
    "cost_per_step",
    "sample_s",
    "update_s",
    "cum_sample_s",
    "cum_update_s",
    "cum_train_s",
    "cum_steps",
    "steps_per_s",
    "policy_loss",
    "value_loss",
    "entropy",
    "approx_kl",
    "clipfrac",
    "explained_variance",
    "learning_rate",
    "old_approx_kl",
    "grad_norm",
    "epochs",
    "reward_std",
];

/// The documented columns of `eval.csv`, in order.
pub const EVAL_COLUMNS: [&str; 11] = [
    "iteration",
    "cum_train_s",
    "cum_sample_s",
    "cum_steps",
    "episodes",
    "mean_return",
    "std_return",
    "mean_frac_tmax",
    "success_rate",
    "mean_length",
    "eval_s",
];

/// The documented columns of `iterations.csv` for a curriculum of `n_tasks` tasks, in order.
pub fn iteration_columns(n_tasks: usize) -> Vec<String> {
    let mut cols: Vec<String> = ITER_FIXED.iter().map(|s| s.to_string()).collect();
    cols.extend((0..n_tasks).map(|i| format!("q_{i}")));
    cols.extend((0..n_tasks).map(|i| format!("p_{i}")));
    cols
}

impl IterationRow {
    /// By column name (the row is written by its `Serialize` derive). Hand-written because the
    /// csv crate reads a nested struct (`update`) only through `#[serde(flatten)]`, which its
    /// writer cannot serialize, and the `q_*`/`p_*` tail's length comes from the header.
    fn parse(rec: &Record) -> Result<Self> {
        let (q, p) = rec.q_and_p()?;
        Ok(IterationRow {
            iteration: rec.u64("iteration")?,
            task: match rec.str("task")? {
                "" => None,
                _ => Some(rec.u64("task")? as usize),
            },
            difficulty: rec.str("difficulty")?.to_string(),
            fidelity: rec.str("fidelity")?.to_string(),
            steps: rec.u64("steps")?,
            episodes: rec.u64("episodes")?,
            mean_return: rec.f64("mean_return")?,
            mean_length: rec.f64("mean_length")?,
            success_rate: rec.f64("success_rate")?,
            cost_per_step: rec.f64("cost_per_step")?,
            sample_s: rec.f64("sample_s")?,
            update_s: rec.f64("update_s")?,
            cum_sample_s: rec.f64("cum_sample_s")?,
            cum_update_s: rec.f64("cum_update_s")?,
            cum_train_s: rec.f64("cum_train_s")?,
            cum_steps: rec.u64("cum_steps")?,
            steps_per_s: rec.f64("steps_per_s")?,
            update: UpdateMetrics {
                policy_loss: rec.f64("policy_loss")?,
                value_loss: rec.f64("value_loss")?,
                entropy: rec.f64("entropy")?,
                approx_kl: rec.f64("approx_kl")?,
                clipfrac: rec.f64("clipfrac")?,
                explained_variance: rec.f64("explained_variance")?,
                learning_rate: rec.f64("learning_rate")?,
                old_approx_kl: rec.f64_or_nan("old_approx_kl")?,
                grad_norm: rec.f64_or_nan("grad_norm")?,
                epochs: rec.f64_or_nan("epochs")?,
                reward_std: rec.f64_or_nan("reward_std")?,
            },
            q,
            p,
        })
    }
}

/// One row of `teacher.csv`: one observation of the teacher (one task's outcome in one
/// iteration), with the teacher's Q-values and probabilities right after it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TeacherRow {
    pub iteration: u64,
    /// Env steps of the run after this iteration.
    pub cum_steps: u64,
    pub task: usize,
    pub difficulty: String,
    pub fidelity: String,
    /// Episodes of `task` that finished in this iteration (what `mean_return` averages).
    pub episodes: u64,
    #[serde(serialize_with = "display_float")]
    pub mean_return: f64,
    /// The task's sampling cost in this iteration, seconds per step (what the teacher saw).
    #[serde(serialize_with = "display_float")]
    pub cost_per_step: f64,
    #[serde(serialize_with = "display_floats")]
    pub q: Vec<f64>,
    #[serde(serialize_with = "display_floats")]
    pub p: Vec<f64>,
}

const TEACHER_FIXED: [&str; 8] = [
    "iteration",
    "cum_steps",
    "task",
    "difficulty",
    "fidelity",
    "episodes",
    "mean_return",
    "cost_per_step",
];

/// The documented columns of `teacher.csv` for a curriculum of `n_tasks` tasks, in order.
pub fn teacher_columns(n_tasks: usize) -> Vec<String> {
    let mut cols: Vec<String> = TEACHER_FIXED.iter().map(|s| s.to_string()).collect();
    cols.extend((0..n_tasks).map(|i| format!("q_{i}")));
    cols.extend((0..n_tasks).map(|i| format!("p_{i}")));
    cols
}

impl TeacherRow {
    /// By column name, as [`IterationRow::parse`] (the `q_*`/`p_*` tail).
    fn parse(rec: &Record) -> Result<Self> {
        let (q, p) = rec.q_and_p()?;
        Ok(TeacherRow {
            iteration: rec.u64("iteration")?,
            cum_steps: rec.u64("cum_steps")?,
            task: rec.u64("task")? as usize,
            difficulty: rec.str("difficulty")?.to_string(),
            fidelity: rec.str("fidelity")?.to_string(),
            episodes: rec.u64("episodes")?,
            mean_return: rec.f64("mean_return")?,
            cost_per_step: rec.f64("cost_per_step")?,
            q,
            p,
        })
    }
}

/// One parsed CSV line with its header, for typed access by column name.
struct Record<'a> {
    header: &'a [String],
    fields: &'a csv::StringRecord,
    line: u64,
}

impl Record<'_> {
    fn str(&self, col: &str) -> Result<&str> {
        let i = self
            .header
            .iter()
            .position(|h| h == col)
            .ok_or_else(|| anyhow!("missing column {col}"))?;
        self.fields
            .get(i)
            .ok_or_else(|| anyhow!("line {}: missing field {col}", self.line))
    }
    fn f64(&self, col: &str) -> Result<f64> {
        let s = self.str(col)?;
        s.parse()
            .with_context(|| format!("line {}: column {col} is not a number ({s:?})", self.line))
    }
    /// A column that files written before it existed lack: `NaN` there.
    fn f64_or_nan(&self, col: &str) -> Result<f64> {
        if self.header.iter().any(|h| h == col) {
            self.f64(col)
        } else {
            Ok(f64::NAN)
        }
    }
    /// The per-task tail `q_0 … q_{n−1}, p_0 … p_{n−1}`.
    fn q_and_p(&self) -> Result<(Vec<f64>, Vec<f64>)> {
        let n = self.header.iter().filter(|h| h.starts_with("q_")).count();
        let column = |prefix: &str| -> Result<Vec<f64>> {
            (0..n).map(|i| self.f64(&format!("{prefix}_{i}"))).collect()
        };
        Ok((column("q")?, column("p")?))
    }
    fn u64(&self, col: &str) -> Result<u64> {
        let s = self.str(col)?;
        s.parse().with_context(|| {
            format!(
                "line {}: column {col} is not a whole number ({s:?})",
                self.line
            )
        })
    }
}

fn read_rows<T>(
    path: &Path,
    parse: impl Fn(&Record) -> Result<T>,
) -> Result<(Vec<String>, Vec<T>)> {
    let bytes = complete_rows(path)?;
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let header: Vec<String> = reader
        .headers()
        .with_context(|| format!("while reading the header of {}", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for (k, rec) in reader.records().enumerate() {
        let rec = rec.with_context(|| format!("while reading {}", path.display()))?;
        let r = Record {
            header: &header,
            fields: &rec,
            line: k as u64 + 2,
        };
        rows.push(parse(&r).with_context(|| format!("in {}", path.display()))?);
    }
    Ok((header, rows))
}

/// Reads `iterations.csv`.
pub fn read_iterations(path: &Path) -> Result<Vec<IterationRow>> {
    Ok(read_iterations_and_header(path)?.1)
}

/// Reads `iterations.csv` and its header (its layout: [`CsvSink::create_in_layout`]).
pub fn read_iterations_and_header(path: &Path) -> Result<(Vec<String>, Vec<IterationRow>)> {
    read_rows(path, IterationRow::parse)
}

/// Reads `teacher.csv`.
pub fn read_teacher(path: &Path) -> Result<Vec<TeacherRow>> {
    Ok(read_rows(path, TeacherRow::parse)?.1)
}

/// Reads `eval.csv`.
pub fn read_evals(path: &Path) -> Result<Vec<EvalRow>> {
    read_derived(path)
}

/// Writes `rows` whole (atomically) as a CSV file whose columns are `T`'s field names, the
/// header written with the first row (no rows: an empty file).
pub fn write_derived<T: serde::Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)?;
    }
    let bytes = w
        .into_inner()
        .with_context(|| format!("while encoding {}", path.display()))?;
    write_atomic(path, &bytes)
}

/// Reads a CSV file whose columns are `T`'s field names (by name, through its derive).
pub fn read_derived<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let bytes = complete_rows(path)?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    r.deserialize()
        .collect::<Result<Vec<T>, _>>()
        .with_context(|| format!("while reading {}", path.display()))
}

/// An append-only CSV file. Each row is handed to the OS whole as it is written, so a killed
/// run keeps what it logged; [`CsvSink::sync`] makes the rows durable, so that a lost host
/// keeps them too (the run syncs before every checkpoint: the ordering invariant in this
/// module's doc).
pub struct CsvSink {
    /// Encodes one row at a time into `encoded`; the csv crate checks that every row has as
    /// many fields as the header.
    encoder: csv::Writer<SharedBuf>,
    encoded: SharedBuf,
    file: AppendFile,
    /// For a file in an older layout ([`file_layout`]): the indices of today's fields that it
    /// has, in its order; `None` when it has today's columns.
    keep: Option<Vec<usize>>,
}

/// Columns that `iterations.csv` files written before them lack. Such a file is read with
/// `NaN` in them, and resumed and re-costed in its own columns, so that a run directory never
/// mixes two layouts and a re-costed copy of a committed run has that run's columns.
const ITER_LATER: [&str; 4] = ["old_approx_kl", "grad_norm", "epochs", "reward_std"];

/// The columns rows are written in to a file whose header line is `first`, given today's
/// `columns`: `None` when they match exactly, the indices of the older layout's columns (today's
/// without [`ITER_LATER`]) when they match that; an error otherwise.
fn file_layout(first: &str, columns: &[String]) -> Result<Option<Vec<usize>>> {
    let first = first.trim_end_matches('\n');
    if first == columns.join(",") {
        return Ok(None);
    }
    let older: Vec<usize> = (0..columns.len())
        .filter(|&i| !ITER_LATER.contains(&columns[i].as_str()))
        .collect();
    let older_header: Vec<&str> = older.iter().map(|&i| columns[i].as_str()).collect();
    if older.len() < columns.len() && first == older_header.join(",") {
        return Ok(Some(older));
    }
    bail!("has an unexpected header")
}

/// The bytes the encoder wrote, shared with it (the csv writer owns its output and lends it
/// back only by shared reference).
#[derive(Clone, Default)]
struct SharedBuf(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl std::io::Write for SharedBuf {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// An encoder of rows through their `Serialize` derives, and its output; the header is written
/// apart (its per-task tail cannot come from field names).
fn row_encoder() -> (csv::Writer<SharedBuf>, SharedBuf) {
    let out = SharedBuf::default();
    let encoder = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(out.clone());
    (encoder, out)
}

/// The bytes `encoder` has encoded into `out` since the last call.
fn take_encoded(encoder: &mut csv::Writer<SharedBuf>, out: &SharedBuf) -> Result<Vec<u8>> {
    encoder.flush()?;
    Ok(std::mem::take(
        &mut *out.0.lock().unwrap_or_else(|e| e.into_inner()),
    ))
}

impl CsvSink {
    /// Creates the file with its header (replacing any old one), durably.
    pub fn create(path: &Path, header: &[String]) -> Result<Self> {
        Self::create_in_layout(path, header, header)
    }

    /// [`CsvSink::create`] in the layout of an existing file whose header is `layout`: today's
    /// `columns`, or an older layout of them (`file_layout`); what a re-costed copy is written in.
    pub fn create_in_layout(path: &Path, columns: &[String], layout: &[String]) -> Result<Self> {
        let keep = file_layout(&layout.join(","), columns)
            .with_context(|| format!("while creating {}", path.display()))?;
        let (mut encoder, encoded) = row_encoder();
        encoder.write_record(layout)?;
        let first = take_encoded(&mut encoder, &encoded)?;
        Ok(CsvSink {
            file: AppendFile::create(path, &first)?,
            encoder,
            encoded,
            keep,
        })
    }

    /// Reopens an existing file for a resumed run: rows whose `iteration` is greater than
    /// `keep_through` are dropped first (atomically), so no row is ever duplicated, and so is a
    /// torn last row (a kill or a power loss in the middle of an append). A damaged row before
    /// the last one is an error: that is not what an interrupted append leaves.
    pub fn resume(path: &Path, header: &[String], keep_through: u64) -> Result<Self> {
        let text = std::fs::read(path)
            .with_context(|| format!("while reading {} to resume", path.display()))?;
        let text = String::from_utf8_lossy(&text);
        let first = text.split_inclusive('\n').next().unwrap_or_default();
        let keep = file_layout(first, header)
            .map_err(|e| anyhow!("{} {e}; cannot resume into it", path.display()))?;
        let n_fields = keep.as_ref().map_or(header.len(), Vec::len);
        let kept = rows_through(&text, n_fields, keep_through)
            .map_err(|e| anyhow!("{} {e}; cannot resume into it", path.display()))?;
        write_atomic(path, kept.as_bytes())?;
        let (mut encoder, encoded) = row_encoder();
        // The field count the encoder checks rows against comes from the first record it
        // encodes: the header (already in the file).
        encoder.write_record(first.trim_end_matches('\n').split(','))?;
        take_encoded(&mut encoder, &encoded)?;
        Ok(CsvSink {
            file: AppendFile::open(path)?,
            encoder,
            encoded,
            keep,
        })
    }

    fn write(&mut self, row: &impl Serialize) -> Result<()> {
        match &self.keep {
            None => self.encoder.serialize(row)?,
            Some(keep) => {
                let fields = encode_fields(row)?;
                self.encoder
                    .write_record(keep.iter().map(|&i| fields.get(i).unwrap_or_default()))?
            }
        }
        let bytes = take_encoded(&mut self.encoder, &self.encoded)?;
        self.file.append(&bytes)
    }

    pub fn write_iteration(&mut self, row: &IterationRow) -> Result<()> {
        self.write(row)
    }

    pub fn write_eval(&mut self, row: &EvalRow) -> Result<()> {
        self.write(row)
    }

    pub fn write_teacher(&mut self, row: &TeacherRow) -> Result<()> {
        self.write(row)
    }

    pub fn write_gate(&mut self, row: &GateRow) -> Result<()> {
        self.write(row)
    }

    pub fn write_task_steps(&mut self, row: &TaskStepsRow) -> Result<()> {
        self.write(row)
    }

    /// Makes every row written so far durable (fsync).
    pub fn sync(&mut self) -> Result<()> {
        self.file.sync()
    }
}

/// `iterations.csv` text in the older layout (without `ITER_LATER`): what a run directory
/// from before those columns holds, resumed or re-costed, to compare with a fresh run's (the
/// tests of older run directories use it).
pub fn without_later_columns(text: &str) -> String {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let keep: Vec<usize> = (0..rows.first().map_or(0, csv::StringRecord::len))
        .filter(|&i| !ITER_LATER.contains(&&rows[0][i]))
        .collect();
    let mut out = csv::Writer::from_writer(Vec::new());
    for r in &rows {
        out.write_record(keep.iter().map(|&i| &r[i])).unwrap();
    }
    String::from_utf8(out.into_inner().unwrap()).unwrap()
}

/// A row's fields as its `Serialize` derive writes them (the file's float format).
fn encode_fields(row: &impl Serialize) -> Result<csv::StringRecord> {
    let (mut encoder, encoded) = row_encoder();
    encoder.serialize(row)?;
    let bytes = take_encoded(&mut encoder, &encoded)?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(bytes.as_slice());
    Ok(reader
        .records()
        .next()
        .context("a row encodes to nothing")??)
}

/// The header and the rows of `text` (a file of `n_fields` columns, its header checked) whose
/// iteration is at most `keep_through`, without a torn last row.
fn rows_through(text: &str, n_fields: usize, keep_through: u64) -> Result<String> {
    let mut lines = text.split_inclusive('\n');
    let first = lines.next().unwrap_or_default();
    let mut kept = String::from(first);
    let rows: Vec<&str> = lines.collect();
    for (k, line) in rows.iter().enumerate() {
        match row_iteration(line, n_fields) {
            Some(i) if i <= keep_through => kept.push_str(line),
            Some(_) => {}
            // The append a kill or a power loss interrupted (or one past the checkpoint).
            None if k + 1 == rows.len() => {}
            None => bail!(
                "is damaged: line {} is not a whole row ({line:?}) and not the last line",
                k + 2
            ),
        }
    }
    Ok(kept)
}

/// The iteration of a whole row (`n` fields, ending in its newline), else `None`.
fn row_iteration(line: &str, n: usize) -> Option<u64> {
    if !line.ends_with('\n') {
        return None;
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    let rec = reader.records().next()?.ok()?;
    if rec.len() != n {
        return None;
    }
    rec.get(0)?.parse().ok()
}

/// A CSV file's bytes without a torn last row. The row a writer is appending right now, or one
/// a kill interrupted, ends without its newline: `ficl report` on a run being written (or
/// killed) reads the rows before it instead of failing on it.
fn complete_rows(path: &Path) -> Result<Vec<u8>> {
    let mut bytes =
        std::fs::read(path).with_context(|| format!("while opening {}", path.display()))?;
    if !bytes.ends_with(b"\n") {
        if let Some(last_newline) = bytes.iter().rposition(|&b| b == b'\n') {
            bytes.truncate(last_newline + 1);
        }
    }
    Ok(bytes)
}

/// One row of `generalisation.csv` (written by `ficl eval`): a checkpoint on one task.
/// Columns are the field names, in order (serde).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenRow {
    pub checkpoint: String,
    pub task: usize,
    pub difficulty: String,
    pub fidelity: String,
    pub episodes: u64,
    #[serde(serialize_with = "display_float")]
    pub mean_return: f64,
    #[serde(serialize_with = "display_float")]
    pub std_return: f64,
    #[serde(serialize_with = "display_float")]
    pub mean_frac_tmax: f64,
    #[serde(serialize_with = "display_float")]
    pub success_rate: f64,
}

/// Writes `generalisation.csv` whole (atomically). The header is the field names, written with
/// the first row (no rows: an empty file).
pub fn write_generalisation(path: &Path, rows: &[GenRow]) -> Result<()> {
    write_derived(path, rows)
}

/// Reads `generalisation.csv`.
pub fn read_generalisation(path: &Path) -> Result<Vec<GenRow>> {
    read_derived(path)
}

/// One row of `vision.csv` (docs/method.md §8.5): a checkpoint on the target task with the camera `on`
/// or `blank`. Columns are the field names, in order (serde).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VisionRow {
    pub checkpoint: String,
    pub camera: String,
    pub episodes: u64,
    pub mean_return: f64,
    pub std_return: f64,
    pub mean_frac_tmax: f64,
    pub success_rate: f64,
}

/// Writes `vision.csv` (atomically).
pub fn write_vision(path: &Path, rows: &[VisionRow]) -> Result<()> {
    write_derived(path, rows)
}

/// Reads `vision.csv`.
pub fn read_vision(path: &Path) -> Result<Vec<VisionRow>> {
    read_derived(path)
}

/// `eval.csv`'s header as owned strings.
pub fn eval_columns() -> Vec<String> {
    EVAL_COLUMNS.iter().map(|s| s.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::iter_row;

    #[test]
    fn iteration_rows_round_trip_with_documented_columns() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("iterations.csv");
        let mut sink = CsvSink::create(&p, &iteration_columns(3)).unwrap();
        let rows: Vec<_> = (1..=3).map(|i| iter_row(i, 1, 3)).collect();
        for r in &rows {
            sink.write_iteration(r).unwrap();
        }
        drop(sink);
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("iteration,task,difficulty,fidelity,steps,episodes,mean_return,"));
        assert!(text
            .lines()
            .next()
            .unwrap()
            .ends_with(",q_0,q_1,q_2,p_0,p_1,p_2"));
        assert_eq!(read_iterations(&p).unwrap(), rows);
        // A mixed iteration (episode schedule) has no task id.
        let mixed = IterationRow {
            task: None,
            difficulty: "mixed".into(),
            fidelity: "mixed".into(),
            ..iter_row(4, 0, 3)
        };
        let mut sink = CsvSink::resume(&p, &iteration_columns(3), 3).unwrap();
        sink.write_iteration(&mixed).unwrap();
        drop(sink);
        assert!(std::fs::read_to_string(&p)
            .unwrap()
            .contains("\n4,,mixed,mixed,"));
        assert_eq!(read_iterations(&p).unwrap()[3], mixed);
    }

    #[test]
    fn teacher_rows_round_trip_with_documented_columns() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("teacher.csv");
        let mut sink = CsvSink::create(&p, &teacher_columns(2)).unwrap();
        let row = TeacherRow {
            iteration: 3,
            cum_steps: 4096,
            task: 1,
            difficulty: "far".into(),
            fidelity: "LF1".into(),
            episodes: 2,
            mean_return: 0.125,
            cost_per_step: 0.0002,
            q: vec![0.5, -1.0],
            p: vec![0.25, 0.75],
        };
        sink.write_teacher(&row).unwrap();
        drop(sink);
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(
            text,
            "iteration,cum_steps,task,difficulty,fidelity,episodes,mean_return,cost_per_step,q_0,q_1,p_0,p_1\n\
             3,4096,1,far,LF1,2,0.125,0.0002,0.5,-1,0.25,0.75\n"
        );
        assert_eq!(read_teacher(&p).unwrap(), vec![row]);
    }

    #[test]
    fn eval_columns_are_the_eval_rows_field_names() {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(EvalRow {
            iteration: 0,
            cum_train_s: 0.0,
            cum_sample_s: 0.0,
            cum_steps: 0,
            episodes: 0,
            mean_return: 0.0,
            std_return: 0.0,
            mean_frac_tmax: 0.0,
            success_rate: 0.0,
            mean_length: 0.0,
            eval_s: 0.0,
        })
        .unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(text.lines().next().unwrap(), EVAL_COLUMNS.join(","));
    }

    #[test]
    fn generalisation_rows_keep_displayed_floats_and_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("generalisation.csv");
        let rows = vec![GenRow {
            checkpoint: "best".into(),
            task: 3,
            difficulty: "far".into(),
            fidelity: "LF1".into(),
            episodes: 8,
            mean_return: 1.0,
            std_return: 0.0002,
            mean_frac_tmax: 0.1 + 0.2,
            success_rate: -0.0,
        }];
        write_generalisation(&p, &rows).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "checkpoint,task,difficulty,fidelity,episodes,mean_return,std_return,mean_frac_tmax,success_rate\n\
             best,3,far,LF1,8,1,0.0002,0.30000000000000004,-0\n"
        );
        assert_eq!(read_generalisation(&p).unwrap(), rows);
    }

    #[test]
    fn resume_truncates_rows_past_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("eval.csv");
        let mut sink = CsvSink::create(&p, &eval_columns()).unwrap();
        let row = |i: u64| EvalRow {
            iteration: i,
            cum_train_s: i as f64,
            cum_sample_s: 0.5 * i as f64,
            cum_steps: 10 * i,
            episodes: 4,
            mean_return: 0.1 * i as f64,
            std_return: 0.0,
            mean_frac_tmax: 1.0,
            success_rate: 0.0,
            mean_length: 10.0,
            eval_s: 0.01,
        };
        for i in [0, 5, 10, 15] {
            sink.write_eval(&row(i)).unwrap();
        }
        drop(sink);
        let mut sink = CsvSink::resume(&p, &eval_columns(), 10).unwrap();
        sink.write_eval(&row(20)).unwrap();
        drop(sink);
        let its: Vec<u64> = read_evals(&p)
            .unwrap()
            .iter()
            .map(|r| r.iteration)
            .collect();
        assert_eq!(its, vec![0, 5, 10, 20]);
        let err = CsvSink::resume(&p, &iteration_columns(2), 10)
            .err()
            .unwrap();
        assert!(err.to_string().contains("unexpected header"));
    }

    #[test]
    fn a_file_without_the_later_columns_is_read_resumed_and_copied_in_its_own_layout() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("iterations.csv");
        let today = iteration_columns(2);
        let older: Vec<String> = today
            .iter()
            .filter(|c| !ITER_LATER.contains(&c.as_str()))
            .cloned()
            .collect();
        assert_eq!(older.len() + ITER_LATER.len(), today.len());
        let row = |i| IterationRow {
            update: UpdateMetrics {
                grad_norm: 0.5,
                ..iter_row(i, 1, 2).update
            },
            ..iter_row(i, 1, 2)
        };
        let mut sink = CsvSink::create_in_layout(&p, &today, &older).unwrap();
        sink.write_iteration(&row(1)).unwrap();
        drop(sink);
        let mut sink = CsvSink::resume(&p, &today, 1).unwrap();
        sink.write_iteration(&row(2)).unwrap();
        drop(sink);
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], older.join(","));
        assert!(lines[1..]
            .iter()
            .all(|l| l.split(',').count() == older.len()));
        let (header, rows) = read_iterations_and_header(&p).unwrap();
        assert_eq!(header, older);
        assert_eq!(rows.len(), 2);
        assert!(rows[1].update.grad_norm.is_nan() && rows[1].update.epochs.is_nan());
        assert_eq!(rows[1].update.policy_loss, -0.01);
        assert_eq!(rows[1].q, vec![0.25; 2]);
        // Today's layout keeps them.
        let q = dir.path().join("today.csv");
        let mut sink = CsvSink::create(&q, &today).unwrap();
        sink.write_iteration(&row(1)).unwrap();
        drop(sink);
        assert_eq!(read_iterations(&q).unwrap()[0].update.grad_norm, 0.5);
        let shuffled = [&older[1..], &older[..1]].concat();
        assert!(CsvSink::create_in_layout(&q, &today, &shuffled).is_err());
    }

    #[test]
    fn a_torn_last_row_is_skipped_by_readers_and_dropped_by_resume() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("iterations.csv");
        let mut sink = CsvSink::create(&p, &iteration_columns(2)).unwrap();
        for i in 1..=3 {
            sink.write_iteration(&iter_row(i, 1, 2)).unwrap();
        }
        drop(sink);
        let whole = std::fs::read_to_string(&p).unwrap();
        // Every cut inside the last row: a kill in the middle of its append.
        let last_start = whole[..whole.len() - 1].rfind('\n').unwrap() + 1;
        for cut in last_start + 1..whole.len() {
            std::fs::write(&p, &whole[..cut]).unwrap();
            let rows = read_iterations(&p).unwrap();
            assert_eq!(rows.len(), 2, "cut at {cut}: the reader skips the torn row");
            let sink = CsvSink::resume(&p, &iteration_columns(2), 2).unwrap();
            drop(sink);
            assert_eq!(std::fs::read_to_string(&p).unwrap(), whole[..last_start]);
        }
        // A torn row that is not the last line is damage, not an interrupted append.
        let damaged = whole.replacen(",near,", ",ne\n", 1);
        std::fs::write(&p, &damaged).unwrap();
        let err = CsvSink::resume(&p, &iteration_columns(2), 3).err().unwrap();
        assert!(err.to_string().contains("is damaged: line 2"), "{err}");
    }
}

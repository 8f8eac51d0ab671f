//! Test-only fault injection: kills, simulated power losses, a full disk and a NaN at chosen
//! points of a run, so that the tests can show that nothing is lost whatever happens.
//!
//! Off unless the environment variable `FICL_FAULT` is set (it is read once per process; no
//! run outside the tests sets it), and then every hook below is a single relaxed load. Its value
//! is a comma-separated list of:
//!
//! | item | effect |
//! | --- | --- |
//! | `trace` | print every write point to stderr as `ficl-fault: point <n> <name> <file>` |
//! | `kill@N` | SIGKILL this process at write point `N` (1-based, counting every point) |
//! | `powerloss@N` | at point `N`, drop every byte not yet fsynced (appends past each file's last fsync, temp files not yet renamed), then SIGKILL |
//! | `enospc@N`, `enospc@NAME#K` | from point `N` (or from the `K`-th point named `NAME`) on, every write fails with ENOSPC: the disk stays full until the process ends |
//! | `nan@I` | the `I`-th PPO update of this process's student (counting its checkpointed updates) sees a NaN reward |
//!
//! The write points ([`Point`]) are the durable layer's (`durable`): before a CSV row is
//! appended, halfway through it, before the logs are fsynced, halfway through a temp file,
//! after the temp file is fsynced and after its rename. A kill at `csv.half` leaves a
//! half-written last row; at `atomic.half` a half-written temp file beside the old checkpoint.
//!
//! The power-loss simulation drops data, not directory operations: a rename made but not yet
//! made durable by the directory fsync that follows it is kept (the window between the two is
//! one point, `atomic.renamed`).
//!
//! What this module does not do: it never changes a run that does not set `FICL_FAULT`.

use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

/// A place where the durable layer is about to write, or has just written, something.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Point {
    /// Before a CSV row is appended.
    CsvBefore,
    /// Half of a CSV row's bytes are in the file (handed to the OS, not fsynced).
    CsvHalf,
    /// Before the run's logs are fsynced (ahead of every checkpoint).
    Sync,
    /// Half of an atomic write's temp file is written.
    AtomicHalf,
    /// The temp file is complete and fsynced, not yet renamed.
    AtomicSynced,
    /// The temp file was renamed over the target; the directory is not yet fsynced.
    AtomicRenamed,
}

impl Point {
    /// The point's name in `FICL_FAULT` and in traces.
    pub fn name(self) -> &'static str {
        match self {
            Point::CsvBefore => "csv.before",
            Point::CsvHalf => "csv.half",
            Point::Sync => "sync",
            Point::AtomicHalf => "atomic.half",
            Point::AtomicSynced => "atomic.synced",
            Point::AtomicRenamed => "atomic.renamed",
        }
    }
}

/// What `FICL_FAULT` asks for.
#[derive(Debug, Default, PartialEq)]
struct Plan {
    trace: bool,
    kill_at: Option<u64>,
    powerloss_at: Option<u64>,
    /// `(point name or None for any point, occurrence)`.
    enospc: Option<(Option<String>, u64)>,
    nan_at_update: Option<u64>,
}

fn parse(spec: &str) -> Result<Plan, String> {
    let mut plan = Plan::default();
    let number = |item: &str, s: &str| -> Result<u64, String> {
        s.parse::<u64>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| format!("FICL_FAULT item {item:?}: {s:?} is not a count ≥ 1"))
    };
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match item.split_once('@') {
            None if item == "trace" => plan.trace = true,
            Some(("kill", n)) => plan.kill_at = Some(number(item, n)?),
            Some(("powerloss", n)) => plan.powerloss_at = Some(number(item, n)?),
            Some(("nan", n)) => plan.nan_at_update = Some(number(item, n)?),
            Some(("enospc", at)) => {
                plan.enospc = Some(match at.split_once('#') {
                    Some((name, k)) => (Some(name.to_string()), number(item, k)?),
                    None => (None, number(item, at)?),
                })
            }
            _ => {
                return Err(format!(
                    "FICL_FAULT item {item:?} is not one of trace, kill@N, powerloss@N, enospc@N, enospc@NAME#K, nan@I"
                ))
            }
        }
    }
    Ok(plan)
}

/// The process's plan; `None` when `FICL_FAULT` is unset (every run outside the tests).
fn plan() -> Option<&'static Plan> {
    static PLAN: OnceLock<Option<Plan>> = OnceLock::new();
    PLAN.get_or_init(|| {
        let spec = std::env::var("FICL_FAULT").ok()?;
        match parse(&spec) {
            Ok(p) => Some(p),
            Err(e) => {
                // A test that misspells its fault must not pass by injecting nothing.
                eprintln!("error: {e}");
                std::process::exit(2);
            }
        }
    })
    .as_ref()
}

static POINTS: AtomicU64 = AtomicU64::new(0);
static DISK_FULL: AtomicBool = AtomicBool::new(false);
/// Per point name, how often it was reached (for `enospc@NAME#K`).
static NAMED: Mutex<Vec<(&'static str, u64)>> = Mutex::new(Vec::new());
/// Files written by appends: `(path, bytes fsynced so far)`, for the power-loss simulation.
static SYNCED: Mutex<Vec<(PathBuf, u64)>> = Mutex::new(Vec::new());
/// Temp files of atomic writes in progress.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn disk_full() -> io::Error {
    io::Error::from_raw_os_error(libc::ENOSPC)
}

/// Called by the durable layer at each write point: counts it and injects what the plan asks
/// for there. `Err` is the injected full disk.
pub fn point(p: Point, file: &Path) -> io::Result<()> {
    let Some(plan) = plan() else { return Ok(()) };
    let n = POINTS.fetch_add(1, Ordering::SeqCst) + 1;
    if plan.trace {
        eprintln!("ficl-fault: point {n} {} {}", p.name(), file.display());
    }
    if plan.kill_at == Some(n) {
        eprintln!(
            "ficl-fault: SIGKILL at point {n} ({} {})",
            p.name(),
            file.display()
        );
        kill_self();
    }
    if plan.powerloss_at == Some(n) {
        eprintln!(
            "ficl-fault: power loss at point {n} ({} {})",
            p.name(),
            file.display()
        );
        drop_unsynced();
        kill_self();
    }
    if let Some((name, k)) = &plan.enospc {
        let reached = match name {
            None => n >= *k,
            Some(name) => {
                let mut named = NAMED.lock().unwrap_or_else(|e| e.into_inner());
                let count = match named.iter_mut().find(|(m, _)| *m == p.name()) {
                    Some((_, c)) => {
                        *c += 1;
                        *c
                    }
                    None => {
                        named.push((p.name(), 1));
                        1
                    }
                };
                name == p.name() && count >= *k
            }
        };
        if reached && !DISK_FULL.swap(true, Ordering::SeqCst) {
            eprintln!(
                "ficl-fault: disk full from point {n} ({} {})",
                p.name(),
                file.display()
            );
        }
    }
    if DISK_FULL.load(Ordering::SeqCst) {
        return Err(disk_full());
    }
    Ok(())
}

/// Whether the process's `update`-th PPO update gets a NaN reward (`nan@I`).
pub fn nan_at_update(update: u64) -> bool {
    plan().is_some_and(|p| p.nan_at_update == Some(update))
}

/// Records that `path` (an append-only file) has `len` bytes fsynced.
pub fn synced(path: &Path, len: u64) {
    if plan().is_none() {
        return;
    }
    let mut s = SYNCED.lock().unwrap_or_else(|e| e.into_inner());
    match s.iter_mut().find(|(p, _)| p == path) {
        Some((_, l)) => *l = len,
        None => s.push((path.to_path_buf(), len)),
    }
}

/// Records that the temp file `path` is being written (`done = false`) or was renamed.
pub fn pending(path: &Path, done: bool) {
    if plan().is_none() {
        return;
    }
    let mut v = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    v.retain(|p| p != path);
    if !done {
        v.push(path.to_path_buf());
    }
}

/// The power loss: every append past its file's last fsync is cut off, and temp files not yet
/// renamed vanish. (Checkpoints are renamed only after their fsync, so they are whole or old.)
fn drop_unsynced() {
    for (path, len) in SYNCED.lock().unwrap_or_else(|e| e.into_inner()).iter() {
        if let Ok(f) = std::fs::OpenOptions::new().write(true).open(path) {
            let _ = f.set_len(*len);
            let _ = f.sync_all();
        }
    }
    for tmp in PENDING.lock().unwrap_or_else(|e| e.into_inner()).iter() {
        let _ = std::fs::remove_file(tmp);
    }
}

fn kill_self() -> ! {
    // SIGKILL, as the OOM killer or `kill -9` sends it: no destructor, no flush, no handler.
    // SAFETY: kill(2) on our own PID with a valid signal number has no memory effects.
    unsafe {
        libc::kill(libc::getpid(), libc::SIGKILL);
    }
    std::process::abort()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_parse_and_bad_items_are_named() {
        let p = parse("trace, kill@7,enospc@csv.half#3,nan@2").unwrap();
        assert_eq!(
            p,
            Plan {
                trace: true,
                kill_at: Some(7),
                powerloss_at: None,
                enospc: Some((Some("csv.half".into()), 3)),
                nan_at_update: Some(2),
            }
        );
        assert_eq!(parse("enospc@5").unwrap().enospc, Some((None, 5)));
        assert_eq!(parse("").unwrap(), Plan::default());
        let e = parse("kill@0").unwrap_err();
        assert!(e.contains("\"0\" is not a count"), "{e}");
        let e = parse("explode@3").unwrap_err();
        assert!(e.contains("explode@3"), "{e}");
    }

    #[test]
    fn without_the_variable_every_hook_is_a_no_op() {
        // The unit tests never set FICL_FAULT (the binary's tests set it on child processes).
        assert!(std::env::var_os("FICL_FAULT").is_none());
        assert!(point(Point::Sync, Path::new("x")).is_ok());
        assert!(!nan_at_update(1));
    }
}

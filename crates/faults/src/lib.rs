//! ficl-faults: the reliability tests' fault injector. [`install_from_env`] reads `FICL_FAULT`
//! and installs, through the run directory's `write_hooks` seam (ficl-run-dir), hooks that kill
//! the process, simulate a power loss, fill the disk or poison an update at the write points it
//! names; the `ficl-faulty` binary is the `ficl` command line after that call. Nothing of this
//! is in the `ficl` binary users run (the crate is a test harness, never a dependency of the
//! cli).
//!
//! `FICL_FAULT` is a comma-separated list of:
//!
//! | item | effect |
//! | --- | --- |
//! | `trace` | print every write point to stderr as `ficl-fault: point <n> <name> <file>` |
//! | `kill@N` | SIGKILL this process at write point `N` (1-based, counting every point) |
//! | `powerloss@N` | at point `N`, drop every byte not yet fsynced (appends past each file's last fsync, temp files not yet renamed), then SIGKILL |
//! | `enospc@N`, `enospc@NAME#K` | from point `N` (or from the `K`-th point named `NAME`) on, every write fails with ENOSPC: the disk stays full until the process ends |
//! | `nan@I` | the `I`-th PPO update of this process's student (counting its checkpointed updates) sees a NaN reward |
//!
//! The write points (`write_hooks::Point`) are the durable layer's: before a CSV row is
//! appended, halfway through it, before the logs are fsynced, halfway through a temp file,
//! after the temp file is fsynced and after its rename. A kill at `csv.half` leaves a
//! half-written last row; at `atomic.half` a half-written temp file beside the old checkpoint.
//!
//! The power-loss simulation drops data, not directory operations: a rename made but not yet
//! made durable by the directory fsync that follows it is kept (the window between the two is
//! one point, `atomic.renamed`).

use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

use ficl_run_dir::write_hooks::{self, Point, WriteHooks};

/// What `FICL_FAULT` asks for.
#[derive(Debug, Default, PartialEq)]
pub struct Plan {
    trace: bool,
    kill_at: Option<u64>,
    powerloss_at: Option<u64>,
    /// `(point name or None for any point, occurrence)`.
    enospc: Option<(Option<String>, u64)>,
    nan_at_update: Option<u64>,
}

/// Parses a `FICL_FAULT` value; the error names the item that is not one of the table's.
pub fn parse(spec: &str) -> Result<Plan, String> {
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

/// Installs the hooks `FICL_FAULT` asks for, if it is set; a value that does not parse exits
/// with status 2 (a test that misspells its fault must not pass by injecting nothing).
pub fn install_from_env() {
    let Ok(spec) = std::env::var("FICL_FAULT") else {
        return;
    };
    let plan = match parse(&spec) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let injector: &'static Injector = Box::leak(Box::new(Injector::new(plan)));
    assert!(write_hooks::install(injector), "hooks installed twice");
}

/// The hooks of one plan, with what they have counted so far.
struct Injector {
    plan: Plan,
    points: AtomicU64,
    disk_full: AtomicBool,
    /// Per point name, how often it was reached (for `enospc@NAME#K`).
    named: Mutex<Vec<(&'static str, u64)>>,
    /// Files written by appends: `(path, bytes fsynced so far)`, for the power-loss simulation.
    synced: Mutex<Vec<(PathBuf, u64)>>,
    /// Temp files of atomic writes in progress.
    pending: Mutex<Vec<PathBuf>>,
}

impl Injector {
    fn new(plan: Plan) -> Self {
        Injector {
            plan,
            points: AtomicU64::new(0),
            disk_full: AtomicBool::new(false),
            named: Mutex::new(Vec::new()),
            synced: Mutex::new(Vec::new()),
            pending: Mutex::new(Vec::new()),
        }
    }

    /// The power loss: every append past its file's last fsync is cut off, and temp files not
    /// yet renamed vanish. (Checkpoints are renamed only after their fsync, so they are whole
    /// or old.)
    fn drop_unsynced(&self) {
        for (path, len) in self.synced.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            if let Ok(f) = std::fs::OpenOptions::new().write(true).open(path) {
                let _ = f.set_len(*len);
                let _ = f.sync_all();
            }
        }
        for tmp in self
            .pending
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .iter()
        {
            let _ = std::fs::remove_file(tmp);
        }
    }

    /// How often the point named `name` has been reached, this time included.
    fn count_named(&self, name: &'static str) -> u64 {
        let mut named = self.named.lock().unwrap_or_else(|e| e.into_inner());
        match named.iter_mut().find(|(m, _)| *m == name) {
            Some((_, c)) => {
                *c += 1;
                *c
            }
            None => {
                named.push((name, 1));
                1
            }
        }
    }
}

impl WriteHooks for Injector {
    fn point(&self, p: Point, file: &Path) -> io::Result<()> {
        let plan = &self.plan;
        let n = self.points.fetch_add(1, Ordering::SeqCst) + 1;
        let named_count = self.count_named(p.name());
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
            self.drop_unsynced();
            kill_self();
        }
        if let Some((name, k)) = &plan.enospc {
            let reached = match name {
                None => n >= *k,
                Some(name) => name == p.name() && named_count >= *k,
            };
            if reached && !self.disk_full.swap(true, Ordering::SeqCst) {
                eprintln!(
                    "ficl-fault: disk full from point {n} ({} {})",
                    p.name(),
                    file.display()
                );
            }
        }
        if self.disk_full.load(Ordering::SeqCst) {
            return Err(io::Error::from_raw_os_error(libc::ENOSPC));
        }
        Ok(())
    }

    fn synced(&self, path: &Path, len: u64) {
        let mut s = self.synced.lock().unwrap_or_else(|e| e.into_inner());
        match s.iter_mut().find(|(p, _)| p == path) {
            Some((_, l)) => *l = len,
            None => s.push((path.to_path_buf(), len)),
        }
    }

    fn pending(&self, tmp: &Path, done: bool) {
        let mut v = self.pending.lock().unwrap_or_else(|e| e.into_inner());
        v.retain(|p| p != tmp);
        if !done {
            v.push(tmp.to_path_buf());
        }
    }

    fn nan_at_update(&self, update: u64) -> bool {
        self.plan.nan_at_update == Some(update)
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
    fn a_named_full_disk_starts_at_its_kth_point_and_stays() {
        let inj = Injector::new(parse("enospc@sync#2").unwrap());
        let f = Path::new("x");
        assert!(inj.point(Point::Sync, f).is_ok());
        assert!(inj.point(Point::CsvBefore, f).is_ok());
        let e = inj.point(Point::Sync, f).unwrap_err();
        assert_eq!(e.raw_os_error(), Some(libc::ENOSPC));
        assert!(
            inj.point(Point::CsvBefore, f).is_err(),
            "the disk stays full"
        );
        assert!(Injector::new(parse("nan@3").unwrap()).nan_at_update(3));
    }
}

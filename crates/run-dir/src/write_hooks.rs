//! The seam a test harness uses to interrupt a run at chosen points: kills, simulated power
//! losses, a full disk, a NaN in an update. The durable layer (`durable`) and the PPO student
//! call the [`WriteHooks`] installed in this process, and nothing happens when none is.
//!
//! No implementation lives in this crate or in the `ficl` binary users run: the fault injector
//! is the `ficl-faults` crate and its `ficl-faulty` binary (the same command line with hooks
//! installed), which only the reliability tests run. So a released `ficl` cannot be made to
//! kill itself or poison a run by an environment variable, and its writes are not shaped by a
//! test (a CSV row is one `write_all` unless hooks are installed).

use std::io;
use std::path::Path;
use std::sync::OnceLock;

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
    /// The point's name, as a harness spells it.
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

/// What a harness observes and injects. Every method is called from the writing thread.
pub trait WriteHooks: Sync {
    /// The durable layer reached `point` while writing `file`; `Err` is an injected failure
    /// (a full disk), returned to the writer as the OS's error would be.
    fn point(&self, point: Point, file: &Path) -> io::Result<()>;
    /// `path` (an append-only file) now has `len` bytes fsynced.
    fn synced(&self, path: &Path, len: u64);
    /// The temp file `tmp` of an atomic write is being written (`done = false`), or was renamed
    /// or removed (`done = true`).
    fn pending(&self, tmp: &Path, done: bool);
    /// Whether the process's `update`-th PPO update gets a NaN reward.
    fn nan_at_update(&self, update: u64) -> bool;
}

static HOOKS: OnceLock<&'static dyn WriteHooks> = OnceLock::new();

/// Installs `hooks` for the rest of the process (before anything is written); `false` if some
/// were installed already.
pub fn install(hooks: &'static dyn WriteHooks) -> bool {
    HOOKS.set(hooks).is_ok()
}

/// The installed hooks; `None` in every process but a harness's.
pub fn installed() -> Option<&'static dyn WriteHooks> {
    HOOKS.get().copied()
}

/// [`WriteHooks::point`] of the installed hooks, `Ok` without them.
pub fn point(p: Point, file: &Path) -> io::Result<()> {
    installed().map_or(Ok(()), |h| h.point(p, file))
}

/// [`WriteHooks::synced`] of the installed hooks.
pub fn synced(path: &Path, len: u64) {
    if let Some(h) = installed() {
        h.synced(path, len);
    }
}

/// [`WriteHooks::pending`] of the installed hooks.
pub fn pending(tmp: &Path, done: bool) {
    if let Some(h) = installed() {
        h.pending(tmp, done);
    }
}

/// [`WriteHooks::nan_at_update`] of the installed hooks, `false` without them.
pub fn nan_at_update(update: u64) -> bool {
    installed().is_some_and(|h| h.nan_at_update(update))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_hooks_every_seam_is_a_no_op() {
        // No unit test installs hooks (only the ficl-faulty binary does).
        assert!(installed().is_none());
        assert!(point(Point::Sync, Path::new("x")).is_ok());
        assert!(!nan_at_update(1));
    }
}

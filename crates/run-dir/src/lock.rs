//! One writer per directory: the lock file a run (or a comparison) holds while it writes.
//!
//! A run directory (and a comparison folder, while `ficl compare` drives it) holds
//! `writer.lock` while a process writes it: a small JSON document naming the host, the PID, the
//! process's start (UTC, and the kernel's start time of that PID, so a reused PID is not
//! mistaken for the holder) and the command line. A second writer is refused with a message that
//! names the holder. A lock is *stale*, and silently taken over, only when it was taken on this
//! host by a process that is gone (a killed run); one from another host (a Slurm node, a shared
//! file system) is never judged from here: `--break-lock` takes it over by hand.
//!
//! The file is created with `O_EXCL`, so of two processes racing for a free directory exactly
//! one gets it; it is removed when the [`RunLock`] is dropped (a killed process leaves it
//! behind, which is what makes it stale).
//!
//! What this does not do: it does not stop a process that ignores it (`ficl eval` and
//! `ficl report` only read, and take no lock).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::layout::utc_timestamp;

/// The lock file's name inside the locked directory.
pub const LOCK_FILE: &str = "writer.lock";

/// Who holds a lock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
    /// When the holder took the lock, UTC `YYYYMMDDTHHMMSSZ`.
    pub started: String,
    /// The kernel's start time of `pid` (clock ticks since boot, `/proc/<pid>/stat` field 22),
    /// when known: tells the holder from a later process that got the same PID.
    #[serde(default)]
    pub proc_start: Option<u64>,
    pub command: String,
}

impl Holder {
    fn me() -> Holder {
        let pid = std::process::id();
        Holder {
            host: host_name(),
            pid,
            started: utc_timestamp(SystemTime::now()),
            proc_start: proc_start(pid),
            command: std::env::args().collect::<Vec<_>>().join(" "),
        }
    }

    /// `pid 1234 on host node7, started 20261217T061000Z (ficl train --resume …)`.
    pub fn describe(&self) -> String {
        format!(
            "pid {} on host {}, started {} ({})",
            self.pid, self.host, self.started, self.command
        )
    }

    /// Whether the holder is gone: only decidable on its own host.
    fn is_gone(&self) -> bool {
        if self.host != host_name() {
            return false;
        }
        match (process_state(self.pid), self.proc_start) {
            (None, _) => true,
            (Some(state), _) if state == 'Z' || state == 'X' => true,
            (Some(_), Some(start)) => proc_start(self.pid) != Some(start),
            (Some(_), None) => false,
        }
    }
}

/// A held lock; dropping it removes the lock file.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    me: Holder,
}

impl RunLock {
    /// Takes `dir`'s lock: a free one, a stale one (holder gone, same host), or with
    /// `break_lock` any. Otherwise an error naming the holder and the way out.
    pub fn acquire(dir: &Path, break_lock: bool) -> Result<RunLock> {
        let path = dir.join(LOCK_FILE);
        let me = Holder::me();
        let text = serde_json::to_string_pretty(&me)?;
        // Three tries: a takeover races with anyone else taking over the same stale lock.
        for _ in 0..3 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    f.write_all(text.as_bytes())
                        .and_then(|()| f.sync_all())
                        .with_context(|| format!("while writing {}", path.display()))?;
                    return Ok(RunLock { path, me });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => {
                    return Err(e).with_context(|| format!("while creating {}", path.display()))
                }
            }
            let holder = read_holder(&path)?;
            match &holder {
                Some(h) if break_lock => eprintln!(
                    "warning: breaking the lock of {} held by {}",
                    dir.display(),
                    h.describe()
                ),
                Some(h) if h.is_gone() => eprintln!(
                    "note: taking over the stale lock of {} (its holder, {}, is gone)",
                    dir.display(),
                    h.describe()
                ),
                Some(h) => bail!(
                    "{} is being written by another ficl process: {}. Wait for it to end, or, if it is gone (e.g. its host went down), pass --break-lock",
                    dir.display(),
                    h.describe()
                ),
                // Vanished between our create and our read: try again.
                None => continue,
            }
            match std::fs::remove_file(&path) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(e).with_context(|| format!("while removing {}", path.display()))
                }
            }
        }
        bail!(
            "could not take the lock {} (other processes keep taking it)",
            path.display()
        )
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Only our own lock: after a --break-lock by someone else it is theirs.
        if let Ok(Some(h)) = read_holder(&self.path) {
            if h == self.me {
                let _ = std::fs::remove_file(&self.path);
            }
        }
    }
}

/// The holder recorded in `path`; `None` if the file is gone. A file that does not parse
/// (a holder killed while writing its few bytes) counts as a holder that is gone, once it is
/// older than a few seconds (younger, its writer may still be writing it).
fn read_holder(path: &Path) -> Result<Option<Holder>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("while reading {}", path.display())),
    };
    match serde_json::from_str(&text) {
        Ok(h) => Ok(Some(h)),
        Err(_) => {
            let age = std::fs::metadata(path)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .unwrap_or_default();
            if age.as_secs() < 5 {
                bail!(
                    "{} is being written by a process that is taking it right now; try again",
                    path.parent().unwrap_or(path).display()
                );
            }
            Ok(Some(Holder {
                host: host_name(),
                pid: 0,
                started: "unknown (unreadable lock file)".into(),
                proc_start: None,
                command: String::new(),
            }))
        }
    }
}

/// This machine's host name, as the lock records it.
pub fn host_name() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| std::fs::read_to_string(p).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

/// `/proc/<pid>/stat`: the state letter and the start time (field 22), after the `(comm)`
/// field, which may itself hold spaces and parentheses.
fn stat_fields(pid: u32) -> Option<(char, u64)> {
    if pid == 0 {
        return None;
    }
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = &stat[stat.rfind(')')? + 1..];
    let mut fields = rest.split_whitespace();
    let state = fields.next()?.chars().next()?;
    // Fields 4..21 lie between the state (3) and the start time (22).
    let start = fields.nth(18)?.parse().ok()?;
    Some((state, start))
}

fn proc_start(pid: u32) -> Option<u64> {
    stat_fields(pid).map(|(_, s)| s)
}

/// The process's state letter, `None` when there is no such process.
fn process_state(pid: u32) -> Option<char> {
    if let Some((state, _)) = stat_fields(pid) {
        return Some(state);
    }
    if Path::new("/proc/self/stat").exists() || pid == 0 {
        // /proc works here and has no entry for the PID: it is gone.
        return None;
    }
    // No /proc (not Linux): kill(pid, 0) says whether the PID exists.
    // SAFETY: signal 0 only checks for the process; nothing is sent.
    let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0
        || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM);
    alive.then_some('R')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_writer_is_refused_with_the_holder_named() {
        let dir = tempfile::tempdir().unwrap();
        let lock = RunLock::acquire(dir.path(), false).unwrap();
        let err = RunLock::acquire(dir.path(), false).unwrap_err().to_string();
        let pid = std::process::id().to_string();
        assert!(
            err.contains("is being written by another ficl process"),
            "{err}"
        );
        assert!(
            err.contains(&format!("pid {pid} on host {}", host_name())),
            "{err}"
        );
        assert!(err.contains("started 20"), "{err}");
        assert!(err.contains("--break-lock"), "{err}");
        drop(lock);
        assert!(!dir.path().join(LOCK_FILE).exists(), "dropping releases it");
        RunLock::acquire(dir.path(), false).unwrap();
    }

    fn write_holder(dir: &Path, h: &Holder) {
        std::fs::write(dir.join(LOCK_FILE), serde_json::to_string(h).unwrap()).unwrap();
    }

    #[test]
    fn a_dead_holder_on_this_host_is_stale_another_hosts_is_not() {
        let dir = tempfile::tempdir().unwrap();
        // A process that has ended (and been reaped): its PID has no /proc entry.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        let dead = Holder {
            pid,
            proc_start: Some(1),
            ..Holder::me()
        };
        write_holder(dir.path(), &dead);
        let lock = RunLock::acquire(dir.path(), false).unwrap();
        drop(lock);

        // Our own PID with another start time: a reused PID, so the holder is gone.
        let reused = Holder {
            proc_start: proc_start(std::process::id()).map(|s| s + 1),
            ..Holder::me()
        };
        assert!(reused.is_gone());
        assert!(!Holder::me().is_gone());

        let elsewhere = Holder {
            host: "some-other-node".into(),
            pid,
            ..Holder::me()
        };
        write_holder(dir.path(), &elsewhere);
        let err = RunLock::acquire(dir.path(), false).unwrap_err().to_string();
        assert!(err.contains("on host some-other-node"), "{err}");
        let lock = RunLock::acquire(dir.path(), true).unwrap();
        let now: Holder =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(LOCK_FILE)).unwrap())
                .unwrap();
        assert_eq!(now.pid, std::process::id(), "broken and taken over");
        drop(lock);
    }

    #[test]
    fn proc_stat_is_parsed_past_a_command_name_with_spaces() {
        let (state, start) = stat_fields(std::process::id()).unwrap();
        assert!("RS".contains(state), "{state}");
        assert!(start > 0);
    }
}

//! Durable writes: append-only files that know how much of them is fsynced, atomic
//! replacements that survive a power loss, and directory fsyncs.
//!
//! What a run directory relies on (its invariant is in `run_logs`):
//! - [`AppendFile::append`] hands bytes to the OS (they survive a killed process, not a lost
//!   host); [`AppendFile::sync`] makes everything appended so far survive a lost host too.
//! - [`write_atomic`] writes a temp file in the target's folder, fsyncs it, renames it over the
//!   target and fsyncs the folder: a reader, a crash or a power loss sees the old file or the
//!   new one, never a mix, and once it returns the new one stays.
//!
//! Every write passes the seams of `write_hooks` (write points), which is how the reliability
//! tests' harness kills a run inside a CSV append or a checkpoint write, drops unsynced bytes,
//! or fills the disk; without installed hooks they do nothing. Errors name the file and say
//! when the disk is full.

use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use anyhow::Result;

use crate::write_hooks::{self as hooks, Point};

/// An append-only file.
pub struct AppendFile {
    file: File,
    path: PathBuf,
    /// Bytes in the file (handed to the OS).
    len: u64,
}

impl AppendFile {
    /// Creates (or truncates) `path` with `first` as its content, fsynced together with its
    /// folder so that the file itself survives a power loss.
    pub fn create(path: &Path, first: &[u8]) -> Result<Self> {
        let mut file = File::create(path).map_err(|e| io_error(e, "while creating", path))?;
        let mut me = (|| -> io::Result<Self> {
            file.write_all(first)?;
            file.sync_all()?;
            sync_parent(path)?;
            Ok(AppendFile {
                file,
                path: path.to_path_buf(),
                len: first.len() as u64,
            })
        })()
        .map_err(|e| io_error(e, "while writing", path))?;
        me.mark_synced();
        Ok(me)
    }

    /// Opens an existing file for appending; what it holds now counts as fsynced (the caller
    /// has just written it atomically).
    pub fn open(path: &Path) -> Result<Self> {
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| io_error(e, "while opening", path))?;
        let len = file
            .metadata()
            .map_err(|e| io_error(e, "while opening", path))?
            .len();
        let mut me = AppendFile {
            file,
            path: path.to_path_buf(),
            len,
        };
        me.mark_synced();
        Ok(me)
    }

    /// Appends `bytes` (one whole CSV row, say). A kill leaves at most one torn row at the end
    /// (which readers and resume drop); with hooks installed the row is written in two halves
    /// with a write point between them, so that the tests can make that torn row.
    pub fn append(&mut self, bytes: &[u8]) -> Result<()> {
        (|| -> io::Result<()> {
            if hooks::installed().is_none() {
                return self.file.write_all(bytes);
            }
            let (a, b) = bytes.split_at(bytes.len() / 2);
            hooks::point(Point::CsvBefore, &self.path)?;
            self.file.write_all(a)?;
            hooks::point(Point::CsvHalf, &self.path)?;
            self.file.write_all(b)
        })()
        .map_err(|e| io_error(e, "while appending to", &self.path))?;
        self.len += bytes.len() as u64;
        Ok(())
    }

    /// Makes everything appended so far durable (fdatasync: the length is data too).
    pub fn sync(&mut self) -> Result<()> {
        self.file
            .sync_data()
            .map_err(|e| io_error(e, "while syncing", &self.path))?;
        self.mark_synced();
        Ok(())
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn mark_synced(&mut self) {
        hooks::synced(&self.path, self.len);
    }
}

/// Writes `bytes` to `path` atomically and durably: temp file in the same folder, fsync,
/// rename, fsync of the folder. A reader (or a crash, or a power loss) sees the old file or the
/// new one, never half of one; a failed write leaves the old file and no temp file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = parent(path);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    hooks::pending(&tmp, false);
    let result = (|| -> io::Result<()> {
        let mut f = File::create(&tmp)?;
        if hooks::installed().is_none() {
            f.write_all(bytes)?;
        } else {
            let (a, b) = bytes.split_at(bytes.len() / 2);
            f.write_all(a)?;
            hooks::point(Point::AtomicHalf, path)?;
            f.write_all(b)?;
        }
        f.sync_all()?;
        hooks::point(Point::AtomicSynced, path)?;
        std::fs::rename(&tmp, path)?;
        hooks::pending(&tmp, true);
        hooks::point(Point::AtomicRenamed, path)?;
        sync_parent(path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        hooks::pending(&tmp, true);
    }
    result.map_err(|e| io_error(e, "while writing", path))
}

/// Removes the temp files (`.<name>.<pid>.tmp`) that interrupted [`write_atomic`]s left in
/// `dir`; the caller holds the directory's lock, so none of them is being written.
pub fn remove_temp_files(dir: &Path) -> Result<()> {
    let entries = std::fs::read_dir(dir).map_err(|e| io_error(e, "while listing", dir))?;
    for entry in entries {
        let path = entry.map_err(|e| io_error(e, "while listing", dir))?.path();
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if name.starts_with('.') && name.ends_with(".tmp") && path.is_file() {
            std::fs::remove_file(&path).map_err(|e| io_error(e, "while removing", &path))?;
        }
    }
    Ok(())
}

/// The write point before a run's logs are fsynced (one per [`AppendFile::sync`] group, so
/// that a harness's kill or full disk can land there).
pub fn before_sync(dir: &Path) -> Result<()> {
    hooks::point(Point::Sync, dir).map_err(|e| io_error(e, "while syncing the logs in", dir))
}

/// fsyncs `path`'s folder, so that a file created or renamed in it stays after a power loss.
pub fn sync_parent(path: &Path) -> io::Result<()> {
    // A folder opens read-only for fsync on Unix; elsewhere there is nothing to do.
    #[cfg(unix)]
    File::open(parent(path))?.sync_all()?;
    Ok(())
}

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// An IO error with the file named, and a full disk said in words (the OS message, "No space
/// left on device", is easy to miss inside a long chain).
pub fn io_error(e: io::Error, doing: &str, path: &Path) -> anyhow::Error {
    let full = e.kind() == io::ErrorKind::StorageFull || e.raw_os_error() == Some(libc::ENOSPC);
    let err = anyhow::Error::new(e);
    if full {
        err.context(format!(
            "the disk is full {doing} {}: free space, then continue with --resume",
            path.display()
        ))
    } else {
        err.context(format!("{doing} {}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn appends_land_in_order_and_sync() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        let mut f = AppendFile::create(&p, b"h\n").unwrap();
        f.append(b"1,2\n").unwrap();
        f.append(b"3,4\n").unwrap();
        f.sync().unwrap();
        drop(f);
        let mut f = AppendFile::open(&p).unwrap();
        f.append(b"5\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"h\n1,2\n3,4\n5\n");
        assert_eq!(f.path(), p);
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.bin");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_full_disk_is_said_in_words_and_names_the_file() {
        let e = io_error(
            io::Error::from_raw_os_error(libc::ENOSPC),
            "while writing",
            Path::new("runs/x/checkpoints/last.ckpt"),
        );
        let msg = format!("{e:#}");
        assert!(
            msg.starts_with("the disk is full while writing runs/x/checkpoints/last.ckpt"),
            "{msg}"
        );
        assert!(msg.contains("--resume"), "{msg}");
        let e = io_error(io::Error::other("boom"), "while writing", Path::new("y"));
        assert_eq!(format!("{e:#}"), "while writing y: boom");
    }

    #[test]
    fn a_failed_atomic_write_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.bin");
        write_atomic(&p, b"old").unwrap();
        // The target's folder is a file: the temp file cannot be created.
        let bad = p.join("y");
        assert!(write_atomic(&bad, b"new").is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
    }
}

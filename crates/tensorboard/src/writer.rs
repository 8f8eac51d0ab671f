//! `EventWriter`: one TensorBoard event file in a log directory, scalars appended by step.
//!
//! The file is `events.out.tfevents.<unix seconds>.<host>` (TensorBoard picks up any file whose
//! name contains `tfevents`), created new: if a writer in the same directory already took that
//! name within the same second, `.1`, `.2`, … is appended rather than mixing two runs in one
//! file. The first record is the `file_version` event `brain.Event:2`, as TensorFlow writes it.
//! Records go through a buffer; [`EventWriter::flush`] (and dropping the writer) writes them
//! out, so a reader sees everything up to the last flush.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use prost::Message;

use crate::event::{Event, Summary, SummaryValue, Value, What};
use crate::record::{read_records, write_record};

/// The format version TensorBoard expects in the first event.
pub const FILE_VERSION: &str = "brain.Event:2";

/// Appends events to one event file.
pub struct EventWriter {
    out: BufWriter<File>,
    path: PathBuf,
    buf: Vec<u8>,
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The machine's host name (Linux), or `localhost`; only a part of the file name.
fn host_name() -> String {
    let name = ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| std::fs::read_to_string(p).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if clean.is_empty() {
        "localhost".to_string()
    } else {
        clean
    }
}

impl EventWriter {
    /// Creates `dir` if needed and a new event file in it, and writes the version event.
    pub fn create(dir: &Path) -> io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let wall_time = now();
        let base = format!("events.out.tfevents.{}.{}", wall_time as u64, host_name());
        let mut n = 0;
        let (file, path) = loop {
            let name = if n == 0 {
                base.clone()
            } else {
                format!("{base}.{n}")
            };
            let path = dir.join(name);
            match OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(f) => break (f, path),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && n < 1000 => n += 1,
                Err(e) => return Err(e),
            }
        };
        let mut w = Self {
            out: BufWriter::new(file),
            path,
            buf: Vec::new(),
        };
        w.write_event(&Event {
            wall_time,
            step: 0,
            what: Some(What::FileVersion(FILE_VERSION.to_string())),
        })?;
        Ok(w)
    }

    /// The event file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one scalar `value` of series `tag` at `step`, stamped with the current time.
    pub fn add_scalar(&mut self, tag: &str, value: f32, step: i64) -> io::Result<()> {
        self.add_scalars(step, &[(tag, value)])
    }

    /// Appends several scalars at one `step` as one event (one record, one time stamp).
    pub fn add_scalars(&mut self, step: i64, scalars: &[(&str, f32)]) -> io::Result<()> {
        self.add_scalars_at(step, now(), scalars)
    }

    /// [`EventWriter::add_scalars`] with an explicit wall time (seconds since the Unix epoch),
    /// e.g. to replay a log with its original times.
    pub fn add_scalars_at(
        &mut self,
        step: i64,
        wall_time: f64,
        scalars: &[(&str, f32)],
    ) -> io::Result<()> {
        let value = scalars
            .iter()
            .map(|&(tag, v)| SummaryValue {
                tag: tag.to_string(),
                value: Some(Value::SimpleValue(v)),
            })
            .collect();
        self.write_event(&Event {
            wall_time,
            step,
            what: Some(What::Summary(Summary { value })),
        })
    }

    /// Appends any event.
    pub fn write_event(&mut self, event: &Event) -> io::Result<()> {
        self.buf.clear();
        event
            .encode(&mut self.buf)
            .map_err(|e| io::Error::other(e.to_string()))?;
        write_record(&mut self.out, &self.buf)
    }

    /// Writes buffered records to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Writes buffered records to the file and makes them durable (fsync), so that a lost host
    /// keeps them.
    pub fn sync(&mut self) -> io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_data()
    }
}

/// The event file at `path` cut back to its events at steps ≤ `max_step`, as bytes to write in
/// its place, and whether anything was dropped. A torn or damaged record ends the file there (a
/// writer killed in the middle of one). For a resumed run whose earlier leg logged past the
/// checkpoint it resumes from: without the cut, TensorBoard would show those steps twice.
pub fn events_through(path: &Path, max_step: i64) -> io::Result<(Vec<u8>, bool)> {
    let bytes = std::fs::read(path)?;
    let mut out = Vec::with_capacity(bytes.len());
    let mut at = 0;
    while at < bytes.len() {
        let Some(len) = bytes
            .get(at..at + 8)
            .and_then(|b| b.try_into().ok())
            .map(u64::from_le_bytes)
        else {
            break;
        };
        let end = usize::try_from(len)
            .ok()
            .and_then(|l| (at + 16).checked_add(l))
            .filter(|&e| e <= bytes.len());
        let Some(end) = end else { break };
        let record = &bytes[at..end];
        let event = match read_records(record).as_deref() {
            Ok([data]) => Event::decode(*data).ok(),
            _ => None,
        };
        let Some(event) = event else { break };
        if event.step <= max_step {
            out.extend_from_slice(record);
        }
        at = end;
    }
    let changed = out.len() != bytes.len();
    Ok((out, changed))
}

/// Every event of the event file at `path`, in order (checks every record's CRCs).
pub fn read_events(path: &Path) -> io::Result<Vec<Event>> {
    let bytes = std::fs::read(path)?;
    let invalid = |what: String| io::Error::new(io::ErrorKind::InvalidData, what);
    read_records(&bytes)
        .map_err(|e| invalid(format!("{}: {e}", path.display())))?
        .into_iter()
        .map(|r| Event::decode(r).map_err(|e| invalid(format!("{}: {e}", path.display()))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_through_keeps_early_steps_and_drops_a_torn_tail() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(dir.path()).unwrap();
        for step in [0, 10, 20, 30] {
            w.add_scalar("a", step as f32, step).unwrap();
        }
        w.flush().unwrap();
        let path = w.path().to_path_buf();
        let (kept, changed) = events_through(&path, 20).unwrap();
        assert!(changed);
        std::fs::write(&path, &kept).unwrap();
        let steps: Vec<i64> = read_events(&path).unwrap().iter().map(|e| e.step).collect();
        assert_eq!(
            steps,
            vec![0, 0, 10, 20],
            "the version event and steps ≤ 20"
        );
        let (same, changed) = events_through(&path, 20).unwrap();
        assert!(!changed);
        assert_eq!(same, kept);
        // A record cut in half (a killed writer) ends the file.
        std::fs::write(&path, &kept[..kept.len() - 3]).unwrap();
        let (cut, changed) = events_through(&path, 100).unwrap();
        assert!(changed);
        std::fs::write(&path, &cut).unwrap();
        assert_eq!(read_events(&path).unwrap().len(), 3);
    }

    #[test]
    fn a_new_file_starts_with_the_version_event_and_keeps_scalars_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let mut w = EventWriter::create(&dir.path().join("tb")).unwrap();
        let name = w.path().file_name().unwrap().to_str().unwrap().to_string();
        assert!(name.starts_with("events.out.tfevents."), "{name}");
        w.add_scalar("a", 1.0, 10).unwrap();
        w.add_scalars_at(20, 123.5, &[("a", 2.0), ("b", -0.0)])
            .unwrap();
        w.flush().unwrap();
        let events = read_events(w.path()).unwrap();
        assert_eq!(events.len(), 3);
        assert_eq!(events[0].what, Some(What::FileVersion(FILE_VERSION.into())));
        assert!(events[0].wall_time > 1.6e9);
        assert_eq!(events[1].scalars(), vec![("a".to_string(), 10, 1.0)]);
        assert_eq!(events[2].wall_time, 123.5);
        assert_eq!(
            events[2].scalars(),
            vec![("a".to_string(), 20, 2.0), ("b".to_string(), 20, -0.0)]
        );
    }

    #[test]
    fn two_writers_in_one_directory_get_two_files() {
        let dir = tempfile::tempdir().unwrap();
        let a = EventWriter::create(dir.path()).unwrap();
        let b = EventWriter::create(dir.path()).unwrap();
        assert_ne!(a.path(), b.path());
    }

    #[test]
    fn dropping_the_writer_flushes() {
        let dir = tempfile::tempdir().unwrap();
        let path = {
            let mut w = EventWriter::create(dir.path()).unwrap();
            w.add_scalar("x", 3.0, 1).unwrap();
            w.path().to_path_buf()
        };
        assert_eq!(read_events(&path).unwrap().len(), 2);
    }
}

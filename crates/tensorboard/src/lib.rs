//! ficl-tensorboard: TensorBoard event files written from Rust, without TensorFlow.
//!
//! A TensorBoard log directory holds files named `events.out.tfevents.<unix seconds>.<host>`;
//! each is a sequence of TFRecords (a little-endian length, its masked CRC-32C, the payload, the
//! payload's masked CRC-32C) whose payloads are `Event` protocol buffers: first a `file_version`
//! event, then one event per step with a `Summary` of tagged scalar values. This crate writes
//! exactly that subset (scalars on an integer step axis, which is what training curves need),
//! and reads it back for tests. It knows no training loop and no metric names: the caller picks
//! the tags (e.g. CleanRL's `charts/episodic_return`, `losses/value_loss`).
//!
//! ```
//! use ficl_tensorboard::{read_events, EventWriter};
//!
//! let dir = tempfile::tempdir().unwrap();
//! let mut w = EventWriter::create(dir.path()).unwrap();
//! w.add_scalar("charts/SPS", 512.0, 1000).unwrap();
//! w.add_scalars(2000, &[("losses/value_loss", 0.25), ("losses/entropy", 1.5)]).unwrap();
//! w.flush().unwrap();
//! let scalars: Vec<_> = read_events(w.path()).unwrap().iter().flat_map(|e| e.scalars()).collect();
//! assert_eq!(scalars[0], ("charts/SPS".to_string(), 1000, 512.0));
//! assert_eq!(scalars.len(), 3);
//! ```
//!
//! Modules, bottom up: [`record`] (TFRecord framing and the masked CRC-32C), [`event`] (the
//! `Event`/`Summary` messages, as prost structs with TensorFlow's field numbers), [`writer`]
//! ([`EventWriter`], the file and its name). This crate does file IO and nothing else.

pub mod event;
pub mod record;
pub mod writer;

pub use event::{Event, Summary, SummaryValue};
pub use record::{masked_crc32c, read_records, write_record, RecordError};
pub use writer::{read_events, EventWriter};

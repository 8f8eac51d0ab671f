//! The `Event` and `Summary` messages TensorBoard reads, as prost structs.
//!
//! Only the fields this crate writes are declared, with TensorFlow's field numbers
//! (`tensorflow/core/util/event.proto`, `tensorflow/core/framework/summary.proto`): an event's
//! `wall_time` (1), `step` (2) and either `file_version` (3) or `summary` (5); a summary value's
//! `tag` (1) and `simple_value` (2). A reader skips fields it does not know, so these structs
//! also decode files written by TensorFlow or PyTorch (their other fields are dropped). Scalars
//! go in `simple_value`, which TensorBoard's loader turns into its scalar plugin's data.

/// One record of an event file.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Event {
    /// Seconds since the Unix epoch when the event was written.
    #[prost(double, tag = "1")]
    pub wall_time: f64,
    /// The x-axis value of the event's summaries (for FICL: environment steps).
    #[prost(int64, tag = "2")]
    pub step: i64,
    #[prost(oneof = "What", tags = "3, 5")]
    pub what: Option<What>,
}

/// What an event carries.
#[derive(Clone, PartialEq, prost::Oneof)]
pub enum What {
    /// The file's format version, the first event of every file: `brain.Event:2`.
    #[prost(string, tag = "3")]
    FileVersion(String),
    #[prost(message, tag = "5")]
    Summary(Summary),
}

/// Tagged values logged at one step.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Summary {
    #[prost(message, repeated, tag = "1")]
    pub value: Vec<SummaryValue>,
}

/// One tagged value of a summary.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SummaryValue {
    /// The series name, e.g. `charts/episodic_return`.
    #[prost(string, tag = "1")]
    pub tag: String,
    /// A oneof in TensorFlow's proto, so it is written even when 0.
    #[prost(oneof = "Value", tags = "2")]
    pub value: Option<Value>,
}

/// The value kinds this crate knows.
#[derive(Clone, Copy, PartialEq, prost::Oneof)]
pub enum Value {
    #[prost(float, tag = "2")]
    SimpleValue(f32),
}

impl Event {
    /// `(tag, step, value)` of every scalar in this event (none for a `file_version` event).
    pub fn scalars(&self) -> Vec<(String, i64, f32)> {
        match &self.what {
            Some(What::Summary(s)) => s
                .value
                .iter()
                .filter_map(|v| {
                    let Value::SimpleValue(x) = v.value?;
                    Some((v.tag.clone(), self.step, x))
                })
                .collect(),
            _ => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    // Bytes from the tensorboard Python package's protobuf classes (`event_pb2.Event`), built
    // with the same field values.
    #[test]
    fn encodes_like_tensorflows_proto() {
        let e = Event {
            wall_time: 1.5,
            step: 0,
            what: Some(What::FileVersion("brain.Event:2".into())),
        };
        let mut want = vec![0x09, 0, 0, 0, 0, 0, 0, 0xf8, 0x3f, 0x1a, 0x0d];
        want.extend_from_slice(b"brain.Event:2");
        assert_eq!(e.encode_to_vec(), want);

        let e = Event {
            wall_time: 2.0,
            step: 7,
            what: Some(What::Summary(Summary {
                value: vec![SummaryValue {
                    tag: "charts/SPS".into(),
                    value: Some(Value::SimpleValue(0.0)),
                }],
            })),
        };
        let mut want = vec![
            0x09, 0, 0, 0, 0, 0, 0, 0, 0x40, 0x10, 0x07, 0x2a, 0x13, 0x0a, 0x11,
        ];
        want.extend_from_slice(&[0x0a, 0x0a]);
        want.extend_from_slice(b"charts/SPS");
        want.extend_from_slice(&[0x15, 0, 0, 0, 0]);
        assert_eq!(e.encode_to_vec(), want);
        let back = Event::decode(&want[..]).unwrap();
        assert_eq!(back.scalars(), vec![("charts/SPS".to_string(), 7, 0.0)]);
    }
}

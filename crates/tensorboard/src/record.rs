//! TFRecord framing: how TensorFlow (and TensorBoard's reader) splits a file into records.
//!
//! One record is `len: u64 LE`, `masked_crc32c(len bytes): u32 LE`, `data[len]`,
//! `masked_crc32c(data): u32 LE`. The CRC is CRC-32C (Castagnoli), masked as
//! `((crc >> 15) | (crc << 17)) + 0xa282ead8` so that a CRC stored inside checksummed data does
//! not checksum to a fixed value (TensorFlow `core/lib/hash/crc32c.h`, `Mask`). This file frames
//! bytes; it does not know what they contain.

use std::io::{self, Write};

/// TensorFlow's mask delta for stored CRCs.
const MASK_DELTA: u32 = 0xa282_ead8;

/// The masked CRC-32C of `data`, as stored in a TFRecord.
pub fn masked_crc32c(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    (crc.rotate_right(15)).wrapping_add(MASK_DELTA)
}

/// Writes `data` as one TFRecord.
pub fn write_record(out: &mut impl Write, data: &[u8]) -> io::Result<()> {
    let len = (data.len() as u64).to_le_bytes();
    out.write_all(&len)?;
    out.write_all(&masked_crc32c(&len).to_le_bytes())?;
    out.write_all(data)?;
    out.write_all(&masked_crc32c(data).to_le_bytes())
}

/// Why bytes are not a sequence of well-formed TFRecords.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RecordError {
    /// The bytes end inside the record that starts at `offset`.
    Truncated { offset: usize },
    /// The length's or the payload's CRC of the record at `offset` does not match.
    BadCrc { offset: usize, what: &'static str },
}

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Truncated { offset } => write!(f, "record at byte {offset} is truncated"),
            Self::BadCrc { offset, what } => {
                write!(f, "record at byte {offset}: {what} CRC does not match")
            }
        }
    }
}

impl std::error::Error for RecordError {}

/// Splits `bytes` into the payloads of its TFRecords, checking both CRCs of each.
pub fn read_records(bytes: &[u8]) -> Result<Vec<&[u8]>, RecordError> {
    let mut records = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let offset = at;
        let truncated = RecordError::Truncated { offset };
        let header = bytes.get(at..at + 12).ok_or(truncated.clone())?;
        let (len_bytes, len_crc) = header.split_at(8);
        if masked_crc32c(len_bytes) != u32::from_le_bytes(len_crc.try_into().unwrap()) {
            return Err(RecordError::BadCrc {
                offset,
                what: "length",
            });
        }
        let len = u64::from_le_bytes(len_bytes.try_into().unwrap());
        let len = usize::try_from(len).map_err(|_| truncated.clone())?;
        at += 12;
        let end = at.checked_add(len).ok_or(truncated.clone())?;
        let data = bytes.get(at..end).ok_or(truncated.clone())?;
        let crc = bytes.get(end..end + 4).ok_or(truncated)?;
        if masked_crc32c(data) != u32::from_le_bytes(crc.try_into().unwrap()) {
            return Err(RecordError::BadCrc {
                offset,
                what: "payload",
            });
        }
        records.push(data);
        at = end + 4;
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values from the tensorboard Python package's own implementation
    // (`tensorboard.compat.tensorflow_stub.pywrap_tensorflow.masked_crc32c`) and, for the plain
    // CRC-32C check value of "123456789", from the CRC catalogue (CRC-32/ISCSI: 0xe3069283).
    #[test]
    fn masked_crc_matches_tensorboards() {
        assert_eq!(crc32c::crc32c(b"123456789"), 0xe306_9283);
        assert_eq!(masked_crc32c(b"123456789"), 0xc78a_b0e5);
        assert_eq!(masked_crc32c(b""), 0xa282_ead8);
        assert_eq!(masked_crc32c(&[0u8; 32]), 0x0fd7_fffa);
        assert_eq!(masked_crc32c(&24u64.to_le_bytes()), 0x224b_7fa3);
    }

    #[test]
    fn a_record_is_length_crc_data_crc() {
        // The file_version event (wall_time 1.5) as tensorboard's protobuf serialises it.
        let data = [
            0x09, 0, 0, 0, 0, 0, 0, 0xf8, 0x3f, 0x1a, 0x0d, b'b', b'r', b'a', b'i', b'n', b'.',
            b'E', b'v', b'e', b'n', b't', b':', b'2',
        ];
        let mut out = Vec::new();
        write_record(&mut out, &data).unwrap();
        assert_eq!(out.len(), 8 + 4 + data.len() + 4);
        assert_eq!(&out[..8], &24u64.to_le_bytes());
        assert_eq!(&out[8..12], &0x224b_7fa3u32.to_le_bytes());
        assert_eq!(&out[12..36], &data);
        assert_eq!(&out[36..], &0x6c64_282au32.to_le_bytes());
        assert_eq!(read_records(&out).unwrap(), vec![&data[..]]);
    }

    #[test]
    fn corrupt_or_short_records_are_refused() {
        let mut out = Vec::new();
        write_record(&mut out, b"abc").unwrap();
        write_record(&mut out, b"").unwrap();
        assert_eq!(read_records(&out).unwrap(), vec![&b"abc"[..], &b""[..]]);
        let short = &out[..out.len() - 1];
        assert_eq!(
            read_records(short),
            Err(RecordError::Truncated { offset: 19 })
        );
        let mut bad = out.clone();
        bad[13] ^= 1;
        assert_eq!(
            read_records(&bad),
            Err(RecordError::BadCrc {
                offset: 0,
                what: "payload"
            })
        );
        bad[13] ^= 1;
        bad[0] ^= 1;
        assert_eq!(
            read_records(&bad),
            Err(RecordError::BadCrc {
                offset: 0,
                what: "length"
            })
        );
    }
}

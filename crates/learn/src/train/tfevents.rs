//! A minimal TensorBoard event-file writer (scalars only), with no TensorFlow dependency.
//!
//! An event file is a sequence of records `u64 length (LE) · u32 masked-CRC32C(length) ·
//! data · u32 masked-CRC32C(data)`, where the mask is `((crc >> 15) | (crc << 17)) +
//! 0xa282ead8`. Each record's data is an `Event` protobuf: `wall_time` (field 1, double),
//! `step` (2, int64), and either `file_version` (3, string, the first record:
//! `"brain.Event:2"`) or `summary` (5, a `Summary` whose repeated `value` (1) each hold a
//! `tag` (1, string) and a `simple_value` (2, float)). The few fields needed are encoded by
//! hand below.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::error::{LearnError, Result};

fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    (crc.rotate_right(15)).wrapping_add(0xa282_ead8)
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn key(field: u32, wire: u32, out: &mut Vec<u8>) {
    varint(((field << 3) | wire) as u64, out);
}

fn bytes_field(field: u32, data: &[u8], out: &mut Vec<u8>) {
    key(field, 2, out);
    varint(data.len() as u64, out);
    out.extend_from_slice(data);
}

fn now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs_f64()).unwrap_or(0.0)
}

/// Encodes one `Event` with `wall_time`, `step` and either a file version or scalar values.
pub fn encode_event(wall_time: f64, step: i64, file_version: Option<&str>, scalars: &[(&str, f32)]) -> Vec<u8> {
    let mut e = Vec::new();
    key(1, 1, &mut e);
    e.extend_from_slice(&wall_time.to_le_bytes());
    key(2, 0, &mut e);
    varint(step as u64, &mut e);
    if let Some(v) = file_version {
        bytes_field(3, v.as_bytes(), &mut e);
    }
    if !scalars.is_empty() {
        let mut summary = Vec::new();
        for (tag, value) in scalars {
            let mut v = Vec::new();
            bytes_field(1, tag.as_bytes(), &mut v);
            key(2, 5, &mut v);
            v.extend_from_slice(&value.to_le_bytes());
            bytes_field(1, &v, &mut summary);
        }
        bytes_field(5, &summary, &mut e);
    }
    e
}

/// Frames `data` as one record.
pub fn encode_record(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut r = Vec::with_capacity(data.len() + 16);
    r.extend_from_slice(&len);
    r.extend_from_slice(&masked_crc(&len).to_le_bytes());
    r.extend_from_slice(data);
    r.extend_from_slice(&masked_crc(data).to_le_bytes());
    r
}

/// Writes scalar summaries to `DIR/events.out.tfevents.<time>.firefront`.
pub struct EventWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl EventWriter {
    /// Creates a new event file in `dir` (TensorBoard reads every file in a run directory).
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).map_err(LearnError::io(dir))?;
        let t = now();
        let path = dir.join(format!("events.out.tfevents.{}.firefront.{}", t as u64, std::process::id()));
        let f = File::create(&path).map_err(LearnError::io(&path))?;
        let mut w = Self { path, out: BufWriter::new(f) };
        w.write(&encode_event(t, 0, Some("brain.Event:2"), &[]))?;
        Ok(w)
    }

    fn write(&mut self, event: &[u8]) -> Result<()> {
        self.out.write_all(&encode_record(event)).map_err(LearnError::io(&self.path))
    }

    /// Logs scalars `(tag, value)` at `step`.
    pub fn scalars(&mut self, step: i64, scalars: &[(&str, f32)]) -> Result<()> {
        let finite: Vec<(&str, f32)> = scalars.iter().copied().filter(|(_, v)| v.is_finite()).collect();
        if finite.is_empty() {
            return Ok(());
        }
        self.write(&encode_event(now(), step, None, &finite))
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(LearnError::io(&self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn record_framing_and_crc() {
        // CRC-32C check value of "123456789" is 0xE3069283.
        assert_eq!(crc32c::crc32c(b"123456789"), 0xe306_9283);
        let r = encode_record(b"abc");
        assert_eq!(r.len(), 8 + 4 + 3 + 4);
        assert_eq!(u64::from_le_bytes(r[..8].try_into().unwrap()), 3);
        assert_eq!(u32::from_le_bytes(r[8..12].try_into().unwrap()), masked_crc(&3u64.to_le_bytes()));
        assert_eq!(&r[12..15], b"abc");
    }

    #[test]
    fn event_encoding() {
        let e = encode_event(1.5, 300, None, &[("score", 0.25)]);
        // wall_time: tag 0x09 + 8 bytes; step: tag 0x10 + varint(300) = ac 02.
        assert_eq!(e[0], 0x09);
        assert_eq!(&e[1..9], &1.5f64.to_le_bytes());
        assert_eq!(&e[9..12], &[0x10, 0xac, 0x02]);
        // summary (field 5, wire 2) = 0x2a, length, value (0x0a, len, tag 0x0a "score", 0x15 f32)
        assert_eq!(e[12], 0x2a);
        let value = &e[14..];
        assert_eq!(value[0], 0x0a);
        assert_eq!(&value[2..4], &[0x0a, 5]);
        assert_eq!(&value[4..9], b"score");
        assert_eq!(value[9], 0x15);
        assert_eq!(&value[10..14], &0.25f32.to_le_bytes());
    }
}

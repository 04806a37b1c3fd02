//! Safetensors files (what model directories and checkpoints hold), read and written without
//! libtorch: an 8-byte little-endian header length, a JSON header
//! `{name: {"dtype", "shape", "data_offsets": [begin, end]}, "__metadata__": {…}}`, then the
//! raw little-endian data, offsets counted from its start. Only `F32` tensors are accepted
//! (every variable the learner writes is one).
//!
//! [`encode`] writes what the `safetensors` crate (libtorch's writer in `tch`) writes, byte for
//! byte: tensors sorted by name, their data in that order, no `__metadata__`, the header padded
//! with spaces to a multiple of 8 bytes (tested against libtorch's writer, `tests/deploy.rs`).

use std::path::Path;

use serde_json::Value;

use crate::backend::buffer::Buffer;
use crate::error::{LearnError, Result};

/// Writes `buffers` as the safetensors file `path`, through a temporary file renamed into place
/// (a reader never sees a partial file).
pub fn write(path: &Path, buffers: &[Buffer]) -> Result<()> {
    crate::atomic::write_atomic(path, &encode(buffers))
}

/// The bytes of a safetensors file of `buffers`.
pub fn encode(buffers: &[Buffer]) -> Vec<u8> {
    let mut sorted: Vec<&Buffer> = buffers.iter().collect();
    sorted.sort_by(|a, b| a.name.cmp(&b.name));
    let mut header = String::from("{");
    let mut offset = 0usize;
    for (i, b) in sorted.iter().enumerate() {
        let shape: Vec<String> = b.shape.iter().map(usize::to_string).collect();
        let end = offset + 4 * b.data.len();
        let name = serde_json::to_string(&b.name).expect("a string serialises");
        let sep = if i == 0 { "" } else { "," };
        header +=
            &format!(r#"{sep}{name}:{{"dtype":"F32","shape":[{}],"data_offsets":[{offset},{end}]}}"#, shape.join(","));
        offset = end;
    }
    header.push('}');
    while header.len() % 8 != 0 {
        header.push(' ');
    }
    let mut out = Vec::with_capacity(8 + header.len() + offset);
    out.extend_from_slice(&(header.len() as u64).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for b in sorted {
        out.extend(b.data.iter().flat_map(|v| v.to_le_bytes()));
    }
    out
}

/// Every tensor of the safetensors file at `path`, sorted by name; `Err` names the file and
/// what is wrong with it.
pub fn read(path: &Path) -> Result<Vec<Buffer>> {
    if !path.is_file() {
        return Err(LearnError::corrupt(path, "file missing"));
    }
    let bytes = std::fs::read(path).map_err(LearnError::io(path))?;
    parse(&bytes).map_err(|why| LearnError::corrupt(path, format!("unreadable safetensors file: {why}")))
}

/// Every tensor of a safetensors file's bytes, sorted by name.
pub fn parse(bytes: &[u8]) -> std::result::Result<Vec<Buffer>, String> {
    let head: [u8; 8] =
        bytes.get(..8).and_then(|b| b.try_into().ok()).ok_or("shorter than its 8-byte header length")?;
    let n = usize::try_from(u64::from_le_bytes(head)).map_err(|_| "header length overflows")?;
    let end = n.checked_add(8).filter(|&e| e <= bytes.len()).ok_or("header longer than the file")?;
    let header: Value = serde_json::from_slice(&bytes[8..end]).map_err(|e| format!("header is not JSON: {e}"))?;
    let Value::Object(entries) = header else { return Err("header is not a JSON object".into()) };
    let data = &bytes[end..];
    let mut out = Vec::with_capacity(entries.len());
    for (name, t) in entries.iter().filter(|(name, _)| *name != "__metadata__") {
        let bad = |why: &str| format!("tensor `{name}`: {why}");
        let dtype = t.get("dtype").and_then(Value::as_str).ok_or_else(|| bad("no dtype"))?;
        if dtype != "F32" {
            return Err(bad(&format!("is {dtype}, not F32")));
        }
        let dims = |key: &str| -> std::result::Result<Vec<usize>, String> {
            let list = t.get(key).and_then(Value::as_array).ok_or_else(|| bad(&format!("no {key}")))?;
            list.iter().map(|d| d.as_u64().and_then(|d| usize::try_from(d).ok()).ok_or_else(|| bad(key))).collect()
        };
        let shape = dims("shape")?;
        let offsets = dims("data_offsets")?;
        let [begin, stop] = offsets[..] else { return Err(bad("data_offsets is not [begin, end]")) };
        let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or_else(|| bad("shape overflows"))?;
        if begin > stop || stop > data.len() || Some(stop - begin) != count.checked_mul(4) {
            return Err(bad(&format!(
                "data_offsets [{begin}, {stop}] do not hold the {count} floats of shape {shape:?} in {} data bytes",
                data.len()
            )));
        }
        let values = data[begin..stop].chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        out.push(Buffer { name: name.clone(), shape, data: values });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file of `header` and `data`.
    fn file(header: &str, data: &[u8]) -> Vec<u8> {
        let mut b = (header.len() as u64).to_le_bytes().to_vec();
        b.extend_from_slice(header.as_bytes());
        b.extend_from_slice(data);
        b
    }

    #[test]
    fn reads_f32_tensors_by_name() {
        let data: Vec<u8> = [1.0f32, 2.0, 3.0, -0.5].iter().flat_map(|v| v.to_le_bytes()).collect();
        let h = r#"{"__metadata__":{"a":"b"},"w":{"dtype":"F32","shape":[1,2],"data_offsets":[8,16]},"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}}"#;
        let t = parse(&file(h, &data)).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!((t[0].name.as_str(), t[0].shape.clone(), t[0].data.clone()), ("a", vec![2], vec![1.0, 2.0]));
        assert_eq!((t[1].name.as_str(), t[1].shape.clone(), t[1].data.clone()), ("w", vec![1, 2], vec![3.0, -0.5]));
    }

    #[test]
    fn encode_round_trips() {
        let b = |name: &str, shape: Vec<usize>, data: Vec<f32>| Buffer { name: name.into(), shape, data };
        let bufs = vec![
            b("w\"q", vec![1, 2], vec![3.0, -0.5]),
            b("a", vec![2], vec![1.0, f32::NAN]),
            b("s", vec![], vec![7.0]),
        ];
        let bytes = encode(&bufs);
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert_eq!(n % 8, 0, "the header is padded to 8 bytes");
        let back = parse(&bytes).unwrap();
        let names: Vec<&str> = back.iter().map(|b| b.name.as_str()).collect();
        assert_eq!(names, ["a", "s", "w\"q"]);
        assert_eq!(back[1], bufs[2]);
        assert_eq!(back[2], bufs[0]);
        assert!(back[0].data[1].is_nan() && back[0].data[0] == 1.0);
        assert_eq!(encode(&back), bytes, "the same buffers in another order give the same file");
    }

    #[test]
    fn corrupt_files_are_errors() {
        let data = [0u8; 8];
        for (h, want) in [
            (r#"{"w":{"dtype":"F64","shape":[1],"data_offsets":[0,8]}}"#, "not F32"),
            (r#"{"w":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}}"#, "do not hold"),
            (r#"{"w":{"dtype":"F32","shape":[2],"data_offsets":[0,16]}}"#, "do not hold"),
            (r#"{"w":{"dtype":"F32","shape":[2]}}"#, "no data_offsets"),
            (r#"[1]"#, "not a JSON object"),
            (r#"{"#, "not JSON"),
        ] {
            let e = parse(&file(h, &data)).unwrap_err();
            assert!(e.contains(want), "{h}: {e}");
        }
        assert!(parse(&[1, 2]).unwrap_err().contains("8-byte"));
        assert!(parse(&u64::MAX.to_le_bytes()).is_err());
    }
}

//! [`write_gif`]: RGB frames (what `render()` returns) as an animated GIF, for
//! `firefront.write_gif` (python/firefront/gif.py). Each frame gets its own 256-colour palette
//! (the `gif` crate's NeuQuant quantiser); the few colours of a frame come through exactly.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use numpy::{PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::value_error;

/// Writes `frames` (each `height × width × 3`, uint8, all of one size) to `path`, `delay_cs`
/// hundredths of a second apart, looping.
#[pyfunction]
pub fn write_gif(path: PathBuf, frames: Vec<PyReadonlyArray3<'_, u8>>, delay_cs: u16) -> PyResult<()> {
    let Some(first) = frames.first() else { return Err(value_error("a GIF needs at least one frame")) };
    let shape = first.shape().to_vec();
    let (h, w) = (shape[0], shape[1]);
    if shape[2] != 3 || h == 0 || w == 0 || h > u16::MAX as usize || w > u16::MAX as usize {
        return Err(value_error(format!(
            "frames must be height × width × 3 (at most 65535 pixels a side), got {shape:?}"
        )));
    }
    if let Some(f) = frames.iter().find(|f| f.shape() != shape.as_slice()) {
        return Err(value_error(format!("every frame must be {shape:?}, got {:?}", f.shape())));
    }
    let file = File::create(&path).map_err(|e| value_error(format!("cannot create {}: {e}", path.display())))?;
    let fail = |e: gif::EncodingError| value_error(format!("cannot write {}: {e}", path.display()));
    let mut enc = gif::Encoder::new(BufWriter::new(file), w as u16, h as u16, &[]).map_err(fail)?;
    enc.set_repeat(gif::Repeat::Infinite).map_err(fail)?;
    for f in &frames {
        let rgb: Vec<u8> = f.as_array().iter().copied().collect();
        let mut frame = gif::Frame::from_rgb_speed(w as u16, h as u16, &rgb, 10);
        frame.delay = delay_cs;
        enc.write_frame(&frame).map_err(fail)?;
    }
    Ok(())
}

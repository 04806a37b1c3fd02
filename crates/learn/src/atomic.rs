//! Files written whole or not at all: every file a run or a model directory holds (configs,
//! safetensors, checkpoint state) goes to a temporary name beside it, is synced, and is renamed
//! into place, so that a reader (or a run killed mid-write) never sees a partial file.

use std::io::Write;
use std::path::Path;

use crate::error::{LearnError, Result};

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    let mut f = std::fs::File::create(&tmp).map_err(LearnError::io(&tmp))?;
    f.write_all(bytes).map_err(LearnError::io(&tmp))?;
    f.sync_all().map_err(LearnError::io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(LearnError::io(path))
}

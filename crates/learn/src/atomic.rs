//! Files written whole or not at all: every file a run or a model directory holds (configs,
//! safetensors, checkpoint state) goes to a temporary name beside it, is synced, and is renamed
//! into place, so that a reader (or a run killed mid-write) never sees a partial file. A new
//! directory of several files is written the same way as a whole ([`new_dir`]).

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

/// Makes the directory `path` (which must not exist) with `fill`, written into a staging
/// directory beside it (the same parent, so paths relative to `path` hold there too) and renamed
/// into place: a failure leaves no `path` that lacks a file, and the staging directory is removed.
pub fn new_dir(path: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let name = path.file_name().ok_or_else(|| LearnError::corrupt(path, "names no directory"))?;
    let staging = path.with_file_name(format!(".{}.staging-{}", name.to_string_lossy(), std::process::id()));
    let written = std::fs::create_dir_all(&staging)
        .map_err(LearnError::io(&staging))
        .and_then(|()| fill(&staging))
        .and_then(|()| std::fs::rename(&staging, path).map_err(LearnError::io(path)));
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    written
}

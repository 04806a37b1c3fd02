//! The run directory's single-writer lock: `firefront train` holds an exclusive OS advisory
//! lock (`flock` on Unix, `LockFileEx` on Windows, through `fs4`) on `OUT/.lock` for the whole
//! run, so that a second `firefront train` on the same `--out` is refused instead of
//! interleaving its files with the first one's.
//!
//! The lock belongs to the open file, not to the file's existence: the kernel releases it when
//! the holder exits, however it exits (`kill -9`, a crash, a power cut), so the `.lock` file a
//! dead run leaves behind never blocks `--resume`. The file is never deleted (deleting it while
//! another process opens it would let two writers lock two different files); its content —
//! the holder's PID, host and start time — only serves the error message of the refused run.
//! [`crate::train::train`] takes the lock right after creating the output directory.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::error::{LearnError, Result};

/// Name of the lock file inside a run directory.
pub const LOCK_FILE: &str = ".lock";

/// An exclusive lock on a run directory, held until dropped (or the process ends).
#[derive(Debug)]
pub struct RunLock {
    _file: File,
    path: PathBuf,
}

impl RunLock {
    /// Locks `dir` (which must exist) for writing, or fails with [`LearnError::Locked`] naming
    /// the lock file and its holder when another process holds it.
    pub fn acquire(dir: &Path) -> Result<Self> {
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(LearnError::io(&path))?;
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                // The holder writes its line right after locking: give it a moment.
                let mut holder = String::new();
                for _ in 0..20 {
                    holder.clear();
                    let _ = file.seek(SeekFrom::Start(0)).and_then(|_| file.read_to_string(&mut holder));
                    if holder.ends_with('\n') {
                        break;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(50));
                }
                let holder = holder.trim();
                let holder =
                    if holder.is_empty() { "a process that is just starting".to_string() } else { holder.to_string() };
                return Err(LearnError::Locked { path, holder });
            }
            Err(fs4::TryLockError::Error(e)) => return Err(LearnError::Io { path, source: e }),
        }
        let since = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
        let host =
            std::fs::read_to_string("/proc/sys/kernel/hostname").map(|h| h.trim().to_string()).unwrap_or_default();
        let line = format!(
            "pid {}{}, started {} by `firefront train`\n",
            std::process::id(),
            if host.is_empty() { String::new() } else { format!(" on {host}") },
            utc(since)
        );
        let write = |f: &mut File| -> std::io::Result<()> {
            f.set_len(0)?;
            f.seek(SeekFrom::Start(0))?;
            f.write_all(line.as_bytes())?;
            f.sync_all()
        };
        write(&mut file).map_err(LearnError::io(&path))?;
        Ok(Self { _file: file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// `secs` since the Unix epoch as `YYYY-MM-DD HH:MM:SS UTC` (proleptic Gregorian calendar).
fn utc(secs: u64) -> String {
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Howard Hinnant's days-to-civil algorithm.
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem / 60 % 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_writer_is_refused_until_the_first_drops_its_lock() {
        let dir = tempfile::tempdir().unwrap();
        let first = RunLock::acquire(dir.path()).unwrap();
        assert_eq!(first.path(), dir.path().join(LOCK_FILE));
        let e = RunLock::acquire(dir.path()).unwrap_err().to_string();
        assert!(e.contains(".lock") && e.contains(&format!("pid {}", std::process::id())), "{e}");
        drop(first);
        // The file stays behind, but an unheld lock file does not block.
        assert!(dir.path().join(LOCK_FILE).is_file());
        RunLock::acquire(dir.path()).unwrap();
    }

    #[test]
    fn utc_formats_known_instants() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc(1_765_731_661), "2025-12-14 17:01:01 UTC");
    }
}

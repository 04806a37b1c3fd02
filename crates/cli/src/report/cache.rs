//! The evaluation cache of `firefront report` and `firefront suite` (`--cache DIR`): each
//! evaluation's [`EvalReport`] kept as one JSON file, so that an interrupted report loses only
//! the evaluation it was running, and a report run again after a model was added evaluates only
//! that model.
//!
//! An entry is found by what decides its numbers: this binary (a hash of the executable's bytes,
//! so any rebuild starts afresh: a changed simulator never meets an old result), the policy
//! (its name, and for a model the bytes of the `config.toml` and `model.safetensors` it loads),
//! the spreading rule, the whole world the evaluation runs (the resolved [`EnvConfig`], scenario
//! ranges included) and the seeds. That text is the entry's key; the file is named by its hash
//! and holds the key itself, compared in full on every read, so a hash collision is a miss and
//! never a wrong result. Thread counts do not enter: an evaluation's episodes depend only on
//! their seeds. A file that cannot be read back (a run killed while writing it, another
//! format) is a miss too; entries are written to a temporary file and renamed into place.

use std::hash::Hasher;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use firefront_sim::EnvConfig;
use firefront_sim::evaluation::EvalReport;
use serde::{Deserialize, Serialize};

/// One cached evaluation on disk.
#[derive(Serialize, Deserialize)]
struct Entry {
    key: String,
    report: EvalReport,
}

/// A directory of cached evaluations for this binary.
#[derive(Debug, Clone)]
pub struct EvalCache {
    dir: PathBuf,
    /// Hash of this executable's bytes.
    binary: u64,
}

/// SipHash (std's, with its fixed keys) of some byte strings, each prefixed by its length.
fn hash_of(parts: &[&[u8]]) -> u64 {
    let mut h = std::hash::DefaultHasher::new();
    for p in parts {
        h.write_usize(p.len());
        h.write(p);
    }
    h.finish()
}

impl EvalCache {
    /// The cache in `dir` (made if missing) for the running executable.
    pub fn open(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create the cache directory {}", dir.display()))?;
        let exe = std::env::current_exe().context("cannot find this executable, to key the evaluation cache")?;
        let bytes = std::fs::read(&exe).with_context(|| format!("cannot read {}", exe.display()))?;
        Ok(Self { dir: dir.to_path_buf(), binary: hash_of(&[&bytes]) })
    }

    /// The key of `policy` (a built-in name or a model path) in `config` with `spread` on `seeds`.
    pub fn key(&self, policy: &str, spread: Option<u32>, config: &EnvConfig, seeds: &[u64]) -> Result<String> {
        let path = Path::new(policy);
        let model = if firefront_sim::policy::builtin(policy).is_some() || !path.exists() {
            "built-in".to_string()
        } else {
            let dir = if path.is_dir() { path } else { path.parent().unwrap_or(Path::new(".")) };
            let read = |name: &str| {
                let file = dir.join(name);
                std::fs::read(&file).with_context(|| format!("cannot read {}", file.display()))
            };
            let (config, weights) = (read("config.toml")?, read("model.safetensors")?);
            format!("{:016x}", hash_of(&[&config, &weights]))
        };
        Ok(format!(
            "binary {:016x}\npolicy {policy}\nmodel {model}\nspread {spread:?}\nseeds {seeds:?}\nworld {config:?}\n",
            self.binary
        ))
    }

    fn file(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{:016x}.json", hash_of(&[key.as_bytes()])))
    }

    /// The evaluation kept under `key`, if any.
    pub fn get(&self, key: &str) -> Option<EvalReport> {
        let text = std::fs::read(self.file(key)).ok()?;
        let entry: Entry = serde_json::from_slice(&text).ok()?;
        (entry.key == key).then_some(entry.report)
    }

    /// Keeps `report` under `key` (written to a temporary file, then renamed into place).
    pub fn put(&self, key: &str, report: &EvalReport) -> Result<()> {
        let file = self.file(key);
        let tmp = file.with_extension(format!("json.tmp{}", std::process::id()));
        let entry = Entry { key: key.to_string(), report: report.clone() };
        let text = serde_json::to_vec(&entry).context("cannot encode an evaluation for the cache")?;
        std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &file).with_context(|| format!("cannot write {}", file.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A report read back is the report written, every f64 to the bit; another key misses.
    #[test]
    fn an_entry_reads_back_bit_for_bit_under_its_own_key_only() {
        let dir = std::env::temp_dir().join(format!("firefront-cache-test-{}", std::process::id()));
        let cache = EvalCache::open(&dir).unwrap();
        let config = EnvConfig::default();
        let seeds = [1_000_000_000, 1_000_000_001];
        let key = cache.key("heuristic", None, &config, &seeds).unwrap();
        let factory = || firefront_sim::policy::builtin("heuristic").unwrap();
        let report = firefront_sim::evaluation::evaluate(&config, &factory, &seeds, 1, false, &|| ()).unwrap();
        assert!(cache.get(&key).is_none());
        cache.put(&key, &report).unwrap();
        let back = cache.get(&key).expect("a hit");
        assert_eq!(serde_json::to_string(&back).unwrap(), serde_json::to_string(&report).unwrap());
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.scores), bits(&report.scores));
        assert_eq!(bits(&back.fire_miss_sd), bits(&report.fire_miss_sd));
        assert_eq!(back.summary.all.to_bits(), report.summary.all.to_bits());
        let other = cache.key("heuristic", None, &config, &seeds[..1]).unwrap();
        assert!(cache.get(&other).is_none());
        // A damaged file is a miss, not an error.
        std::fs::write(cache.file(&key), b"{").unwrap();
        assert!(cache.get(&key).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

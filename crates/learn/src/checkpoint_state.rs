//! A checkpoint's files as they are read and checked, without libtorch: `state.json` (the
//! [`TrainState`], its version, the CRC-32C of every other file, the counters and the replay
//! samplers' generator states) and where a run's checkpoints lie. `crate::train::checkpoint`
//! writes checkpoints and restores a learner from them on top of this (and re-exports it); it is
//! apart so that the parsing builds without the `torch` feature, for the `cargo fuzz` targets
//! (fuzz/).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::error::{LearnError, Result};

/// Version of the checkpoint layout.
pub const VERSION: u32 = 1;

/// The training state besides tensors and replay, as stored in `state.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Checkpoint layout version.
    pub version: u32,
    /// Training episodes completed.
    pub episode: u64,
    /// Frames played.
    pub frames: u64,
    /// Gradient steps taken.
    pub grad_steps: u64,
    /// Replay-ratio accumulator.
    pub credit: f64,
    /// Adam updates taken.
    pub adam_step: i64,
    /// Seed of the replay sampler's ChaCha8 generator, hex.
    pub rng_seed: String,
    /// Its stream.
    pub rng_stream: u64,
    /// Its word position (a u128, decimal).
    pub rng_word_pos: String,
    /// Generator states of INDI's learners `1 …` (learner 0's is above).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub more_rngs: Vec<RngState>,
    /// The light checkpoint only: frames each replay memory held (learner by learner, team
    /// size by team size, as `Learner::replay_lens` lists them), which a run resumed from it
    /// refills; empty in the full checkpoint.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replay_lens: Vec<u64>,
    /// Best validation score so far.
    pub best_validation: Option<f64>,
    /// Training wall-clock seconds so far (over all sessions).
    pub wall_seconds: f64,
    /// The run's config, TOML.
    pub config: String,
    /// CRC-32C of each other file of the checkpoint.
    pub files: BTreeMap<String, u32>,
}

impl TrainState {
    /// Checks the counters a resumed run continues from: the replay-ratio credit in
    /// `[0, 64]`, the episode, frame, gradient-step and Adam-step counters in `[0, 2^53]`;
    /// `state_path` names the file in the error.
    pub fn check_counters(&self, state_path: &Path) -> Result<()> {
        // Found by tests/fuzz_loaders.rs: a huge credit hung the next episode's gradient-step loop;
        // a non-ASCII rng seed panicked in the hex slicing (RngState::restore checks it).
        if !(self.credit.is_finite() && (0.0..=64.0).contains(&self.credit)) {
            return Err(LearnError::corrupt(state_path, "credit (the replay-ratio accumulator) must be in [0, 64]"));
        }
        // Found by the fuzzer too: counters near u64::MAX overflowed in the next step. No run comes
        // near 2^53 frames or steps.
        const COUNTER_MAX: u64 = 1 << 53;
        if self.frames > COUNTER_MAX
            || self.grad_steps > COUNTER_MAX
            || self.episode > COUNTER_MAX
            || !(0..1 << 53).contains(&self.adam_step)
        {
            return Err(LearnError::corrupt(
                state_path,
                "episode, frame, gradient-step and Adam-step counters must be in [0, 2^53]",
            ));
        }
        Ok(())
    }
}

/// A ChaCha8 generator's state, as stored in `state.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RngState {
    /// Seed, hex.
    pub seed: String,
    /// Stream.
    pub stream: u64,
    /// Word position (a u128, decimal).
    pub word_pos: String,
}

impl RngState {
    /// The state of `rng`.
    pub fn of(rng: &ChaCha8Rng) -> Self {
        Self {
            seed: rng.get_seed().iter().map(|b| format!("{b:02x}")).collect(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// The generator of this state; `state_path` names the file in the error.
    pub fn restore(&self, state_path: &Path) -> Result<ChaCha8Rng> {
        let bad = |why: &str| LearnError::corrupt(state_path, why.to_string());
        if !self.seed.is_ascii() || self.seed.len() != 64 {
            return Err(bad("rng seed must be 32 bytes of hex"));
        }
        let seed_bytes: Vec<u8> = (0..32)
            .map(|i| u8::from_str_radix(&self.seed[2 * i..2 * i + 2], 16))
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad("bad rng seed"))?;
        let seed: [u8; 32] = seed_bytes.try_into().map_err(|_| bad("rng seed must be 32 bytes"))?;
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos.parse().map_err(|_| bad("bad rng word position"))?);
        Ok(rng)
    }
}

/// CRC-32C of the file at `path`.
pub(crate) fn crc_of(path: &Path) -> Result<u32> {
    let bytes = std::fs::read(path).map_err(LearnError::io(path))?;
    Ok(crc32c::crc32c(&bytes))
}

/// Which of a run's two checkpoints: the full one (with the replay memories, exact) or the
/// light one beside it (without them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `OUT/checkpoint/`: everything, a resumed run is exact.
    Full,
    /// `OUT/checkpoint-light/`: everything but the replay memories.
    Light,
}

impl Kind {
    /// The directory's name in the run directory.
    pub fn dir_name(self) -> &'static str {
        match self {
            Kind::Full => "checkpoint",
            Kind::Light => "checkpoint-light",
        }
    }
}

/// Paths of a run's checkpoint directory of `kind`, its temporary and its previous version.
pub(crate) fn dirs(out: &Path, kind: Kind) -> (PathBuf, PathBuf, PathBuf) {
    let name = kind.dir_name();
    (out.join(name), out.join(format!("{name}.tmp")), out.join(format!("{name}.old")))
}

/// Whether `out` holds a full checkpoint (complete or being replaced).
pub fn exists(out: &Path) -> bool {
    exists_of(out, Kind::Full)
}

/// Whether `out` holds a checkpoint of `kind` (complete or being replaced).
pub fn exists_of(out: &Path, kind: Kind) -> bool {
    let (cur, _, old) = dirs(out, kind);
    cur.join("state.json").is_file() || old.join("state.json").is_file()
}

/// Reads `out`'s (full) checkpoint state and verifies every file's CRC; returns the directory too.
pub fn read_state(out: &Path) -> Result<(PathBuf, TrainState)> {
    read_state_of(out, Kind::Full)
}

/// [`read_state`] of the checkpoint of `kind`.
pub fn read_state_of(out: &Path, kind: Kind) -> Result<(PathBuf, TrainState)> {
    let (cur, _, old) = dirs(out, kind);
    let dir = if cur.join("state.json").is_file() {
        cur
    } else if old.join("state.json").is_file() {
        old
    } else {
        let why = format!("no checkpoint here (expected {}/state.json)", kind.dir_name());
        return Err(LearnError::corrupt(out, why));
    };
    let path = dir.join("state.json");
    let text = std::fs::read(&path).map_err(LearnError::io(&path))?;
    let state: TrainState =
        serde_json::from_slice(&text).map_err(|e| LearnError::corrupt(&path, format!("unreadable state: {e}")))?;
    if state.version != VERSION {
        return Err(LearnError::corrupt(&path, format!("checkpoint version {} is not {VERSION}", state.version)));
    }
    for (f, &crc) in &state.files {
        let p = dir.join(f);
        if !p.is_file() {
            return Err(LearnError::corrupt(&p, "file missing"));
        }
        let got = crc_of(&p)?;
        if got != crc {
            return Err(LearnError::corrupt(
                &p,
                format!("CRC-32C {got:08x} does not match the recorded {crc:08x} (truncated or altered)"),
            ));
        }
    }
    Ok((dir, state))
}

/// The config a checkpoint was written with.
pub fn config_of(state: &TrainState) -> Result<TrainConfig> {
    TrainConfig::from_toml_str(&state.config, Path::new("checkpoint/state.json"))
}

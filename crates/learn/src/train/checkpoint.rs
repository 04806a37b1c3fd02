//! Checkpoints: everything a killed run needs to continue exactly as if it had not stopped.
//!
//! `OUT/checkpoint/` holds
//!
//! | file | what |
//! |---|---|
//! | `online.safetensors` | online network(s) (weights and batch-norm running statistics) and QMIX's mixer |
//! | `target.safetensors` | target network(s) and mixer |
//! | `adam.safetensors` | Adam moments `m.<param>`, `v.<param>` |
//! | `replay.bin` | the whole replay memory ([`crate::replay::ReplayMemory::save`]); INDI's learners `1 …` in `replay.<i>.bin`; with a team-size curriculum, the memory of the `j`-th size (`j ≥ 1`) in `replay.0.size<j>.bin` |
//! | `state.json` | counters (episodes, frames, gradient steps, Adam step, replay-ratio credit), the replay samplers' generator states, best validation score, the config, and the CRC-32C of every other file |
//!
//! Variables are named as in a model directory: a single network's by position (`conv0.weight`),
//! INDI's with an `agent<i>.` prefix, QMIX's mixer with `mixer.`.
//!
//! Checkpoints are taken between episodes, so no environment state is needed: training
//! episode `e`'s seed and exploration stream depend only on the run seed and `e`. The replay
//! memory is saved too, which is what makes a resumed run identical to an uninterrupted one;
//! it costs about [`crate::replay::ReplayMemory::bytes`] of disk.
//!
//! Beside it, `OUT/checkpoint-light/` holds the same files and state without the replay
//! memories (`online`, `target` and `adam.safetensors` and `state.json`: a few MB, where the
//! full checkpoint of a large memory takes GBs), written at the same episodes
//! ([`save`] writes both). A run whose full checkpoint is lost resumes from it
//! ([`load_light`]): its networks, optimiser, counters (so the ε schedule) and generators
//! continue where they were, but its replay memory starts empty and is refilled by the
//! resumed policy (`firefront train --resume`, [`mod@crate::train`]), so the resumed run is not
//! the uninterrupted one bit for bit; the full checkpoint stays the exact path.
//!
//! Writing is atomic: the files go to `OUT/checkpoint.tmp/`, the old checkpoint is renamed to
//! `OUT/checkpoint.old/`, the new one into place, and the old one removed; a crash at any point
//! leaves a complete checkpoint under one of the two names, which [`load`] finds. A missing,
//! truncated or altered file fails its CRC check with an error naming it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::atomic::write_atomic;
use crate::backend::{Buffer, UnitState};
use crate::config::TrainConfig;
use crate::dqn::Learner;
use crate::error::{LearnError, Result};
use crate::safetensors;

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
    /// size by team size, as [`Learner::replay_lens`] lists them), which a run resumed from it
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
    fn of(rng: &ChaCha8Rng) -> Self {
        Self {
            seed: rng.get_seed().iter().map(|b| format!("{b:02x}")).collect(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    fn restore(&self, state_path: &Path) -> Result<ChaCha8Rng> {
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

fn crc_of(path: &Path) -> Result<u32> {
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
fn dirs(out: &Path, kind: Kind) -> (PathBuf, PathBuf, PathBuf) {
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

/// Writes a checkpoint of `learner` after `episode` episodes into `out/checkpoint/`, then
/// the light one (the same without the replay memories) into `out/checkpoint-light/`.
pub fn save(
    out: &Path,
    learner: &Learner,
    episode: u64,
    best_validation: Option<f64>,
    wall_seconds: f64,
) -> Result<()> {
    for kind in [Kind::Full, Kind::Light] {
        save_kind(out, kind, learner, episode, best_validation, wall_seconds)?;
    }
    Ok(())
}

/// Writes the checkpoint of `kind` (the replay memories only in the full one).
fn save_kind(
    out: &Path,
    kind: Kind,
    learner: &Learner,
    episode: u64,
    best_validation: Option<f64>,
    wall_seconds: f64,
) -> Result<()> {
    let (cur, tmp, old) = dirs(out, kind);
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(LearnError::io(&tmp))?;
    }
    std::fs::create_dir_all(&tmp).map_err(LearnError::io(&tmp))?;
    let states = learner.states();
    let all =
        |part: fn(&UnitState) -> &Vec<Buffer>| -> Vec<Buffer> { states.iter().flat_map(|s| part(s).clone()).collect() };
    safetensors::write(&tmp.join("online.safetensors"), &all(|s| &s.online))?;
    safetensors::write(&tmp.join("target.safetensors"), &all(|s| &s.target))?;
    safetensors::write(&tmp.join("adam.safetensors"), &all(|s| &s.moments))?;
    let mut names = vec!["online.safetensors".to_string(), "target.safetensors".into(), "adam.safetensors".into()];
    for (k, u) in learner.units.iter().enumerate().filter(|_| kind == Kind::Full) {
        for (i, r) in u.replays.iter().enumerate() {
            let name = replay_file(k, i);
            r.save(&tmp.join(&name))?;
            names.push(name);
        }
    }
    let mut files = BTreeMap::new();
    for f in names {
        let crc = crc_of(&tmp.join(&f))?;
        files.insert(f, crc);
    }
    let rng = RngState::of(&learner.units[0].rng);
    let state = TrainState {
        version: VERSION,
        episode,
        frames: learner.frames,
        grad_steps: learner.grad_steps,
        credit: learner.credit,
        adam_step: states[0].adam_step,
        rng_seed: rng.seed,
        rng_stream: rng.stream,
        rng_word_pos: rng.word_pos,
        more_rngs: learner.units[1..].iter().map(|u| RngState::of(&u.rng)).collect(),
        replay_lens: if kind == Kind::Light { learner.replay_lens() } else { Vec::new() },
        best_validation,
        wall_seconds,
        config: learner.cfg.to_toml(),
        files,
    };
    let json = serde_json::to_vec_pretty(&state).expect("the state serialises");
    write_atomic(&tmp.join("state.json"), &json)?;
    if cur.exists() {
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(LearnError::io(&old))?;
        }
        std::fs::rename(&cur, &old).map_err(LearnError::io(&cur))?;
    }
    std::fs::rename(&tmp, &cur).map_err(LearnError::io(&cur))?;
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(LearnError::io(&old))?;
    }
    Ok(())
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

/// Restores `learner` (freshly built from the same config) from `out`'s checkpoint; returns
/// the state (episodes done, best validation, wall time).
pub fn load(out: &Path, learner: &mut Learner) -> Result<TrainState> {
    load_of(out, Kind::Full, learner)
}

/// Restores `learner` (freshly built from the same config) from `out`'s light checkpoint:
/// as [`load`], but its replay memories stay as they are (empty in a fresh learner).
pub fn load_light(out: &Path, learner: &mut Learner) -> Result<TrainState> {
    load_of(out, Kind::Light, learner)
}

fn load_of(out: &Path, kind: Kind, learner: &mut Learner) -> Result<TrainState> {
    let (dir, state) = read_state_of(out, kind)?;
    let state_path = dir.join("state.json");
    if state.more_rngs.len() + 1 != learner.units.len() {
        return Err(LearnError::corrupt(
            &state_path,
            format!("{} replay generators for {} learners", state.more_rngs.len() + 1, learner.units.len()),
        ));
    }
    let memories = learner.replay_lens();
    if kind == Kind::Light
        && (state.replay_lens.len() != memories.len()
            || state.replay_lens.iter().any(|&n| n > learner.cfg.replay.capacity as u64))
    {
        return Err(LearnError::corrupt(
            &state_path,
            format!(
                "the light checkpoint needs the sizes of {} replay memories, each at most replay.capacity",
                memories.len()
            ),
        ));
    }
    let adam_path = dir.join("adam.safetensors");
    // Found by tests/fuzz_loaders.rs: a huge credit hung the next episode's gradient-step loop;
    // a non-ASCII rng seed panicked in the hex slicing (RngState::restore checks it).
    if !(state.credit.is_finite() && (0.0..=64.0).contains(&state.credit)) {
        return Err(LearnError::corrupt(&state_path, "credit (the replay-ratio accumulator) must be in [0, 64]"));
    }
    // Found by the fuzzer too: counters near u64::MAX overflowed in the next step. No run comes
    // near 2^53 frames or steps.
    const COUNTER_MAX: u64 = 1 << 53;
    if state.frames > COUNTER_MAX
        || state.grad_steps > COUNTER_MAX
        || state.episode > COUNTER_MAX
        || !(0..1 << 53).contains(&state.adam_step)
    {
        return Err(LearnError::corrupt(
            &state_path,
            "episode, frame, gradient-step and Adam-step counters must be in [0, 2^53]",
        ));
    }
    let files = UnitState {
        online: safetensors::read(&dir.join("online.safetensors"))?,
        target: safetensors::read(&dir.join("target.safetensors"))?,
        moments: safetensors::read(&adam_path)?,
        adam_step: state.adam_step,
    };
    let first =
        RngState { seed: state.rng_seed.clone(), stream: state.rng_stream, word_pos: state.rng_word_pos.clone() };
    for (k, u) in learner.units.iter_mut().enumerate() {
        u.set_state(&files)
            .map_err(|e| LearnError::corrupt(&dir, format!("{e}: the checkpoint is not of this network config")))?;
        for (i, r) in u.replays.iter_mut().enumerate().filter(|_| kind == Kind::Full) {
            r.load(&dir.join(replay_file(k, i)))?;
        }
        u.rng = if k == 0 { &first } else { &state.more_rngs[k - 1] }.restore(&state_path)?;
    }
    learner.frames = state.frames;
    learner.grad_steps = state.grad_steps;
    learner.credit = state.credit;
    Ok(state)
}

/// File of learner `k`'s replay memory of team size `i` (in [`TrainConfig::team_sizes`]'
/// order) in a checkpoint.
fn replay_file(k: usize, i: usize) -> String {
    match (k, i) {
        (0, 0) => "replay.bin".into(),
        (k, 0) => format!("replay.{k}.bin"),
        (k, i) => format!("replay.{k}.size{i}.bin"),
    }
}

/// The config a checkpoint was written with.
pub fn config_of(state: &TrainState) -> Result<TrainConfig> {
    TrainConfig::from_toml_str(&state.config, Path::new("checkpoint/state.json"))
}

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
use std::path::Path;

use crate::atomic::write_atomic;
use crate::backend::{Buffer, UnitState};
pub use crate::checkpoint_state::{
    Kind, RngState, TrainState, VERSION, config_of, exists, exists_of, read_state, read_state_of,
};
use crate::checkpoint_state::{crc_of, dirs};
use crate::dqn::Learner;
use crate::error::{LearnError, Result};
use crate::safetensors;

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
    state.check_counters(&state_path)?;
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

//! The checkpoint (`OUT/checkpoint/` or `OUT/checkpoint-light/`: `state.json`, three
//! safetensors files, `replay.bin`), read as `firefront train --resume` reads it, without
//! libtorch: `read_state_of` (the state, its version, every file's CRC-32C), `config_of`, the
//! learner-count and light-checkpoint checks of `checkpoint::load`, `TrainState::check_counters`,
//! the three safetensors files imported into the native learner of the run (each unit's
//! variables by its prefix, `UnitState::of_prefix`, as `Unit::set_state` does), the replay memories loaded, the samplers'
//! generators restored. The input is a directory (`firefront_fuzz::checkpoint_files`: a flags
//! byte, whether to rewrite the recorded CRCs to match and which checkpoint, then the files).
//! Any input is read or is a `LearnError`, never a panic.
#![no_main]

use firefront_fuzz::{checkpoint_files, replay_memory, scratch};
use firefront_learn::backend::native::NativeLearner;
use firefront_learn::backend::{QLearner, UnitState};
use firefront_learn::checkpoint_state::{Kind, config_of, read_state_of};
use firefront_learn::safetensors;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (flags, files) = checkpoint_files(data);
    let kind = if flags & 2 == 2 { Kind::Light } else { Kind::Full };
    let out = scratch("checkpoint").join("run");
    let files: Vec<(&str, &[u8])> = files.iter().map(|(f, b)| (*f, b.as_slice())).collect();
    if out.exists() {
        std::fs::remove_dir_all(&out).expect("clear the scratch run");
    }
    firefront_fuzz::write_dir(&out.join(kind.dir_name()), &files);
    let _ = read(&out, kind);
});

fn read(out: &std::path::Path, kind: Kind) -> Option<()> {
    let (dir, state) = read_state_of(out, kind).ok()?;
    let cfg = config_of(&state).ok()?;
    let state_path = dir.join("state.json");
    let units = cfg.method.networks(cfg.env.uav.agents);
    if state.more_rngs.len() + 1 != units {
        return None;
    }
    let sizes = cfg.team_sizes();
    let memories = units * sizes.len();
    if kind == Kind::Light
        && (state.replay_lens.len() != memories || state.replay_lens.iter().any(|&n| n > cfg.replay.capacity as u64))
    {
        return None;
    }
    state.check_counters(&state_path).ok()?;
    let files = UnitState {
        online: safetensors::read(&dir.join("online.safetensors")).ok()?,
        target: safetensors::read(&dir.join("target.safetensors")).ok()?,
        moments: safetensors::read(&dir.join("adam.safetensors")).ok()?,
        adam_step: state.adam_step,
    };
    let arch = cfg.arch().ok()?;
    if arch.n_params > 2_000_000 {
        return None;
    }
    for k in 0..units {
        let prefix = if units > 1 { format!("agent{k}.") } else { String::new() };
        let mine = files.of_prefix(&prefix);
        let mut learner = NativeLearner::for_run(&cfg).ok()?;
        learner.import(&mine).ok()?;
        if kind == Kind::Full {
            for (i, &n) in sizes.iter().enumerate() {
                let mut memory = replay_memory(&cfg, k, n)?;
                memory.load(&dir.join(replay_file(k, i))).ok()?;
            }
        }
        let rng = if k == 0 {
            firefront_learn::checkpoint_state::RngState {
                seed: state.rng_seed.clone(),
                stream: state.rng_stream,
                word_pos: state.rng_word_pos.clone(),
            }
        } else {
            state.more_rngs[k - 1].clone()
        };
        rng.restore(&state_path).ok()?;
    }
    Some(())
}

/// File of learner `k`'s replay memory of team size `i` (as `checkpoint::replay_file`).
fn replay_file(k: usize, i: usize) -> String {
    match (k, i) {
        (0, 0) => "replay.bin".into(),
        (k, 0) => format!("replay.{k}.bin"),
        (k, i) => format!("replay.{k}.size{i}.bin"),
    }
}

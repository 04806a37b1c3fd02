//! The replay memory's file (`replay.bin`, `ReplayMemory::load`, read on `firefront train
//! --resume`). The layout is fixed by the config, so the target loads into the memory of one of
//! two fixed tiny runs (`fuzz/seeds/`), picked by the input's first byte: MSTA with one
//! fixed-wing UAV (0), QMIX with two multi-copters under restricted communication, position
//! error and UAV losses (1: per-UAV maps, believed poses, presence, the global state). Any
//! input loads or is a `LearnError`, never a panic; a memory that loads samples batches (the
//! run's n-step returns), and saves and loads again.
#![no_main]

use std::path::Path;
use std::sync::OnceLock;

use firefront_fuzz::{replay_memory, scratch};
use firefront_learn::TrainConfig;
use firefront_learn::replay::{Batch, ReplayMemory};
use libfuzzer_sys::fuzz_target;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const CONFIGS: [&str; 2] = [include_str!("../seeds/tiny-msta.toml"), include_str!("../seeds/tiny-qmix-world.toml")];

fn memories() -> &'static [(TrainConfig, ReplayMemory); 2] {
    static M: OnceLock<[(TrainConfig, ReplayMemory); 2]> = OnceLock::new();
    M.get_or_init(|| {
        CONFIGS.map(|text| {
            let cfg = TrainConfig::from_toml_str(text, Path::new("seeds")).expect("the seed config");
            let memory = replay_memory(&cfg, 0, cfg.env.uav.agents).expect("a small memory");
            (cfg, memory)
        })
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, file)) = data.split_first() else { return };
    let (cfg, fresh) = &memories()[which as usize % 2];
    let path = scratch("replay").join("replay.bin");
    std::fs::write(&path, file).expect("write the scratch file");
    let mut memory = fresh.clone();
    if memory.load(&path).is_err() {
        return;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(u64::from(which));
    let mut batch = Batch::default();
    for _ in 0..3 {
        memory.sample(cfg.dqn.batch_size, cfg.dqn.n_step, cfg.dqn.gamma, &mut rng, &mut batch);
    }
    let again = scratch("replay").join("again.bin");
    memory.save(&again).expect("a loaded memory saves");
    let mut reread = fresh.clone();
    reread.load(&again).expect("a saved memory loads");
});

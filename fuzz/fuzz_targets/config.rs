//! The training config (`TrainConfig::from_toml_str`, what `firefront train --config`, model
//! directories and checkpoints read): any input is a config or a `LearnError`, never a panic;
//! an accepted config survives the `to_toml` round trip that model directories and checkpoints
//! rely on, and its network description builds.
#![no_main]

use std::path::Path;

use firefront_learn::TrainConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(cfg) = TrainConfig::from_toml_str(text, Path::new("fuzz.toml")) else { return };
    let again = TrainConfig::from_toml_str(&cfg.to_toml(), Path::new("round-trip.toml"))
        .expect("an accepted config reads back from its to_toml");
    assert_eq!(again, cfg, "the to_toml round trip changes the config");
    let _ = cfg.arch();
    let _ = cfg.team_sizes();
});

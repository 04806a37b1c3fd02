//! Named presets, as config values (the shipped `configs/*.toml` spell the same values out).
//!
//! - **paper**: [`TrainConfig::default`] — SPEC §6 exactly: the 2 × 100 × 100 observation,
//!   3 × 50 dense on the vector, 4 × (conv 3×3×32 + max-pool 2×2), dense 256.
//! - **cpu**: a cheaper observation (a full-resolution-ish local view plus a coarse global one)
//!   and a narrower network, so that one CPU core trains a useful policy in about an hour.
//! - **tiny**: for tests only ([`tiny_network`], and [`tiny`]: a whole run that trains in a second).

use firefront_sim::{ObservationConfig, UavKind};

use crate::config::{NetworkConfig, TrainConfig};

/// The paper preset for MSTA with `kind`.
pub fn paper(kind: UavKind) -> TrainConfig {
    let mut c = TrainConfig::default();
    c.env.uav.kind = kind;
    c
}

/// Observation of the CPU preset: 16 × 16 pixels at 2 cells per pixel (a 32-cell local window:
/// the 20-cell sensor footprint and its surroundings) and at 8 cells per pixel (a 128-cell
/// window: the whole forest from anywhere in it).
pub fn cpu_observation() -> ObservationConfig {
    ObservationConfig { size: 16, scales: vec![2, 8] }
}

/// Network of the CPU preset: the paper's structure, narrower and with three blocks, with the
/// pose features of [`crate::net::features`].
pub fn cpu_network() -> NetworkConfig {
    NetworkConfig {
        conv_channels: vec![16, 32, 32],
        head_layers: vec![128],
        vector_layers: vec![32, 32],
        pose_input: true,
        ..NetworkConfig::default()
    }
}

/// A tiny network for tests (on an 8-pixel observation).
pub fn tiny_network() -> NetworkConfig {
    NetworkConfig {
        conv_channels: vec![4, 4],
        head_layers: vec![16],
        vector_layers: vec![8],
        pose_input: true,
        ..NetworkConfig::default()
    }
}

/// The CPU preset for MSTA with `kind` (the run length and schedule are in the config files).
pub fn cpu(kind: UavKind) -> TrainConfig {
    let mut c = paper(kind);
    c.env.observation = cpu_observation();
    c.network = cpu_network();
    c
}

/// A whole tiny run for tests: 8-pixel observation, [`tiny_network`], 40-step episodes, replay
/// of 1000, 6 episodes validated and checkpointed every 2, one thread.
pub fn tiny(kind: UavKind) -> TrainConfig {
    let mut c = paper(kind);
    c.env.observation = ObservationConfig { size: 8, scales: vec![4] };
    c.env.episode.length = 40;
    c.network = tiny_network();
    c.dqn.batch_size = 16;
    c.dqn.learning_starts = 30;
    c.dqn.replay_ratio = 0.5;
    c.dqn.target_update_every = 10;
    c.exploration.hold_frames = 20;
    c.exploration.mid_frames = 100;
    c.exploration.end_frames = 200;
    c.replay.capacity = 1000;
    c.replay.keyframe_every = 8;
    c.train.episodes = 6;
    c.train.eval_every = 2;
    c.train.eval_episodes = 2;
    c.train.eval_agents = 2;
    c.train.checkpoint_every = 2;
    c.train.threads = 1;
    c
}

//! Seeds: which random stream draws what, and which episode seeds are for training and testing.
//!
//! An episode seed seeds a ChaCha8 generator; each concern reads its own stream of it, so that
//! the fire is the same whatever the UAVs, the policy or the team size, and a UAV's start pose is
//! the same whatever the policy. Seed ranges keep training, validation and test episodes apart:
//! `firefront eval` defaults to the test range, training draws only from the training range.

use std::ops::Range;

/// Stream of the fire: fuel, the initial wind, the ignitions of every step.
pub const FIRE_STREAM: u64 = 0;
/// Stream of the UAV start poses.
pub const START_STREAM: u64 = 1;
/// Stream of a stochastic policy (e.g. `random`), one per episode.
pub const POLICY_STREAM: u64 = 2;
/// Stream of a learner's exploration (ε-greedy), one per episode.
pub const EXPLORATION_STREAM: u64 = 3;
/// Stream of the communication links (SPEC §8): one draw per pair of UAVs at reset and after
/// every step, whatever the poses, so the links never shift the other streams.
pub const COMM_STREAM: u64 = 4;
/// Stream of the sensor's errors (SPEC §10), drawn only when the sensor is noisy: one uniform
/// per report of a burning cell, and one per false alarm (the gap to the next, geometric).
pub const SENSOR_STREAM: u64 = 5;
/// Stream of the UAVs' position errors (SPEC §10): two normals per UAV at reset and after
/// every step.
pub const LOCALISATION_STREAM: u64 = 6;
/// Stream of the action noise (SPEC §10): two uniforms per UAV and step.
pub const ACTION_NOISE_STREAM: u64 = 7;
/// Stream of the multi-copters' wind drift (SPEC §10): one uniform per UAV and step.
pub const DRIFT_STREAM: u64 = 8;
/// Stream of the UAV losses (SPEC §10): one uniform per UAV and step.
pub const LOSS_STREAM: u64 = 13;
/// Stream of a scenario's per-episode draws of its `[lo, hi]` ranges (SPEC §10), one per range
/// in key order.
pub const SCENARIO_STREAM: u64 = 14;
/// Stream of the wind changes (SPEC §10, `fire.wind_change`): three draws after every fire step
/// (change or not, speed, direction), only when the key is above 0.
pub const WIND_CHANGE_STREAM: u64 = 9;
/// Stream of the positions of the initial fire blocks after the first (SPEC §10, `fire.ignitions`).
pub const IGNITION_STREAM: u64 = 10;
/// Stream of the fire breaks (SPEC §10, `fire.breaks`): a point and an angle per break.
pub const BREAK_STREAM: u64 = 11;
/// Stream of the κ field (SPEC §10, `fire.kappa_variation`): its white noise.
pub const KAPPA_STREAM: u64 = 12;

/// Episode seeds used for training.
pub const TRAIN_SEEDS: Range<u64> = 0..1_000_000_000;
/// Episode seeds of the periodic greedy evaluation during training.
pub const VALIDATION_SEEDS: Range<u64> = 2_000_000_000..3_000_000_000;
/// Episode seeds of the test set: `firefront eval` starts at `TEST_SEEDS.start` by default.
pub const TEST_SEEDS: Range<u64> = 1_000_000_000..2_000_000_000;

/// A generator for one stream of one episode seed.
pub fn stream(seed: u64, stream: u64) -> rand_chacha::ChaCha8Rng {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

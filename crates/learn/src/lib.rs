//! # firefront-learn: deep Q-learning for wildfire front monitoring
//!
//! The learning side of the paper (SPEC §6): the Q-network, a compact replay memory, double
//! DQN with a target network, Adam and a Huber loss, the ε schedule, and training runs with
//! logs, validation and checkpoints; the methods of paper Table 3 — MSTA (train one UAV alone,
//! deploy N copies), INDI, JOINT and VDN — and QMIX, as small pieces on that one learner.
//!
//! | module | what |
//! |---|---|
//! | [`config`] | the TOML training config (paper preset as default) |
//! | [`presets`] | paper / cpu / tiny presets as config values |
//! | [`method`] | the methods of Table 3 and where they differ, one file each |
//! | [`features`] | what the network's vector input holds |
//! | [`network`] | the Q-network |
//! | [`controller`] | how a method's network(s) see the team and act (per UAV, joint) |
//! | [`mixer`] | how the UAVs' Q-values are combined (none, VDN's sum, QMIX) |
//! | [`native`] | a native CPU forward/backward of the Q-network and the gradient step on it |
//! | [`state`] | the global state QMIX's mixer sees |
//! | [`curriculum`] | `train.init_from`: a team method started from an MSTA model |
//! | [`replay`] | the compact replay memory of team steps (rendered on sampling) |
//! | [`schedule`] | the ε schedule |
//! | [`adam`] | Adam with checkpointable state |
//! | [`dqn`] | the double-DQN algorithm, top to bottom |
//! | [`checkpoint`] | atomic, verified checkpoints for `--resume` |
//! | [`lock`] | the run directory's single-writer lock |
//! | [`policy`] | trained networks as [`firefront_sim::Policy`]s; model directories; [`load_policy`] |
//! | [`mod@train`] | a training run, as `firefront train` runs it: [`TrainOptions`] in, [`Progress`] out |
//! | [`tfevents`] | TensorBoard event files |
//!
//! Builds link libtorch (PyTorch 2.13.0 from the project's `.venv`, see scripts/setup.sh, with
//! `LIBTORCH_USE_PYTORCH=1`); build.rs embeds an rpath to it.

pub mod adam;
pub mod checkpoint;
pub mod config;
pub mod controller;
pub mod curriculum;
pub mod dqn;
pub mod error;
pub mod features;
pub mod lock;
pub mod method;
pub mod mixer;
pub mod native;
pub mod network;
pub mod policy;
pub mod presets;
pub mod replay;
pub mod schedule;
pub mod state;
pub mod tfevents;
pub mod train;

pub use config::TrainConfig;
pub use error::LearnError;
pub use method::Method;
pub use policy::{QPolicy, load_policy, model_serves};
pub use tch::Device;
pub use train::{NoProgress, Progress, TrainOptions, parse_device, set_threads, train};

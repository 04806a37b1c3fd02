//! # firefront-learn: deep Q-learning for wildfire front monitoring
//!
//! The learning side of the paper (SPEC §6): the Q-network, a compact replay memory, double
//! DQN with a target network, Adam and a Huber loss, the ε schedule, and training runs with
//! logs, validation and checkpoints; the methods of paper Table 3 — MSTA (train one UAV alone,
//! deploy N copies), INDI, JOINT and VDN — and QMIX, as small pieces on that one learner.
//!
//! | room | what |
//! |---|---|
//! | [`dqn`] | the double-DQN algorithm, top to bottom |
//! | [`method`] | the methods of Table 3, one file each; the agent controller; QMIX's global state |
//! | [`net`] | the Q-network: one description, libtorch's and the native implementation |
//! | [`backend`] | the one interface to a learner unit's networks and optimiser, on libtorch or native |
//! | [`replay`] | the compact replay memory of team steps (rendered on sampling) |
//! | [`policy`] | trained networks as [`firefront_sim::Policy`]s; model directories; [`load_policy`] |
//! | [`mod@train`] | a training run, as `firefront train` runs it ([`TrainOptions`] in, [`Progress`] out): checkpoints, the run lock, the ε schedule, the curriculum, logs |
//! | [`config`], [`presets`], [`error`] | the TOML training config (paper preset as default), its presets, errors |
//!
//! Builds link libtorch (PyTorch 2.13.0 from the project's `.venv`, see scripts/setup.sh, with
//! `LIBTORCH_USE_PYTORCH=1`); build.rs embeds an rpath to it.

pub mod backend;
pub mod config;
pub mod dqn;
pub mod error;
pub mod method;
pub mod net;
pub mod policy;
pub mod presets;
pub mod replay;
pub mod train;

pub use config::TrainConfig;
pub use error::LearnError;
pub use method::Method;
pub use policy::{QPolicy, load_policy, model_serves};
pub use tch::Device;
pub use train::{NoProgress, Progress, TrainOptions, parse_device, set_threads, train};

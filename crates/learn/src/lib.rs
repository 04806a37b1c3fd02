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
//! | [`checkpoint_state`] | a checkpoint's `state.json` and files, read and checked without libtorch (written and restored in [`mod@train`]'s `checkpoint`) |
//! | [`model`], [`safetensors`], [`atomic`] | model directories (config and weights), read and written without libtorch; files written whole |
//! | [`native_policy`] | a model directory on the native network as a [`firefront_sim::Policy`]: the one deployment path, without libtorch ([`NativeModel::load`], one [`NativePolicy`] per worker thread) |
//! | [`onnx`] | a model's Q-network as an ONNX file (batch norm folded), for deployment |
//! | [`mod@train`] | a training run, as `firefront train` runs it ([`TrainOptions`] in, [`Progress`] out): checkpoints, the run lock, the ε schedule, the curriculum, logs |
//! | [`config`], [`presets`], [`error`] | the TOML training config (paper preset as default), its presets, errors |
//!
//! Builds link libtorch (PyTorch 2.13.0 from the project's `.venv`, see scripts/setup.sh, with
//! `LIBTORCH_USE_PYTORCH=1`); build.rs embeds an rpath to it. Without the default feature
//! `torch` (the Python wheel's build) only the deployed network is built — [`config`], [`net`]'s
//! description and native network, [`method`], [`model`], [`native_policy`], [`onnx`] — with
//! the [`replay`] memory and a checkpoint's files as read ([`checkpoint_state`], for the
//! `cargo fuzz` targets of fuzz/), and nothing links libtorch.

pub mod atomic;
pub mod backend;
pub mod checkpoint_state;
pub mod config;
pub mod distill;
#[cfg(feature = "torch")]
pub mod dqn;
pub mod error;
pub mod method;
pub mod model;
pub mod native_policy;
pub mod net;
pub mod onnx;
pub mod presets;
pub mod replay;
pub mod safetensors;
#[cfg(feature = "torch")]
pub mod train;

pub use config::TrainConfig;
pub use error::LearnError;
pub use method::Method;
pub use model::model_serves;
pub use native_policy::{NativeModel, NativePolicy};
#[cfg(feature = "torch")]
pub use tch::Device;
#[cfg(feature = "torch")]
pub use train::{NoProgress, Progress, TrainOptions, parse_device, set_threads, train};

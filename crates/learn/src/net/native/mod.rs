//! The native Rust Q-network on the CPU: forward and backward passes of the network that
//! [`crate::net::arch`] describes, and of QMIX's mixer, over flat `f32` buffers, in the same
//! maths as libtorch's ([`crate::net::torch`]); [`crate::backend::native`] trains on them
//! (`dqn.backend = "native"`). libtorch's eager CPU kernels spend most of a small network's
//! time in per-op overhead; here a convolution is one matrix product over the whole batch
//! (im2col), or, for a block with few input channels (the first: im2col's rows are short and
//! copying them costs more than the product), direct kernels that accumulate in registers;
//! ReLU and max-pool are fused, and the buffers are reused from step to step.
//!
//! | file | what |
//! |---|---|
//! | [`weights`] | the flat buffers, read from named [`crate::backend::Buffer`]s |
//! | [`gemm`] | the one matrix product (`matrixmultiply`'s single-threaded `sgemm`) |
//! | [`batchnorm`] | the input batch norms (training and evaluation statistics) |
//! | [`conv`] | im2col convolution, fused ReLU + max-pool, and their gradients |
//! | [`direct`] | direct convolution kernels for 8/16/32/64 channels (no im2col), and their gradients |
//! | [`fold`] | the image batch norm folded into the first convolution |
//! | [`dense`] | dense layers and their gradients |
//! | [`team`] | the shared teammate embedding (DeepSets) and its gradients |
//! | [`tasks`] | where the work runs: rayon tasks split by shapes only, or in order on one thread |
//! | [`net`] | the whole network's forward and backward passes |
//! | [`mixer`] | QMIX's mixing network and its gradients |
//! | [`adam`] | Adam over flat buffers, as [`crate::backend::adam`] |
//!
//! The weights keep libtorch's variable names, shapes and memory layouts, so a native learner
//! exchanges its state with a libtorch one of the same config by plain copies.

pub mod adam;
pub mod batchnorm;
pub mod conv;
pub mod dense;
pub mod direct;
pub mod fold;
pub mod gemm;
pub mod mixer;
pub mod net;
pub mod tasks;
pub mod team;
pub mod weights;

pub use batchnorm::Mode;
pub use mixer::MixerArch;
pub use net::{BadInput, Cache};
pub use weights::Weights;

//! The Q-network (SPEC §6, paper Fig. 4): described once, computed by two implementations.
//!
//! | file | what |
//! |---|---|
//! | [`arch`] | the one description: layer list, shapes, structural checks, parameter offsets and the exact count |
//! | [`features`] | what the network's vector input holds (the UAV's own part, pose and centre features, teammates) |
//! | [`mixer`] | QMIX's mixing network, described once for both implementations |
//! | [`torch`] | libtorch's network (`QNetwork`) and QMIX's mixing network, built from the description |
//! | [`native`] | the native Rust network and mixer: forward and backward passes over flat buffers |
//!
//! Both implementations keep libtorch's variable names, shapes and layouts, so they exchange
//! weights by plain copies ([`crate::backend::Buffer`]).

pub mod arch;
pub mod config;
pub mod features;
pub mod mixer;
pub mod native;
#[cfg(feature = "torch")]
pub mod torch;

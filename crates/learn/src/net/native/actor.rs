//! A copy of a trained network that acts from several threads at once: the greedy passes of the
//! validation episodes, which training plays in parallel on its threads (`train/mod.rs`). An
//! [`Actor`] holds the architecture and the online weights; every thread acting with it brings
//! its own [`Cache`]. Its Q-values are those of the learner unit it was copied from, bit for bit:
//! [`q_values`] is the one pass both make, on the calling thread (acting's passes are of a few
//! rows, and a task of a pass computes what the whole pass computes, `net.rs`).

use super::batchnorm::Mode;
use super::net::Cache;
use super::weights::Weights;
use crate::net::arch::Arch;

/// A network's architecture and weights, read-only: any number of threads act with it.
#[derive(Debug, Clone)]
pub struct Actor {
    /// The architecture.
    pub arch: Arch,
    /// The weights (the online network's, batch norms on their running statistics).
    pub weights: Weights,
}

impl Actor {
    /// Each row's Q-values, `[rows, outputs]`, as [`q_values`] computes them, in `cache`.
    pub fn q_values(&self, cache: &mut Cache, images: &[f32], vectors: &[f32], rows: usize) -> Vec<f32> {
        q_values(&self.arch, &self.weights, cache, images, vectors, rows)
    }
}

/// Each row's Q-values under `weights`, batch norms in evaluation mode, from images
/// `[rows, C, S, S]` and vectors `[rows, V]`: one forward pass on the calling thread.
///
/// # Panics
/// When the inputs do not fit the network: acting feeds it observations of its own config.
pub fn q_values(
    arch: &Arch,
    weights: &Weights,
    cache: &mut Cache,
    images: &[f32],
    vectors: &[f32],
    rows: usize,
) -> Vec<f32> {
    super::net::serially(|| {
        let q = arch.forward(&weights.params, Mode::Running(&weights.stats), images, vectors, rows, cache);
        q.expect("observations fit the network of their own config").to_vec()
    })
}

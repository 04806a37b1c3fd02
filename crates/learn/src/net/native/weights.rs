//! A native network's variables as two flat `f32` buffers laid out by an [`Arch`]: the
//! trainable parameters and the batch-norm running statistics, and their exchange with named
//! [`Buffer`]s (what [`crate::backend::QLearner::export`] gives and checkpoints hold).

use crate::backend::buffer::Buffer;
use crate::net::arch::{Arch, Var};

/// Parameters and running statistics of one network.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// Trainable parameters, in [`Arch::vars`] order.
    pub params: Vec<f32>,
    /// Batch-norm running means and variances.
    pub stats: Vec<f32>,
}

impl Weights {
    /// Zero buffers for `arch`.
    pub fn zeros(arch: &Arch) -> Self {
        Self { params: vec![0.0; arch.n_params], stats: vec![0.0; arch.n_stats] }
    }

    /// The variables of `arch` as named buffers, in [`Arch::vars`] order.
    pub fn to_buffers(&self, arch: &Arch) -> Vec<Buffer> {
        buffers(&arch.vars, &self.params, &self.stats)
    }

    /// The variables of `arch` read from `buffers` by name (extra buffers are ignored); `Err`
    /// names the first variable that is missing or misshapen.
    pub fn from_buffers(arch: &Arch, buffers: &[Buffer]) -> Result<Self, String> {
        let mut w = Self::zeros(arch);
        for var in &arch.vars {
            let b = Buffer::find(buffers, &var.name, &var.shape)?;
            let dst = if var.trainable { &mut w.params } else { &mut w.stats };
            dst[var.offset..var.offset + var.len()].copy_from_slice(&b.data);
        }
        Ok(w)
    }
}

/// The variables `vars` (of a network or a mixer) as named buffers, from their parameter and
/// statistics buffers.
pub fn buffers(vars: &[Var], params: &[f32], stats: &[f32]) -> Vec<Buffer> {
    vars.iter()
        .map(|var| {
            let src = if var.trainable { params } else { stats };
            Buffer {
                name: var.name.clone(),
                shape: var.shape.clone(),
                data: src[var.offset..var.offset + var.len()].to_vec(),
            }
        })
        .collect()
}

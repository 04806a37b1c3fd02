//! A native network's variables as two flat `f32` buffers laid out by an [`Arch`] — the
//! trainable parameters and the batch-norm running statistics — and their exchange with a
//! libtorch [`QNetwork`] of the same config, which keeps serving acting, evaluation, rendering,
//! files and CUDA: [`Weights::load`] reads every variable from it, [`Weights::store`] writes
//! every variable back (without gradient tracking, in place, so the network's tensors and any
//! handles to them stay valid).

use tch::{Device, Kind, Tensor};

use super::arch::{Arch, Unsupported};
use crate::network::QNetwork;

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

    /// Copies of `net`'s variables; `Err` if `net` is not of `arch` (a variable missing, extra
    /// or misshapen, or not `f32`).
    pub fn load(arch: &Arch, net: &QNetwork) -> Result<Self, Unsupported> {
        let mut w = Self::zeros(arch);
        w.load_from(arch, net)?;
        Ok(w)
    }

    /// [`Self::load`] into these buffers.
    pub fn load_from(&mut self, arch: &Arch, net: &QNetwork) -> Result<(), Unsupported> {
        let tensors = matching(arch, net)?;
        for (var, t) in arch.vars.iter().zip(tensors) {
            let dst = if var.trainable { &mut self.params } else { &mut self.stats };
            let t = t.to_device(Device::Cpu).contiguous();
            t.copy_data(&mut dst[var.offset..var.offset + var.len()], var.len());
        }
        Ok(())
    }

    /// Writes every variable into `net` (of `arch`) in place.
    pub fn store(&self, arch: &Arch, net: &QNetwork) -> Result<(), Unsupported> {
        let tensors = matching(arch, net)?;
        let all = [Tensor::from_slice(&self.params), Tensor::from_slice(&self.stats)];
        tch::no_grad(|| {
            for (var, mut t) in arch.vars.iter().zip(tensors) {
                let shape: Vec<i64> = var.shape.iter().map(|&d| d as i64).collect();
                let src = all[usize::from(!var.trainable)]
                    .narrow(0, var.offset as i64, var.len() as i64)
                    .view(shape.as_slice());
                t.copy_(&src);
            }
        });
        Ok(())
    }
}

/// `net`'s tensors in `arch.vars` order, after checking names, shapes and kind.
fn matching(arch: &Arch, net: &QNetwork) -> Result<Vec<Tensor>, Unsupported> {
    let named = net.named_variables();
    let names: Vec<&str> = named.iter().map(|(n, _)| n.as_str()).collect();
    let want: Vec<&str> = arch.vars.iter().map(|v| v.name.as_str()).collect();
    if names != want {
        return Err(Unsupported(format!("the network's variables {names:?} are not the architecture's {want:?}")));
    }
    let mut out = Vec::with_capacity(named.len());
    for ((name, t), var) in named.into_iter().zip(&arch.vars) {
        let size: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
        if size != var.shape || t.kind() != Kind::Float || t.requires_grad() != var.trainable {
            return Err(Unsupported(format!(
                "variable `{name}` is {:?} {:?} (trainable: {}), the architecture expects f32 {:?} (trainable: {})",
                t.kind(),
                size,
                t.requires_grad(),
                var.shape,
                var.trainable
            )));
        }
        out.push(t);
    }
    Ok(out)
}

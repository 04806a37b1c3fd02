//! Adam over flat `f32` buffers, the same maths, in the same `f32` operations and order, as
//! [`crate::backend::adam::Adam::update`] (`torch.optim.Adam` without weight decay):
//! `m ← β₁ m + (1 − β₁) g`, `v ← β₂ v + (1 − β₂) g²`,
//! `p ← p − (lr / (1 − β₁ᵗ)) · m / (√(v / (1 − β₂ᵗ)) + ε)`, with `g` the gradient times the
//! clipping scale; and the sum of squares that the gradient's global L2 norm is taken of.

use super::tasks::run_tasks;
use crate::net::arch::Var;

/// Elements of a task of [`update`]: the update is elementwise, so any split gives the same bits.
const CHUNK: usize = 1 << 14;

/// Adam's hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hyper {
    /// Learning rate.
    pub lr: f64,
    /// β₁.
    pub beta1: f64,
    /// β₂.
    pub beta2: f64,
    /// ε.
    pub eps: f64,
}

/// One update of `params` (in place) from `grads` scaled by `grad_scale`, as Adam's
/// `step`-th update (`step ≥ 1`).
pub fn update(h: &Hyper, step: i64, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], grad_scale: f64) {
    let bc1 = 1.0 - h.beta1.powi(step as i32);
    let bc2 = 1.0 - h.beta2.powi(step as i32);
    // libtorch casts each scalar operand to the tensor's f32.
    let k = Coeffs {
        b1: h.beta1 as f32,
        b2: h.beta2 as f32,
        one_b1: (1.0 - h.beta1) as f32,
        one_b2: (1.0 - h.beta2) as f32,
        bc2: bc2 as f32,
        eps: h.eps as f32,
        lr_bc1: (h.lr / bc1) as f32,
        scale: (grad_scale != 1.0).then_some(grad_scale as f32),
    };
    let tasks = params.chunks_mut(CHUNK).zip(grads.chunks(CHUNK)).zip(m.chunks_mut(CHUNK).zip(v.chunks_mut(CHUNK)));
    run_tasks(tasks.collect(), |((params, grads), (m, v))| update_chunk(k, params, grads, m, v));
}

/// [`update`]'s coefficients, in `f32` (libtorch's scalar operands); `scale` is `None` for
/// an unclipped gradient.
#[derive(Clone, Copy)]
struct Coeffs {
    b1: f32,
    b2: f32,
    one_b1: f32,
    one_b2: f32,
    bc2: f32,
    eps: f32,
    lr_bc1: f32,
    scale: Option<f32>,
}

/// One task's elements of [`update`]. A function of values rather than the loop inside the
/// task's closure: there its coefficients are read through the closure's references and LLVM
/// keeps the loop scalar (docs/performance.md); here it vectorises. Elementwise, so the same
/// bits either way.
fn update_chunk(k: Coeffs, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    for (((p, &g), m), v) in params.iter_mut().zip(grads).zip(m.iter_mut()).zip(v.iter_mut()) {
        let g = match k.scale {
            Some(scale) => g * scale,
            None => g,
        };
        *m = *m * k.b1 + g * k.one_b1;
        *v = *v * k.b2 + g * g * k.one_b2;
        let denom = (*v / k.bc2).sqrt() + k.eps;
        *p -= *m / denom * k.lr_bc1;
    }
}

/// The sum of squares of the trainable variables' gradients, each variable's in `f64` and
/// then their sum, as [`crate::backend::adam::Adam::grad_norm`] adds them up before its square root.
pub fn sum_squares(vars: &[Var], grads: &[f32]) -> f64 {
    // Each variable's sum in a task of its own, then the sums in the variables' order.
    let trainable: Vec<&Var> = vars.iter().filter(|v| v.trainable).collect();
    let mut sums = vec![0.0f64; trainable.len()];
    run_tasks(sums.iter_mut().zip(&trainable).collect(), |(sum, v)| {
        *sum = grads[v.offset..v.offset + v.len()].iter().map(|&g| (g as f64) * (g as f64)).sum::<f64>();
    });
    sums.iter().sum()
}

//! Dense layers `y = x Wᵀ + b` (libtorch's `Linear`, `W [out, in]` row-major) with an optional
//! ReLU, on row-major batches `[n, in]`, and their gradients: `∂W = ∂yᵀ x`, `∂b = Σ_rows ∂y`,
//! `∂x = ∂y W`, with `∂y` masked by the ReLU. Also the two row/column helpers the convolutions
//! share: broadcasting a bias into every row and summing columns (in `f64`, in row order, so
//! the result does not depend on anything but the data).

use super::gemm::{View, gemm};
use crate::net::arch::Dense;

/// Every row of `y` (`[rows, bias.len()]`) set to `bias`.
pub fn fill_rows(y: &mut [f32], bias: &[f32]) {
    for row in y.chunks_exact_mut(bias.len()) {
        row.copy_from_slice(bias);
    }
}

/// Column sums of `m` (`[rows, out.len()]`) into `out`.
pub fn col_sums(m: &[f32], out: &mut [f32]) {
    let mut acc = vec![0.0f64; out.len()];
    for row in m.chunks_exact(out.len()) {
        for (a, &x) in acc.iter_mut().zip(row) {
            *a += x as f64;
        }
    }
    for (o, a) in out.iter_mut().zip(acc) {
        *o = a as f32;
    }
}

/// `y ← relu?(x Wᵀ + b)` for `n` rows.
pub fn forward(d: &Dense, params: &[f32], x: &[f32], n: usize, y: &mut [f32]) {
    let y = &mut y[..n * d.n_out];
    let (w, b) = (&params[d.weight..d.weight + d.n_out * d.n_in], &params[d.bias..d.bias + d.n_out]);
    fill_rows(y, b);
    gemm(View::rows(x, n, d.n_in), View::rows(w, d.n_out, d.n_in).t(), 1.0, y);
    if d.relu {
        y.iter_mut().for_each(|v| *v = v.max(0.0));
    }
}

/// Gradients of `d` from the output gradient `dy` (masked in place by the ReLU of the output
/// `y`): `∂W`, `∂b` into `grads`, and `∂x` into `dx` when asked.
#[allow(clippy::too_many_arguments)] // the layer, its forward values, gradients in and out
pub fn backward(
    d: &Dense,
    params: &[f32],
    x: &[f32],
    y: &[f32],
    dy: &mut [f32],
    n: usize,
    grads: &mut [f32],
    dx: Option<&mut [f32]>,
) {
    let dy = &mut dy[..n * d.n_out];
    if d.relu {
        for (g, &v) in dy.iter_mut().zip(y) {
            if v <= 0.0 {
                *g = 0.0;
            }
        }
    }
    let dyv = View::rows(dy, n, d.n_out);
    gemm(dyv.t(), View::rows(x, n, d.n_in), 0.0, &mut grads[d.weight..d.weight + d.n_out * d.n_in]);
    col_sums(dy, &mut grads[d.bias..d.bias + d.n_out]);
    if let Some(dx) = dx {
        gemm(dyv, View::rows(&params[d.weight..d.weight + d.n_out * d.n_in], d.n_out, d.n_in), 0.0, dx);
    }
}

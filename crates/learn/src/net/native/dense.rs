//! Dense layers `y = x Wᵀ + b` (libtorch's `Linear`, `W [out, in]` row-major) with an optional
//! ReLU, on row-major batches `[n, in]`, and their gradients: `∂W = ∂yᵀ x`, `∂b = Σ_rows ∂y`,
//! `∂x = ∂y W`, with `∂y` masked by the ReLU. Also the two row/column helpers the convolutions
//! share: broadcasting a bias into every row and summing columns (in `f64`, in row order, so
//! the result does not depend on anything but the data).

use super::gemm::{View, gemm_part};
use super::tasks::{TASK_FLOATS, is_serial, run_tasks, task_images};
use crate::net::arch::Dense;

/// Columns per task of [`col_sums`] on several threads: a column's sum is over every row in
/// order whatever the split, so the split changes no bit.
const SUM_COLUMNS: usize = 8;

/// Every row of `y` (`[rows, bias.len()]`) set to `bias`.
pub fn fill_rows(y: &mut [f32], bias: &[f32]) {
    for row in y.chunks_exact_mut(bias.len()) {
        row.copy_from_slice(bias);
    }
}

/// Column sums of `m` (`[rows, out.len()]`) into `out`: in one pass over the rows on one
/// thread, in tasks of eight columns on several.
pub fn col_sums(m: &[f32], out: &mut [f32]) {
    let width = out.len();
    // Columns `first..first + out.len()` of every row, in row order.
    let sum = |(first, out): (usize, &mut [f32])| {
        let mut acc = vec![0.0f64; out.len()];
        for row in m.chunks_exact(width) {
            for (a, &x) in acc.iter_mut().zip(&row[first..first + out.len()]) {
                *a += x as f64;
            }
        }
        for (o, a) in out.iter_mut().zip(acc) {
            *o = a as f32;
        }
    };
    if is_serial() || width <= SUM_COLUMNS || m.len() < TASK_FLOATS {
        sum((0, out));
    } else {
        run_tasks(out.chunks_mut(SUM_COLUMNS).enumerate().map(|(t, o)| (t * SUM_COLUMNS, o)).collect(), sum);
    }
}

/// `y ← relu?(x Wᵀ + b)` for `n` rows, in tasks of rows (each row's output is its own; every
/// part takes the whole product's path, [`gemm_part`]).
pub fn forward(d: &Dense, params: &[f32], x: &[f32], n: usize, y: &mut [f32]) {
    let y = &mut y[..n * d.n_out];
    let (w, b) = (&params[d.weight..d.weight + d.n_out * d.n_in], &params[d.bias..d.bias + d.n_out]);
    let step = task_images(n, d.n_in + d.n_out);
    let tasks = y.chunks_mut(step * d.n_out).zip(x[..n * d.n_in].chunks(step * d.n_in));
    run_tasks(tasks.collect(), |(y, x)| {
        let rows = x.len() / d.n_in;
        fill_rows(y, b);
        gemm_part(View::rows(x, rows, d.n_in), View::rows(w, d.n_out, d.n_in).t(), 1.0, y, n);
        if d.relu {
            y.iter_mut().for_each(|v| *v = v.max(0.0));
        }
    });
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
    let dy = &*dy;
    let w = &params[d.weight..d.weight + d.n_out * d.n_in];
    // ∂W in tasks of its rows (output units): each element is one column of ∂y against one
    // column of x, summed over the rows as in one product.
    let units = task_images(d.n_out, 2 * n);
    let dw = &mut grads[d.weight..d.weight + d.n_out * d.n_in];
    run_tasks(dw.chunks_mut(units * d.n_in).enumerate().collect(), |(t, dw)| {
        let (first, count) = (t * units, dw.len() / d.n_in);
        let dyt = View::strided(&dy[first..], count, n, 1, d.n_out);
        gemm_part(dyt, View::rows(x, n, d.n_in), 0.0, dw, d.n_out);
    });
    col_sums(dy, &mut grads[d.bias..d.bias + d.n_out]);
    if let Some(dx) = dx {
        // ∂x in tasks of rows.
        let step = task_images(n, d.n_in + d.n_out);
        let tasks = dx[..n * d.n_in].chunks_mut(step * d.n_in).zip(dy.chunks(step * d.n_out));
        run_tasks(tasks.collect(), |(dx, dy)| {
            let rows = dy.len() / d.n_out;
            gemm_part(View::rows(dy, rows, d.n_out), View::rows(w, d.n_out, d.n_in), 0.0, dx, n);
        });
    }
}

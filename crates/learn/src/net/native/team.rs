//! The shared teammate embedding (SPEC §9, DeepSets; [`TeamEncoder`]) on flat buffers, as
//! `QNetwork::team_features` computes it on libtorch: each row's `M` teammate blocks (after the
//! row's own `V` floats) through the dense ReLU layers `team0`, `team1`, …, multiplied by their
//! presence flags, then per row the mean over the teammates present (the sum over `max(1, #present)`)
//! and the maximum, `[rows, 2 E]`. The backward pass sends the mean's gradient to every teammate
//! present and the maximum's to the first teammate that attains it (libtorch's `max_dim`), times
//! the presence flag; the blocks are data.

use super::dense;
use crate::net::arch::TeamEncoder;

/// Buffers of the embedding's passes; the backward pass reads the last forward pass's.
#[derive(Debug, Default)]
pub struct TeamCache {
    rows: usize,
    m: usize,
    /// `[0]`: the blocks' features `[rows · M, F]`; then each layer's output.
    acts: Vec<Vec<f32>>,
    /// Presence flag per block, and teammates present per row (at least 1).
    mask: Vec<f32>,
    count: Vec<f32>,
    /// Per row and embedding feature: the block that attains the maximum.
    arg: Vec<usize>,
    grad: Vec<f32>,
    grad_x: Vec<f32>,
}

impl TeamEncoder {
    /// Writes the pooled features `[rows, 2 E]` of `rows` vector rows (each `vl` own floats,
    /// then the same number `M` of blocks) into `out`.
    pub fn forward(&self, params: &[f32], vectors: &[f32], vl: usize, rows: usize, c: &mut TeamCache, out: &mut [f32]) {
        let (f, b, e) = (self.features(), self.block, self.embed());
        let m = (vectors.len() / rows.max(1)).saturating_sub(vl) / b;
        let out = &mut out[..rows * 2 * e];
        (c.rows, c.m) = (rows, m);
        out.fill(0.0);
        if m == 0 {
            return;
        }
        let width = vl + m * b;
        c.acts.resize_with(self.layers.len() + 1, Vec::new);
        c.acts[0].clear();
        c.mask.clear();
        for row in vectors[..rows * width].chunks_exact(width) {
            for blk in row[vl..].chunks_exact(b) {
                c.acts[0].extend_from_slice(&blk[..f]);
                c.mask.push(blk[f]);
            }
        }
        for (l, d) in self.layers.iter().enumerate() {
            let (x, y) = c.acts.split_at_mut(l + 1);
            y[0].resize(rows * m * d.n_out, 0.0);
            dense::forward(d, params, &x[l], rows * m, &mut y[0]);
        }
        let emb = &c.acts[self.layers.len()];
        c.count.clear();
        c.arg.clear();
        c.arg.resize(rows * e, 0);
        for r in 0..rows {
            let mask = &c.mask[r * m..(r + 1) * m];
            let count = mask.iter().sum::<f32>().max(1.0);
            c.count.push(count);
            let (mean, max) = out[r * 2 * e..(r + 1) * 2 * e].split_at_mut(e);
            for (j, &p) in mask.iter().enumerate() {
                let x = &emb[(r * m + j) * e..(r * m + j + 1) * e];
                for k in 0..e {
                    let v = x[k] * p;
                    mean[k] += v;
                    if j == 0 || v > max[k] {
                        max[k] = v;
                        c.arg[r * e + k] = j;
                    }
                }
            }
            mean.iter_mut().for_each(|v| *v /= count);
        }
    }

    /// The embedding's parameter gradients (into `grads`) from the pooled features' gradient,
    /// read in place: the `2 E` columns from `at` of each `width`-float row of `g` (the head's
    /// input gradient), after a forward pass.
    pub fn backward(
        &self,
        params: &[f32],
        c: &mut TeamCache,
        g_rows: &[f32],
        width: usize,
        at: usize,
        grads: &mut [f32],
    ) {
        let (rows, m, e) = (c.rows, c.m, self.embed());
        if m == 0 {
            for d in &self.layers {
                grads[d.weight..d.weight + d.n_out * d.n_in].fill(0.0);
                grads[d.bias..d.bias + d.n_out].fill(0.0);
            }
            return;
        }
        let mut g = std::mem::take(&mut c.grad);
        g.clear();
        g.resize(rows * m * e, 0.0);
        for r in 0..rows {
            let (dmean, dmax) = g_rows[r * width + at..r * width + at + 2 * e].split_at(e);
            for j in 0..m {
                let p = c.mask[r * m + j];
                let gj = &mut g[(r * m + j) * e..(r * m + j + 1) * e];
                for k in 0..e {
                    let from_max = if c.arg[r * e + k] == j { dmax[k] } else { 0.0 };
                    gj[k] = p * (dmean[k] / c.count[r] + from_max);
                }
            }
        }
        let mut gx = std::mem::take(&mut c.grad_x);
        for (l, d) in self.layers.iter().enumerate().rev() {
            let dx = (l > 0).then(|| {
                gx.resize(rows * m * d.n_in, 0.0);
                &mut gx[..]
            });
            dense::backward(d, params, &c.acts[l], &c.acts[l + 1], &mut g, rows * m, grads, dx);
            if l > 0 {
                std::mem::swap(&mut g, &mut gx);
            }
        }
        (c.grad, c.grad_x) = (g, gx);
    }
}

//! The shared teammate embedding (SPEC §9, DeepSets; [`TeamEncoder`]) on flat buffers, as
//! `QNetwork::team_features` computes it on libtorch: each row's `M` teammate blocks (after the
//! row's own `V` floats) through the dense ReLU layers `team0`, `team1`, …, multiplied by their
//! presence flags, then per row the mean over the teammates present (the sum over `max(1, #present)`)
//! and the maximum, `[rows, 2 E]`. The backward pass sends the mean's gradient to every teammate
//! present and the maximum's to the first teammate that attains it (libtorch's `max_dim`), times
//! the presence flag; the blocks are data.
//!
//! With attention ([`TeamEncoder::query`]) the mean's place holds `Σ_j α_j e_j`, `α` the softmax
//! of `q · e_j / √E` over the teammates present and `q = A v + c` from the row's own floats `v`.
//! Its backward pass is the softmax's: with `g` the pool's gradient, `∂α_j = g · e_j`,
//! `∂s_j = α_j (∂α_j − Σ_l α_l ∂α_l)`, then `∂e_j += α_j g + ∂s_j q / √E` and
//! `∂q = Σ_j ∂s_j e_j / √E` into the query layer (whose input, the observation, is data).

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
    /// With attention: the rows' own floats `[rows, V]`, their queries `[rows, E]`, and the
    /// weights `α` per block (0 for an absent one).
    own: Vec<f32>,
    query: Vec<f32>,
    alpha: Vec<f32>,
    /// With attention, the backward pass's: the queries' gradient `[rows, E]` and one row's `∂α`.
    dquery: Vec<f32>,
    dalpha: Vec<f32>,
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
        if let Some(q) = &self.query {
            c.own.clear();
            for row in vectors[..rows * width].chunks_exact(width) {
                c.own.extend_from_slice(&row[..vl]);
            }
            c.query.resize(rows * e, 0.0);
            dense::forward(q, params, &c.own, rows, &mut c.query);
        }
        let emb = &c.acts[self.layers.len()];
        c.count.clear();
        c.arg.clear();
        c.arg.resize(rows * e, 0);
        c.alpha.clear();
        // With a query, `attend` writes the pool: the mean's sum would be thrown away.
        let attending = self.query.is_some();
        for r in 0..rows {
            let mask = &c.mask[r * m..(r + 1) * m];
            let count = mask.iter().sum::<f32>().max(1.0);
            c.count.push(count);
            let (mean, max) = out[r * 2 * e..(r + 1) * 2 * e].split_at_mut(e);
            for (j, &p) in mask.iter().enumerate() {
                let x = &emb[(r * m + j) * e..(r * m + j + 1) * e];
                for k in 0..e {
                    let v = x[k] * p;
                    if !attending {
                        mean[k] += v;
                    }
                    if j == 0 || v > max[k] {
                        max[k] = v;
                        c.arg[r * e + k] = j;
                    }
                }
            }
            if attending {
                let blocks = &emb[r * m * e..(r + 1) * m * e];
                attend(&c.query[r * e..(r + 1) * e], blocks, mask, &mut c.alpha, mean);
            } else {
                mean.iter_mut().for_each(|v| *v /= count);
            }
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
            for d in self.layers.iter().chain(&self.query) {
                grads[d.weight..d.weight + d.n_out * d.n_in].fill(0.0);
                grads[d.bias..d.bias + d.n_out].fill(0.0);
            }
            return;
        }
        let mut g = std::mem::take(&mut c.grad);
        g.clear();
        g.resize(rows * m * e, 0.0);
        let (mut dquery, mut dalpha) = (std::mem::take(&mut c.dquery), std::mem::take(&mut c.dalpha));
        dquery.resize(if self.query.is_some() { rows * e } else { 0 }, 0.0);
        let emb = &c.acts[self.layers.len()];
        for r in 0..rows {
            let (dmean, dmax) = g_rows[r * width + at..r * width + at + 2 * e].split_at(e);
            let gr = &mut g[r * m * e..(r + 1) * m * e];
            if self.query.is_some() {
                let (alpha, blocks) = (&c.alpha[r * m..(r + 1) * m], &emb[r * m * e..(r + 1) * m * e]);
                let (q, dq) = (&c.query[r * e..(r + 1) * e], &mut dquery[r * e..(r + 1) * e]);
                attend_backward(q, blocks, alpha, dmean, &mut dalpha, gr, dq);
            }
            for j in 0..m {
                let p = c.mask[r * m + j];
                let gj = &mut gr[j * e..(j + 1) * e];
                for k in 0..e {
                    let from_max = if c.arg[r * e + k] == j { dmax[k] } else { 0.0 };
                    let from_pool = if self.query.is_some() { gj[k] } else { dmean[k] / c.count[r] };
                    gj[k] = p * (from_pool + from_max);
                }
            }
        }
        if let Some(q) = &self.query {
            dense::backward(q, params, &c.own, &c.query, &mut dquery, rows, grads, None);
        }
        (c.dquery, c.dalpha) = (dquery, dalpha);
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

/// The attention pool of one row into `pool` (`[E]`): `Σ_j α_j e_j` over its blocks' embeddings
/// `blocks` (`[M, E]`), `α` the softmax of `q · e_j / √E` over the blocks whose flag in `mask` is
/// set; the weights (0 for an absent block) are appended to `alpha`. No block present: zeros.
fn attend(q: &[f32], blocks: &[f32], mask: &[f32], alpha: &mut Vec<f32>, pool: &mut [f32]) {
    let e = q.len();
    let scale = 1.0 / (e as f32).sqrt();
    let start = alpha.len();
    let mut top = f32::NEG_INFINITY;
    for (x, &p) in blocks.chunks_exact(e).zip(mask) {
        let s = if p != 0.0 { q.iter().zip(x).map(|(a, b)| a * b * p).sum::<f32>() * scale } else { f32::NEG_INFINITY };
        top = top.max(s);
        alpha.push(s);
    }
    let w = &mut alpha[start..];
    let mut total = 0.0;
    for s in w.iter_mut() {
        *s = if *s == f32::NEG_INFINITY { 0.0 } else { (*s - top).exp() };
        total += *s;
    }
    pool.fill(0.0);
    if total == 0.0 {
        return;
    }
    for ((a, x), &p) in w.iter_mut().zip(blocks.chunks_exact(e)).zip(mask) {
        *a /= total;
        for (o, &v) in pool.iter_mut().zip(x) {
            *o += *a * v * p;
        }
    }
}

/// [`attend`]'s backward pass for one row: from the pool's gradient `dpool`, the gradient of
/// each block's (presence-weighted) embedding into `g` (`[M, E]`, overwritten) and the query's
/// into `dq`; `dalpha` is scratch.
fn attend_backward(
    q: &[f32],
    blocks: &[f32],
    alpha: &[f32],
    dpool: &[f32],
    dalpha: &mut Vec<f32>,
    g: &mut [f32],
    dq: &mut [f32],
) {
    let e = q.len();
    let scale = 1.0 / (e as f32).sqrt();
    dalpha.clear();
    dalpha.extend(blocks.chunks_exact(e).map(|x| x.iter().zip(dpool).map(|(a, b)| a * b).sum::<f32>()));
    let mean: f32 = alpha.iter().zip(dalpha.iter()).map(|(a, d)| a * d).sum();
    dq.fill(0.0);
    for (j, (x, gj)) in blocks.chunks_exact(e).zip(g.chunks_exact_mut(e)).enumerate() {
        let ds = alpha[j] * (dalpha[j] - mean) * scale;
        for k in 0..e {
            gj[k] = alpha[j] * dpool[k] + ds * q[k];
            dq[k] += ds * x[k];
        }
    }
}

//! The native Q-network's forward and backward passes over a batch, on an [`Arch`] and its
//! [`super::Weights`]. Inputs are what [`crate::method::controller::greedy_team`] and the learner feed `QNetwork::forward`: NCHW
//! `f32` images `[rows, C, S, S]` and vector rows `[rows, V]`; the output is the Q-values
//! `[rows, |A|]`. Internally the image is channels-last. A [`Cache`] holds every buffer (reused
//! from call to call) and what the backward pass needs from the last forward pass; the
//! backward pass returns every parameter's gradient, flat in [`Arch::vars`] order, for a
//! gradient on the output rows.
//!
//! The image blocks' work runs as rayon tasks on the pool the caller runs in (`train.threads`,
//! [`crate::backend::native`]; at one thread, in order on the calling thread, [`super::tasks`]): the forward pass, and the input gradient of the backward
//! pass, in tasks of whole images; the weight gradient of an im2col block, a sum over the
//! images, in its fixed chunks of images accumulated in order, each chunk's im2col rows written
//! image by image and its product split by columns of those rows. Every task computes what the
//! one pass over the batch computes for its images or columns, in the same order (an element of
//! a matrix product is one row against one column, summed the same whatever rows and columns are
//! around it, [`super::gemm::gemm_part`]), and the tasks depend on the
//! shapes only, so the same inputs give bit-identical results at any thread count, and the
//! same as a single pass. The direct kernels' weight gradient (a sum over the images too) runs
//! in tasks of one tap each, and the ReLU and max-pool backward in tasks of images; the dense
//! layers ([`super::dense`]) and the batch norms' transposes ([`super::batchnorm`]) split their
//! own work the same way. The learner runs a step's three forward passes side by side
//! ([`super::tasks::both`]), the training pass on batch statistics computed beforehand
//! ([`Arch::batch_moments`]).

use super::batchnorm::{self, Mode};
use super::direct::{self, Pass};
use super::gemm::{View, gemm, gemm_part};
use super::tasks::{is_serial, run_tasks, task_images};
use super::team::TeamCache;
use super::{conv, dense, fold};
use crate::net::arch::{Arch, ConvBlock};

/// Inputs that do not fit the network.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("native network input: {0}")]
pub struct BadInput(pub String);

/// Buffers of one network's passes; what the backward pass reads is from the last forward.
#[derive(Debug, Default)]
pub struct Cache {
    rows: usize,
    /// The image's `x̂`, channels-last (the first block's input, see [`super::fold`]), and the
    /// first block's position-dependent bias `[S, S, C_out]`.
    img: Vec<f32>,
    border: Vec<f32>,
    /// Per block: the repacked weight, the convolution's output (without its bias, which is
    /// added after pooling) and the pooled output; im2col rows of one chunk of images.
    packed: Vec<Vec<f32>>,
    cols: Vec<f32>,
    conv_out: Vec<Vec<f32>>,
    pooled: Vec<Vec<f32>>,
    /// The vector rows' own part, contiguous (with a teammate embedding, whose blocks follow
    /// it in each row); the vector's `x̂`; the vector branch's activations (`[0]`: after the
    /// batch norm).
    own: Vec<f32>,
    vec_hat: Vec<f32>,
    vec_acts: Vec<Vec<f32>>,
    /// The teammate embedding's buffers and its pooled features `[rows, 2 E]`.
    team: TeamCache,
    team_out: Vec<f32>,
    /// The head's activations (`[0]`: the concatenated features; the last: the Q-values).
    head_acts: Vec<Vec<f32>>,
    /// Backward scratch.
    grad_a: Vec<f32>,
    grad_b: Vec<f32>,
    grad_packed: Vec<f32>,
    /// An im2col block's weight gradient in column blocks of [`TASK_COLUMNS`] (`[C_out, w]`
    /// each), one per task of the parallel backward pass.
    grad_blocks: Vec<Vec<f32>>,
    grad_out: Vec<f32>,
    /// The direct kernels' blocks ([`Arch::direct`]): the zero-bordered input and the
    /// taps-major weight per block; the weight gradient, the bordered output gradient and the
    /// flipped weight of the backward pass.
    padded: Vec<Vec<f32>>,
    taps: Vec<Vec<f32>>,
    grad_taps: Vec<f32>,
    grad_padded: Vec<f32>,
    flipped: Vec<f32>,
    /// A cache that keeps its repacked weights (`packed`, `taps`, `border`) from call to call
    /// while the parameters stay the same ([`Cache::reusing_weights`]), and the parameters they
    /// were made from.
    reuse: bool,
    packed_from: Vec<f32>,
}

impl Cache {
    /// A cache for many forward passes with the same weights (acting, validation): the
    /// convolutions' repacked weights and the folded batch norm are made again only when the
    /// parameters differ from the last call's (compared in full, so a changed weight is never
    /// missed).
    pub fn reusing_weights() -> Self {
        Self { reuse: true, ..Self::default() }
    }
}

/// Whether `a` and `b` hold the same floats, bit for bit (one `memcmp`).
fn same_bits(a: &[f32], b: &[f32]) -> bool {
    // SAFETY: an `f32` is 4 initialised bytes without padding; the views cover the slices.
    let bytes = |v: &[f32]| unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<u8>(), std::mem::size_of_val(v)) };
    bytes(a) == bytes(b)
}

/// `v` resized to `len` (contents unspecified: every user overwrites it).
fn sized<T: Copy + Default>(v: &mut Vec<T>, len: usize) -> &mut [T] {
    v.resize(len, T::default());
    &mut v[..len]
}

fn sized_list<T: Copy + Default>(v: &mut Vec<Vec<T>>, count: usize) {
    v.resize_with(count, Vec::new);
}

/// The most input channels of a block on the direct kernels ([`Arch::direct`]).
pub const DIRECT_MAX_C_IN: usize = 8;

/// Floats of im2col rows per chunk of images: about 256 KiB, to stay in a core's L2 cache.
const CHUNK_FLOATS: usize = 1 << 16;

/// Images of a chunk of [`for_chunks`]: about [`CHUNK_FLOATS`] of `b`'s im2col rows, at
/// least one image.
fn chunk_images(b: &ConvBlock, k: usize, rows: usize) -> usize {
    (CHUNK_FLOATS / (b.side * b.side * k * k * b.c_in)).clamp(1, rows.max(1))
}

/// The largest divisor of `n` (≥ 1) that is at most `cap` (1 when `cap` is 0).
fn largest_divisor_at_most(n: usize, cap: usize) -> usize {
    (1..=cap.min(n)).rev().find(|d| n.is_multiple_of(*d)).unwrap_or(1)
}

/// Columns of a task of an im2col block's weight gradient, split by the columns of the im2col
/// rows: two of the matrix product's register tiles (16 columns on AVX-512, 8 on AVX2), so the
/// tasks' tiles are the whole product's.
const TASK_COLUMNS: usize = 32;

thread_local! {
    /// Each thread's im2col rows (of its task's images): contents unspecified, every user
    /// overwrites what it reads.
    static COLS: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
    /// Each thread's im2col rows' gradient.
    static DCOLS: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Calls `f` with this thread's buffer `key` sized to `len` floats.
fn with_scratch<R>(
    key: &'static std::thread::LocalKey<std::cell::RefCell<Vec<f32>>>,
    len: usize,
    f: impl FnOnce(&mut [f32]) -> R,
) -> R {
    key.with(|v| f(sized(&mut v.borrow_mut(), len)))
}

/// Calls `f(images, rows buffer)` for the batch's images in chunks of [`chunk_images`], in
/// order; the chunks depend only on the shapes.
fn for_chunks(
    b: &ConvBlock,
    k: usize,
    rows: usize,
    cols: &mut Vec<f32>,
    mut f: impl FnMut(std::ops::Range<usize>, &mut [f32]),
) {
    let per_image = b.side * b.side * k * k * b.c_in;
    let step = chunk_images(b, k, rows);
    let buf = sized(cols, step * per_image);
    for start in (0..rows).step_by(step) {
        let imgs = start..(start + step).min(rows);
        f(imgs.clone(), &mut buf[..imgs.len() * per_image]);
    }
}

impl Arch {
    /// Whether block `l` runs on the [`direct`] kernels rather than im2col and a matrix
    /// product: where the kernels take its channel counts (the output's, and the input's for
    /// the input gradient of every block but the first) and its input has at most
    /// [`DIRECT_MAX_C_IN`] channels, where im2col's rows are short and their copying costs
    /// more than the product (`examples/conv_profile`).
    pub fn direct(&self, l: usize) -> bool {
        let b = &self.convs[l];
        self.kernel % 2 == 1
            && b.c_in <= DIRECT_MAX_C_IN
            && direct::supports(b.c_out)
            && (l == 0 || direct::supports(b.c_in))
    }

    /// Whether the inputs fit the network (`rows` image inputs, and vector rows of `V` floats
    /// and whole teammate blocks) and its statistics buffer (of `n_stats` floats), in training
    /// mode if `training`.
    fn check_inputs(
        &self,
        n_stats: usize,
        training: bool,
        images: &[f32],
        vectors: &[f32],
        rows: usize,
    ) -> Result<(), BadInput> {
        if n_stats != self.n_stats {
            return Err(BadInput(format!("{n_stats} running statistics, the network has {}", self.n_stats)));
        }
        if rows == 0 || images.len() != rows * self.image_len() {
            return Err(BadInput(format!(
                "{rows} rows need {} image floats, got {}",
                rows * self.image_len(),
                images.len()
            )));
        }
        self.teammates_in(vectors.len(), rows).map_err(BadInput)?;
        if training && rows < 2 && self.vec_bn.is_some() {
            return Err(BadInput("training-mode batch norm needs at least 2 rows".into()));
        }
        Ok(())
    }

    /// Each row's own part (its first `V` floats, without its teammate blocks), contiguous,
    /// into `out`: what the vector branch and its batch norm read ([`Arch::batch_moments`]
    /// reads it in place).
    fn own_part(&self, vectors: &[f32], rows: usize, out: &mut Vec<f32>) {
        let (vl, width) = (self.shape.vector_len, vectors.len() / rows);
        for (o, row) in sized(out, rows * vl).chunks_exact_mut(vl).zip(vectors.chunks_exact(width)) {
            o.copy_from_slice(&row[..vl]);
        }
    }

    /// The batch statistics of a training-mode pass over these inputs, into `moments`, and the
    /// running statistics in `stats` moved as that pass moves them: [`Arch::forward`] with
    /// `Mode::Given(moments)` then gives the bits of the pass with `Mode::Batch(stats)`, and a
    /// pass on the updated running statistics can run beside it.
    pub fn batch_moments(
        &self,
        stats: &mut [f32],
        images: &[f32],
        vectors: &[f32],
        rows: usize,
        moments: &mut Vec<(f32, f32)>,
    ) -> Result<(), BadInput> {
        let (ch, s, vl) = (self.shape.channels, self.shape.size, self.shape.vector_len);
        self.check_inputs(stats.len(), true, images, vectors, rows)?;
        moments.clear();
        moments.resize(self.n_stats, (0.0, 1.0));
        if let Some(bn) = &self.img_bn {
            batchnorm::batch_moments(bn, stats, images, (rows, ch, s * s, ch * s * s), moments);
        }
        if let Some(bn) = &self.vec_bn {
            // The vector batch norm sees each row's own part, as the pass does: its first `V`
            // floats, read in place (a row is `V` floats and its teammate blocks).
            batchnorm::batch_moments(bn, stats, vectors, (rows, vl, 1, vectors.len() / rows), moments);
        }
        Ok(())
    }

    /// Q-values `[rows, |A|]` of `rows` inputs (vector rows of `V` floats, or with a teammate
    /// embedding `V + M · block`, the same `M` in every row). `Mode::Batch(stats)` is training mode (batch
    /// statistics normalise, the running statistics in `stats` are updated), `Mode::Given` the
    /// same with the batch's statistics computed beforehand ([`Arch::batch_moments`]),
    /// `Mode::Running` is evaluation.
    pub fn forward<'c>(
        &self,
        params: &[f32],
        stats: Mode<'_>,
        images: &[f32],
        vectors: &[f32],
        rows: usize,
        c: &'c mut Cache,
    ) -> Result<&'c [f32], BadInput> {
        let (ch, s, vl) = (self.shape.channels, self.shape.size, self.shape.vector_len);
        if params.len() != self.n_params {
            return Err(BadInput(format!("{} parameters, the network has {}", params.len(), self.n_params)));
        }
        self.check_inputs(stats.len(), stats.is_training(), images, vectors, rows)?;
        c.rows = rows;
        let mut stats = stats;
        let n_img = rows * s * s;
        batchnorm::normalise(
            self.img_bn.as_ref(),
            stats.reborrow(),
            images,
            rows,
            ch,
            s * s,
            sized(&mut c.img, n_img * ch),
        );
        // Image blocks.
        let nb = self.convs.len();
        sized_list(&mut c.packed, nb);
        sized_list(&mut c.pooled, nb);
        sized_list(&mut c.conv_out, nb);
        sized_list(&mut c.padded, nb);
        sized_list(&mut c.taps, nb);
        let k = self.kernel;
        let repack = !(c.reuse && same_bits(&c.packed_from, params));
        if c.reuse && repack {
            c.packed_from.clear();
            c.packed_from.extend_from_slice(params);
        }
        for (l, b) in self.convs.iter().enumerate() {
            let (p, kkc) = (rows * b.side * b.side, k * k * b.c_in);
            let packed = sized(&mut c.packed[l], b.c_out * kkc);
            let out = sized(&mut c.conv_out[l], p * b.c_out);
            let folded = l == 0 && self.img_bn.is_some();
            if repack {
                conv::pack_weight(b, k, &params[b.weight..b.weight + b.c_out * kkc], packed);
                if let (true, Some(bn)) = (folded, &self.img_bn) {
                    fold::forward(b, k, bn, params, packed, sized(&mut c.border, b.side * b.side * b.c_out));
                }
                if self.direct(l) {
                    direct::taps_major(b.c_out, kkc, packed, sized(&mut c.taps[l], b.c_out * kkc));
                }
            }
            let beta = if folded {
                let border = &c.border[..b.side * b.side * b.c_out];
                out.chunks_exact_mut(border.len()).for_each(|o| o.copy_from_slice(border));
                1.0
            } else {
                0.0
            };
            let (pooled_all, inputs) = c.pooled.split_at_mut(l);
            let input: &[f32] = if l == 0 { &c.img } else { &pooled_all[l - 1] };
            let po = b.out_side * b.out_side * b.c_out;
            let pooled = sized(&mut inputs[0], rows * po);
            let bias = &params[b.bias..b.bias + b.c_out];
            // The images in tasks of `step` (by shape only), in parallel: each image's output
            // is its own, so the tasks give the bits of one pass over the whole batch.
            let px = b.side * b.side;
            let input = &input[..rows * px * b.c_in];
            if self.direct(l) {
                let sp = b.side + 2 * (k / 2);
                let xpad = sized(&mut c.padded[l], rows * sp * sp * b.c_in);
                let step = task_images(rows, sp * sp * b.c_in + px * b.c_out);
                let taps = &c.taps[l][..];
                let tasks = (xpad.chunks_mut(step * sp * sp * b.c_in).zip(out.chunks_mut(step * px * b.c_out)))
                    .zip(pooled.chunks_mut(step * po).zip(input.chunks(step * px * b.c_in)));
                run_tasks(tasks.collect(), |((xpad, out), (pooled, x))| {
                    let n = x.len() / (px * b.c_in);
                    direct::pad(n, b.side, b.c_in, k / 2, x, xpad);
                    direct::forward(Pass { n, side: b.side, k, c_in: b.c_in }, xpad, taps, beta != 0.0, out);
                    conv::relu_pool(b, self.pool, n, out, bias, pooled);
                });
                continue;
            }
            // A few images at a time, so that their im2col rows are still in cache when the
            // product reads them.
            // Tasks of `step` images tile [`for_chunks`]' chunks, each product computed as its
            // chunk's (`gemm_part`).
            let chunk = chunk_images(b, k, rows);
            let step = largest_divisor_at_most(chunk, task_images(rows, px * kkc));
            let packed = &*packed;
            let tasks = (out.chunks_mut(step * px * b.c_out).zip(pooled.chunks_mut(step * po)))
                .zip(input.chunks(step * px * b.c_in));
            run_tasks(tasks.enumerate().collect(), |(t, ((out, pooled), x))| {
                let n = x.len() / (px * b.c_in);
                let first = t * step / chunk * chunk;
                let whole = chunk.min(rows - first) * px;
                with_scratch(&COLS, n * px * kkc, |cols| {
                    conv::im2col(b, k, n, x, cols);
                    let w = View::rows(packed, b.c_out, kkc).t();
                    gemm_part(View::rows(cols, n * px, kkc), w, beta, out, whole);
                });
                conv::relu_pool(b, self.pool, n, out, bias, pooled);
            });
        }
        // Vector branch, on the rows' own part.
        let vectors = if let Some(t) = &self.team {
            self.own_part(vectors, rows, &mut c.own);
            t.forward(params, vectors, vl, rows, &mut c.team, sized(&mut c.team_out, rows * self.team_features()));
            &c.own[..]
        } else {
            vectors
        };
        sized_list(&mut c.vec_acts, self.vec.len() + 1);
        let vec_hat = (stats.is_training() && self.vec_bn.is_some()).then(|| sized(&mut c.vec_hat, rows * vl));
        batchnorm::forward(
            self.vec_bn.as_ref(),
            params,
            stats,
            vectors,
            rows,
            vl,
            1,
            sized(&mut c.vec_acts[0], rows * vl),
            vec_hat,
        );
        for (l, d) in self.vec.iter().enumerate() {
            let (x, y) = c.vec_acts.split_at_mut(l + 1);
            dense::forward(d, params, &x[l], rows, sized(&mut y[0], rows * d.n_out));
        }
        // Head: the image features in libtorch's NCHW flattening order, then the vector's, then
        // the pooled teammates'.
        let (fi, fv, ft) = (self.img_features(), self.vec_features(), self.team_features());
        sized_list(&mut c.head_acts, self.head.len() + 1);
        let last = self.convs.last().expect("at least one block");
        let (so, cl) = (last.out_side, last.c_out);
        let h0 = sized(&mut c.head_acts[0], rows * (fi + fv + ft));
        let pooled = &c.pooled[nb - 1];
        let vlast = &c.vec_acts[self.vec.len()];
        for (r, row) in h0.chunks_exact_mut(fi + fv + ft).enumerate() {
            for q in 0..so * so {
                for cc in 0..cl {
                    row[cc * so * so + q] = pooled[(r * so * so + q) * cl + cc];
                }
            }
            row[fi..fi + fv].copy_from_slice(&vlast[r * fv..(r + 1) * fv]);
            row[fi + fv..].copy_from_slice(&c.team_out[r * ft..(r + 1) * ft]);
        }
        for (l, d) in self.head.iter().enumerate() {
            let (x, y) = c.head_acts.split_at_mut(l + 1);
            dense::forward(d, params, &x[l], rows, sized(&mut y[0], rows * d.n_out));
        }
        Ok(&c.head_acts[self.head.len()][..rows * self.shape.n_actions])
    }

    /// Every parameter's gradient (into `grads`, overwritten) of a loss whose gradient on the
    /// last forward pass's output is `dq` (`[rows, |A|]`).
    pub fn backward(&self, params: &[f32], c: &mut Cache, dq: &[f32], grads: &mut [f32]) -> Result<(), BadInput> {
        let rows = c.rows;
        if dq.len() != rows * self.shape.n_actions
            || grads.len() != self.n_params
            || c.head_acts.len() != self.head.len() + 1
        {
            return Err(BadInput(format!(
                "backward needs a gradient of {} Q-values after a forward pass and {} gradient slots, got {} and {}",
                rows * self.shape.n_actions,
                self.n_params,
                dq.len(),
                grads.len()
            )));
        }
        // Head, from the output down to the concatenated features.
        let (mut g, mut gx) = (std::mem::take(&mut c.grad_a), std::mem::take(&mut c.grad_b));
        sized(&mut g, dq.len()).copy_from_slice(dq);
        for (l, d) in self.head.iter().enumerate().rev() {
            let dx = sized(&mut gx, rows * d.n_in);
            dense::backward(d, params, &c.head_acts[l], &c.head_acts[l + 1], &mut g, rows, grads, Some(dx));
            std::mem::swap(&mut g, &mut gx);
        }
        // g: the features' gradient [rows, fi + fv + ft]. Teammate embedding, vector branch.
        let (fi, fv, ft) = (self.img_features(), self.vec_features(), self.team_features());
        let width = fi + fv + ft;
        if let Some(t) = &self.team {
            t.backward(params, &mut c.team, &g[..rows * width], width, fi + fv, grads);
        }
        let mut gv = Vec::with_capacity(rows * fv);
        for row in g.chunks_exact(width).take(rows) {
            gv.extend_from_slice(&row[fi..fi + fv]);
        }
        for (l, d) in self.vec.iter().enumerate().rev() {
            let need_dx = l > 0 || self.vec_bn.is_some();
            let dx = sized(&mut gx, rows * d.n_in);
            dense::backward(d, params, &c.vec_acts[l], &c.vec_acts[l + 1], &mut gv, rows, grads, need_dx.then_some(dx));
            if need_dx {
                gv.clear();
                gv.extend_from_slice(&gx[..rows * d.n_in]);
            }
        }
        if let Some(bn) = &self.vec_bn {
            batchnorm::backward(bn, &gv, &c.vec_hat, rows, grads);
        }
        // Image blocks: the last block's pooled gradient from the features (NCHW order).
        let nb = self.convs.len();
        let last = self.convs[nb - 1];
        let (so, cl) = (last.out_side, last.c_out);
        let mut gp = std::mem::take(&mut gx);
        let dpooled = sized(&mut gp, rows * so * so * cl);
        for (r, row) in g.chunks_exact(width).take(rows).enumerate() {
            for q in 0..so * so {
                for cc in 0..cl {
                    dpooled[(r * so * so + q) * cl + cc] = row[cc * so * so + q];
                }
            }
        }
        let k = self.kernel;
        let mut dout = std::mem::take(&mut c.grad_out);
        for (l, b) in self.convs.iter().enumerate().rev() {
            let (p, kkc) = (rows * b.side * b.side, k * k * b.c_in);
            let dout = sized(&mut dout, p * b.c_out);
            // Each image's gradient through its ReLU and max-pool is its own: images in tasks.
            let (per_out, per_pooled) = (b.side * b.side * b.c_out, b.out_side * b.out_side * b.c_out);
            let step = task_images(rows, 2 * (per_out + per_pooled));
            let bias = &params[b.bias..b.bias + b.c_out];
            let outs = c.conv_out[l][..rows * per_out].chunks(step * per_out);
            let pooled = c.pooled[l][..rows * per_pooled].chunks(step * per_pooled);
            let tasks = dout
                .chunks_mut(step * per_out)
                .zip(outs)
                .zip(pooled.zip(gp[..rows * per_pooled].chunks(step * per_pooled)));
            run_tasks(tasks.collect(), |((d, o), (pl, g))| {
                conv::relu_pool_backward(b, self.pool, d.len() / per_out, o, bias, pl, g, d);
            });
            dense::col_sums(dout, &mut grads[b.bias..b.bias + b.c_out]);
            let gpk = sized(&mut c.grad_packed, b.c_out * kkc);
            let input: &[f32] = if l == 0 { &c.img } else { &c.pooled[l - 1] };
            let (px, need_dx) = (b.side * b.side, l > 0);
            let dx = sized(&mut gp, p * b.c_in);
            if self.direct(l) {
                let pass = Pass { n: rows, side: b.side, k, c_in: b.c_in };
                let gt = sized(&mut c.grad_taps, b.c_out * kkc);
                // A sum over the images: split by taps, each task one tap's rows.
                let (xpad, dv) = (&c.padded[l][..], &*dout);
                run_tasks(gt.chunks_mut(b.c_in * b.c_out).enumerate().collect(), |(t, g)| {
                    direct::weight_grad_taps(pass, xpad, dv, false, t..t + 1, g);
                });
                direct::packed_from_taps(b.c_out, kkc, gt, gpk);
                if need_dx {
                    // A "full" convolution of each image's output gradient: images in tasks.
                    let sp = b.side + 2 * (k / 2);
                    let dpad = sized(&mut c.grad_padded, rows * sp * sp * b.c_out);
                    let wf = sized(&mut c.flipped, b.c_out * kkc);
                    direct::flip(k, b.c_in, b.c_out, &c.taps[l], wf);
                    let wf = &*wf;
                    let step = task_images(rows, sp * sp * b.c_out + px * b.c_in);
                    let tasks = (dpad.chunks_mut(step * sp * sp * b.c_out).zip(dout.chunks(step * px * b.c_out)))
                        .zip(dx.chunks_mut(step * px * b.c_in));
                    run_tasks(tasks.collect(), |((dpad, dout), dx)| {
                        let n = dout.len() / (px * b.c_out);
                        direct::pad(n, b.side, b.c_out, k / 2, dout, dpad);
                        direct::forward(Pass { n, c_in: b.c_out, ..pass }, dpad, wf, false, dx);
                    });
                }
            } else {
                // ∂x of each image, images in tasks, in parallel.
                let packed = &c.packed[l][..];
                if need_dx {
                    // Tasks of at most a chunk of images, whose rows' gradient stays in cache.
                    let step = task_images(rows, px * (kkc + b.c_out + b.c_in)).min(chunk_images(b, k, rows));
                    let tasks = dout.chunks(step * px * b.c_out).zip(dx.chunks_mut(step * px * b.c_in));
                    run_tasks(tasks.collect(), |(dout, dx)| {
                        let n = dout.len() / (px * b.c_out);
                        with_scratch(&DCOLS, n * px * kkc, |dcols| {
                            gemm(View::rows(dout, n * px, b.c_out), View::rows(packed, b.c_out, kkc), 0.0, dcols);
                            conv::col2im(b, k, n, dcols, dx);
                        });
                    });
                }
                // ∂W: the forward pass's chunks, accumulated chunk by chunk in their order (the
                // sum over images). In parallel, a chunk's im2col rows are written image by
                // image and its product is split by columns of those rows (`C_in · k²`), each
                // task accumulating its block of ∂W in a buffer of its own, copied into place
                // after the last chunk: every row is packed by one task only, and each element
                // is the same row against the same column, summed in the same order.
                let serial = is_serial();
                let blocks = if serial { 0 } else { kkc.div_ceil(TASK_COLUMNS) };
                sized_list(&mut c.grad_blocks, blocks);
                for (t, blk) in c.grad_blocks.iter_mut().enumerate() {
                    let w = TASK_COLUMNS.min(kkc - t * TASK_COLUMNS);
                    sized(blk, b.c_out * w);
                }
                let grad_blocks = &mut c.grad_blocks;
                for_chunks(b, k, rows, &mut c.cols, |imgs, cols| {
                    let m = imgs.len() * px;
                    let x = &input[imgs.start * px * b.c_in..imgs.end * px * b.c_in];
                    let dv = &dout[imgs.start * px * b.c_out..imgs.end * px * b.c_out];
                    let beta = if imgs.start == 0 { 0.0 } else { 1.0 };
                    if serial {
                        conv::im2col(b, k, imgs.len(), x, cols);
                        let dvt = View::strided(dv, m, b.c_out, b.c_out, 1).t();
                        gemm(dvt, View::rows(cols, m, kkc), beta, gpk);
                        return;
                    }
                    let per = px * kkc;
                    run_tasks(cols.chunks_mut(per).zip(x.chunks(px * b.c_in)).collect(), |(rows, x)| {
                        conv::im2col(b, k, 1, x, rows);
                    });
                    let cols = &*cols;
                    run_tasks(grad_blocks.iter_mut().enumerate().collect(), |(t, g)| {
                        let (j0, w) = (t * TASK_COLUMNS, g.len() / b.c_out);
                        let dvt = View::strided(dv, m, b.c_out, b.c_out, 1).t();
                        gemm(dvt, View::strided(&cols[j0..], m, w, kkc, 1), beta, g);
                    });
                });
                for (t, g) in c.grad_blocks.iter().enumerate() {
                    let (j0, w) = (t * TASK_COLUMNS, g.len() / b.c_out);
                    for (dst, src) in gpk.chunks_exact_mut(kkc).zip(g.chunks_exact(w)) {
                        dst[j0..j0 + w].copy_from_slice(src);
                    }
                }
            }
            if l == 0 {
                // The image is data: no input gradient; the batch norm's come from the fold.
                match &self.img_bn {
                    Some(bn) => fold::backward(b, k, bn, params, rows, dout, gpk, grads),
                    None => conv::unpack_weight(b, k, gpk, &mut grads[b.weight..b.weight + b.c_out * kkc]),
                }
                break;
            }
            conv::unpack_weight(b, k, gpk, &mut grads[b.weight..b.weight + b.c_out * kkc]);
        }
        c.grad_out = dout;
        c.grad_a = g;
        c.grad_b = gp;
        Ok(())
    }
}

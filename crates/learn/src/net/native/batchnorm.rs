//! Batch normalisation of the network's inputs, as libtorch's `batch_norm` with tch's defaults
//! (momentum 0.1, ε = 10⁻⁵): in training the batch's mean and biased variance normalise, and
//! the running averages move towards the mean and the *unbiased* variance; in evaluation the
//! running averages normalise. The image's γ and β are folded into the first convolution
//! ([`super::fold`]), so only its `x̂` is computed here. The input is read channels-first (`[n, C, hw]`, the NCHW image or
//! `[n, V]` with `hw = 1`) and written channels-last (`[n, hw, C]`), the native layout. Only the
//! affine parameters need gradients here (the inputs are data): `∂γ = Σ ∂y · x̂`, `∂β = Σ ∂y`.

use super::tasks::{run_tasks, task_images};
use crate::net::arch::BatchNorm;

/// tch's `BatchNormConfig::default().momentum`.
pub const MOMENTUM: f64 = 0.1;
/// tch's `BatchNormConfig::default().eps`.
pub const EPS: f64 = 1e-5;

/// Which statistics normalise.
#[derive(Debug)]
pub enum Mode<'a> {
    /// The running averages (evaluation).
    Running(&'a [f32]),
    /// The batch's (training); the running averages in the buffer are updated.
    Batch(&'a mut [f32]),
    /// The batch's, computed beforehand by [`batch_moments`] (which moved the running
    /// averages): training mode with the statistics buffer left alone, so that a pass on the
    /// running averages can run beside it. Indexed as the statistics buffer: `(μ, 1/σ)` of
    /// channel `ch` at `bn.mean + ch`.
    Given(&'a [(f32, f32)]),
}

impl Mode<'_> {
    /// The same mode for a shorter borrow (to run two batch norms in turn).
    pub fn reborrow(&mut self) -> Mode<'_> {
        match self {
            Mode::Running(s) => Mode::Running(s),
            Mode::Batch(s) => Mode::Batch(s),
            Mode::Given(m) => Mode::Given(m),
        }
    }

    /// Whether the batch's statistics normalise (training mode).
    pub fn is_training(&self) -> bool {
        !matches!(self, Mode::Running(_))
    }

    /// Length of the statistics buffer.
    pub fn len(&self) -> usize {
        match self {
            Mode::Running(s) => s.len(),
            Mode::Batch(s) => s.len(),
            Mode::Given(m) => m.len(),
        }
    }

    /// Whether the statistics buffer is empty (a network without batch norm).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Mean and `1/σ` of channel `ch` of `x` (`[n, c, hw]`) under `mode`; in training mode the
/// running averages move (towards the unbiased variance). Without a batch norm: `(0, 1)`.
#[allow(clippy::too_many_arguments)] // the layer, its statistics and the input's dimensions
fn moments(
    bn: Option<&BatchNorm>,
    mode: &mut Mode<'_>,
    x: &[f32],
    n: usize,
    c: usize,
    hw: usize,
    ch: usize,
) -> (f32, f32) {
    let count = n * hw;
    let (mean, invstd) = match (bn, mode) {
        (None, _) => (0.0, 1.0),
        (Some(bn), Mode::Running(stats)) => {
            (stats[bn.mean + ch] as f64, 1.0 / (stats[bn.var + ch] as f64 + EPS).sqrt())
        }
        (Some(bn), Mode::Batch(stats)) => {
            let (mean, sq) = batch_sums(x, n, c * hw, hw, ch);
            return update_running(bn, stats, ch, mean, sq, count);
        }
        (Some(bn), Mode::Given(m)) => return m[bn.mean + ch],
    };
    (mean as f32, invstd as f32)
}

/// The batch's mean of channel `ch` of `x` (`n` images of `c` channels of `hw` floats, image
/// `b` starting at `b · row`: `row = c · hw` when they are packed, more when each row carries
/// other data after them) and the sum of squared deviations from it, in `f64`, image by image
/// in order.
fn batch_sums(x: &[f32], n: usize, row: usize, hw: usize, ch: usize) -> (f64, f64) {
    let plane = |b: usize| &x[b * row + ch * hw..b * row + (ch + 1) * hw];
    let sum: f64 = (0..n).map(|b| plane(b).iter().map(|&v| v as f64).sum::<f64>()).sum();
    let mean = sum / (n * hw) as f64;
    let sq: f64 = (0..n).map(|b| plane(b).iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>()).sum();
    (mean, sq)
}

/// Moves channel `ch`'s running averages towards the batch's mean and unbiased variance, and
/// returns the batch's `(μ, 1/σ)` (biased variance) that training mode normalises with.
fn update_running(bn: &BatchNorm, stats: &mut [f32], ch: usize, mean: f64, sq: f64, count: usize) -> (f32, f32) {
    // The running averages see the unbiased variance (count ≥ 2 in training).
    let unbiased = sq / (count as f64 - 1.0);
    let m = &mut stats[bn.mean + ch];
    *m = (MOMENTUM * mean + (1.0 - MOMENTUM) * *m as f64) as f32;
    let v = &mut stats[bn.var + ch];
    *v = (MOMENTUM * unbiased + (1.0 - MOMENTUM) * *v as f64) as f32;
    (mean as f32, (1.0 / (sq / count as f64 + EPS).sqrt()) as f32)
}

/// Training mode's `(μ, 1/σ)` of every channel of `x` (`[n, c, hw]`, image `b` starting at
/// `b · row`, so the rows' own part of a vector input with teammate blocks after it is read in
/// place) into `out` (at `bn.mean + ch`), the running averages in `stats` moved as a pass in
/// [`Mode::Batch`] moves them: a pass in [`Mode::Given`] on `out` then normalises with the same
/// numbers. The channels' sums run in tasks of one channel each.
pub fn batch_moments(
    bn: &BatchNorm,
    stats: &mut [f32],
    x: &[f32],
    (n, c, hw, row): (usize, usize, usize, usize),
    out: &mut [(f32, f32)],
) {
    let mut sums = vec![(0.0f64, 0.0f64); c];
    run_tasks(sums.iter_mut().enumerate().collect(), |(ch, s)| *s = batch_sums(x, n, row, hw, ch));
    for (ch, (mean, sq)) in sums.into_iter().enumerate() {
        out[bn.mean + ch] = update_running(bn, stats, ch, mean, sq, n * hw);
    }
}

/// `x̂ = (x − μ) / σ` of `x` (`[n, c, hw]`) into `xhat` (`[n, hw, c]`), without the affine
/// part (the image's γ and β are folded into the first convolution, see
/// [`super::fold`]); `bn = None` only transposes.
#[allow(clippy::too_many_arguments)] // the layer, its statistics, the input's dimensions, the output
pub fn normalise(
    bn: Option<&BatchNorm>,
    mut mode: Mode<'_>,
    x: &[f32],
    n: usize,
    c: usize,
    hw: usize,
    xhat: &mut [f32],
) {
    // Every channel's statistics first (in training mode, the running averages move in
    // channel order), then the images' transposes in tasks of images.
    let moments: Vec<(f32, f32)> = (0..c).map(|ch| moments(bn, &mut mode, x, n, c, hw, ch)).collect();
    let step = task_images(n, 2 * c * hw);
    let tasks = xhat[..n * c * hw].chunks_mut(step * c * hw).zip(x[..n * c * hw].chunks(step * c * hw));
    run_tasks(tasks.collect(), |(xhat, x)| {
        for (xhat, x) in xhat.chunks_exact_mut(c * hw).zip(x.chunks_exact(c * hw)) {
            for (ch, &(mean, invstd)) in moments.iter().enumerate() {
                for (i, &v) in x[ch * hw..(ch + 1) * hw].iter().enumerate() {
                    xhat[i * c + ch] = (v - mean) * invstd;
                }
            }
        }
    });
}

/// Normalises `x` (`[n, c, hw]`) into `y = γ x̂ + β` and keeps `x̂` in `xhat` if given (both
/// `[n, hw, c]`); `bn = None` only transposes.
#[allow(clippy::too_many_arguments)] // the layer, its statistics, the input's dimensions, the outputs
pub fn forward(
    bn: Option<&BatchNorm>,
    params: &[f32],
    mut mode: Mode<'_>,
    x: &[f32],
    n: usize,
    c: usize,
    hw: usize,
    y: &mut [f32],
    mut xhat: Option<&mut [f32]>,
) {
    for ch in 0..c {
        let (mean, invstd) = moments(bn, &mut mode, x, n, c, hw, ch);
        let (gamma, beta) = bn.map_or((1.0, 0.0), |bn| (params[bn.weight + ch], params[bn.bias + ch]));
        // libtorch's form: y = x · α + (β − μ α), α = γ / σ.
        let alpha = gamma * invstd;
        let shift = beta - mean * alpha;
        for b in 0..n {
            for (i, &v) in x[(b * c + ch) * hw..(b * c + ch + 1) * hw].iter().enumerate() {
                let o = (b * hw + i) * c + ch;
                y[o] = v * alpha + shift;
                if let Some(xhat) = xhat.as_deref_mut() {
                    xhat[o] = (v - mean) * invstd;
                }
            }
        }
    }
}

/// `∂γ`, `∂β` of `bn` into `grads` from `dy` and `xhat` (both `[count, c]`).
pub fn backward(bn: &BatchNorm, dy: &[f32], xhat: &[f32], count: usize, grads: &mut [f32]) {
    let c = bn.n;
    let (mut dg, mut db) = (vec![0.0f64; c], vec![0.0f64; c]);
    for (d, h) in dy[..count * c].chunks_exact(c).zip(xhat.chunks_exact(c)) {
        for ch in 0..c {
            dg[ch] += (d[ch] * h[ch]) as f64;
            db[ch] += d[ch] as f64;
        }
    }
    for ch in 0..c {
        grads[bn.weight + ch] = dg[ch] as f32;
        grads[bn.bias + ch] = db[ch] as f32;
    }
}

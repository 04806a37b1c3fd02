//! Batch normalisation of the network's inputs, as libtorch's `batch_norm` with tch's defaults
//! (momentum 0.1, ε = 10⁻⁵): in training the batch's mean and biased variance normalise, and
//! the running averages move towards the mean and the *unbiased* variance; in evaluation the
//! running averages normalise. The image's γ and β are folded into the first convolution
//! ([`super::fold`]), so only its `x̂` is computed here. The input is read channels-first (`[n, C, hw]`, the NCHW image or
//! `[n, V]` with `hw = 1`) and written channels-last (`[n, hw, C]`), the native layout. Only the
//! affine parameters need gradients here (the inputs are data): `∂γ = Σ ∂y · x̂`, `∂β = Σ ∂y`.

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
}

impl Mode<'_> {
    /// The same mode for a shorter borrow (to run two batch norms in turn).
    pub fn reborrow(&mut self) -> Mode<'_> {
        match self {
            Mode::Running(s) => Mode::Running(s),
            Mode::Batch(s) => Mode::Batch(s),
        }
    }

    /// Length of the statistics buffer.
    pub fn len(&self) -> usize {
        match self {
            Mode::Running(s) => s.len(),
            Mode::Batch(s) => s.len(),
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
    let plane = |b: usize| &x[(b * c + ch) * hw..(b * c + ch + 1) * hw];
    let (mean, invstd) = match (bn, mode) {
        (None, _) => (0.0, 1.0),
        (Some(bn), Mode::Running(stats)) => {
            (stats[bn.mean + ch] as f64, 1.0 / (stats[bn.var + ch] as f64 + EPS).sqrt())
        }
        (Some(bn), Mode::Batch(stats)) => {
            let sum: f64 = (0..n).map(|b| plane(b).iter().map(|&v| v as f64).sum::<f64>()).sum();
            let mean = sum / count as f64;
            let sq: f64 = (0..n).map(|b| plane(b).iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>()).sum();
            // The running averages see the unbiased variance (count ≥ 2 in training).
            let unbiased = sq / (count as f64 - 1.0);
            let m = &mut stats[bn.mean + ch];
            *m = (MOMENTUM * mean + (1.0 - MOMENTUM) * *m as f64) as f32;
            let v = &mut stats[bn.var + ch];
            *v = (MOMENTUM * unbiased + (1.0 - MOMENTUM) * *v as f64) as f32;
            (mean, 1.0 / (sq / count as f64 + EPS).sqrt())
        }
    };
    (mean as f32, invstd as f32)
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
    for ch in 0..c {
        let (mean, invstd) = moments(bn, &mut mode, x, n, c, hw, ch);
        for b in 0..n {
            for (i, &v) in x[(b * c + ch) * hw..(b * c + ch + 1) * hw].iter().enumerate() {
                xhat[(b * hw + i) * c + ch] = (v - mean) * invstd;
            }
        }
    }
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

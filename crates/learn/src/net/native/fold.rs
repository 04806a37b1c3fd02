//! The image's batch norm folded into the first convolution. With `y = γ x̂ + β` per input
//! channel, the convolution of `y` is the convolution of `x̂` with the weight scaled by `γ`
//! (per input channel), plus `Σ_taps W β` over the taps that fall inside the image — a bias
//! that depends only on the pixel's position (padding contributes zeros, not β). So the first
//! block reads im2col rows of `x̂`, and its weight gradient `G = ∂outᵀ · cols(x̂)` gives
//! everything: `∂W = γ G + β M`, `∂γ = Σ W G`, `∂β = Σ W M`, where `M[c_out, tap]` sums the
//! output gradient over the pixels at which the tap is inside the image. This saves the input
//! gradient of the first convolution (a matrix product and col2im) that the batch norm's
//! parameters would otherwise need, and a pass over the image.

use super::conv;
use crate::net::arch::{BatchNorm, ConvBlock};

/// Scales the packed weight (`[C_out, k · k · C_in]`, im2col order) by `γ` per input channel
/// and writes the position-dependent bias `[side, side, C_out]` into `border`.
pub fn forward(b: &ConvBlock, k: usize, bn: &BatchNorm, params: &[f32], packed: &mut [f32], border: &mut [f32]) {
    let (s, ci_n, co_n, pad, kk) = (b.side, b.c_in, b.c_out, k / 2, k * k);
    let (gamma, beta) = (&params[bn.weight..bn.weight + ci_n], &params[bn.bias..bn.bias + ci_n]);
    // Σ_ci W β per output channel and tap, from the unscaled weight.
    let mut wb = vec![0.0f32; co_n * kk];
    for co in 0..co_n {
        for t in 0..kk {
            let w = &packed[(co * kk + t) * ci_n..(co * kk + t + 1) * ci_n];
            wb[co * kk + t] = w.iter().zip(beta).map(|(w, b)| w * b).sum();
        }
    }
    for row in packed.chunks_exact_mut(ci_n) {
        row.iter_mut().zip(gamma).for_each(|(w, g)| *w *= g);
    }
    conv::for_pixels(1, s, |p, _, y, x| {
        let out = &mut border[p * co_n..(p + 1) * co_n];
        out.fill(0.0);
        for ky in rows(y, k, pad, s) {
            for kx in conv::columns(x, k, pad, s) {
                out.iter_mut().enumerate().for_each(|(co, o)| *o += wb[co * kk + ky * k + kx]);
            }
        }
    });
}

/// The kernel rows `ky` whose input row `y + ky − pad` lies inside the image.
fn rows(y: usize, k: usize, pad: usize, s: usize) -> std::ops::Range<usize> {
    conv::columns(y, k, pad, s)
}

/// The gradients of the first convolution's weight and of the image batch norm's `γ`, `β`
/// from the output gradient `dout` (`[n, side, side, C_out]`, bias excluded) and
/// `g = ∂outᵀ · cols(x̂)` (packed layout).
#[allow(clippy::too_many_arguments)] // the block, the batch norm, their parameters and gradients
pub fn backward(
    b: &ConvBlock,
    k: usize,
    bn: &BatchNorm,
    params: &[f32],
    n: usize,
    dout: &[f32],
    g: &[f32],
    grads: &mut [f32],
) {
    let (s, ci_n, co_n, pad, kk) = (b.side, b.c_in, b.c_out, k / 2, k * k);
    // r[y, x, co] = Σ_images ∂out, then m[co, tap] over the pixels where the tap is inside.
    let mut r = vec![0.0f64; s * s * co_n];
    for img in dout[..n * s * s * co_n].chunks_exact(s * s * co_n) {
        r.iter_mut().zip(img).for_each(|(r, &d)| *r += d as f64);
    }
    let mut m = vec![0.0f64; co_n * kk];
    conv::for_pixels(1, s, |p, _, y, x| {
        for ky in rows(y, k, pad, s) {
            for kx in conv::columns(x, k, pad, s) {
                for co in 0..co_n {
                    m[co * kk + ky * k + kx] += r[p * co_n + co];
                }
            }
        }
    });
    let (gamma, beta) = (&params[bn.weight..bn.weight + ci_n], &params[bn.bias..bn.bias + ci_n]);
    let (mut dgamma, mut dbeta) = (vec![0.0f64; ci_n], vec![0.0f64; ci_n]);
    for co in 0..co_n {
        for ci in 0..ci_n {
            for t in 0..kk {
                let (gv, mv) = (g[(co * kk + t) * ci_n + ci] as f64, m[co * kk + t]);
                let wi = (co * ci_n + ci) * kk + t;
                let w = params[b.weight + wi] as f64;
                grads[b.weight + wi] = (gamma[ci] as f64 * gv + beta[ci] as f64 * mv) as f32;
                dgamma[ci] += w * gv;
                dbeta[ci] += w * mv;
            }
        }
    }
    for ci in 0..ci_n {
        grads[bn.weight + ci] = dgamma[ci] as f32;
        grads[bn.bias + ci] = dbeta[ci] as f32;
    }
}

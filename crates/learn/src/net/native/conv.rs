//! The image blocks "conv k × k (stride 1, same padding) → ReLU → max-pool p × p", channels-last
//! (`[n, side, side, C]`). The convolution is one matrix product over the whole batch: im2col
//! lays each output pixel's `k · k · C_in` inputs in a row (order `ky, kx, c`, zeros outside
//! the image), and the rows times the weight repacked to `[C_out, k · k · C_in]` give the
//! output `[n · side², C_out]`. ReLU and max-pool are fused (`max(relu(·)) = relu(max(·))`); the
//! backward pass finds each window's first maximum (libtorch's argmax) again in the kept
//! convolution output and routes the pooled gradient to it where the pooled value is positive; the convolution's
//! gradients are `∂W = ∂outᵀ · cols` and `∂cols = ∂out · W`, scattered back by col2im.

use crate::net::arch::ConvBlock;

/// libtorch's `[C_out, C_in, k, k]` weight as `[C_out, k · k · C_in]` (the im2col order).
pub fn pack_weight(b: &ConvBlock, k: usize, w: &[f32], packed: &mut [f32]) {
    let kk = k * k;
    for co in 0..b.c_out {
        for ci in 0..b.c_in {
            for r in 0..kk {
                packed[(co * kk + r) * b.c_in + ci] = w[(co * b.c_in + ci) * kk + r];
            }
        }
    }
}

/// The inverse of [`pack_weight`] (for the weight's gradient).
pub fn unpack_weight(b: &ConvBlock, k: usize, packed: &[f32], w: &mut [f32]) {
    let kk = k * k;
    for co in 0..b.c_out {
        for ci in 0..b.c_in {
            for r in 0..kk {
                w[(co * b.c_in + ci) * kk + r] = packed[(co * kk + r) * b.c_in + ci];
            }
        }
    }
}

/// The kernel columns `kx` whose input column `x + kx − pad` lies in `[0, side)`.
pub(super) fn columns(x: usize, k: usize, pad: usize, side: usize) -> std::ops::Range<usize> {
    pad.saturating_sub(x)..k.min(side + pad - x)
}

/// `dst.copy_from_slice(src)` for the runs of im2col: short ones in 4-float pieces (single
/// moves) rather than a `memcpy` call each.
fn copy_short(dst: &mut [f32], src: &[f32]) {
    if dst.len() >= 32 {
        return dst.copy_from_slice(src); // long enough for memcpy's wide moves to pay
    }
    let mut d = dst.chunks_exact_mut(4);
    let mut s = src.chunks_exact(4);
    for (d, s) in (&mut d).zip(&mut s) {
        d.copy_from_slice(s);
    }
    d.into_remainder().copy_from_slice(s.remainder());
}

/// Calls `f(row index, image, y, x)` for every output pixel in order (no divisions).
pub(super) fn for_pixels(n: usize, s: usize, mut f: impl FnMut(usize, usize, usize, usize)) {
    let mut p = 0;
    for img in 0..n {
        for y in 0..s {
            for x in 0..s {
                f(p, img, y, x);
                p += 1;
            }
        }
    }
}

/// Rows `[n · side², k · k · C_in]` of `x` (`[n, side, side, C_in]`). For each kernel row the
/// in-bounds kernel columns read adjacent pixels, one contiguous run of the channels-last input.
pub fn im2col(b: &ConvBlock, k: usize, n: usize, x: &[f32], cols: &mut [f32]) {
    let (s, c, pad) = (b.side, b.c_in, k / 2);
    let row_len = k * k * c;
    for_pixels(n, s, |p, img, y, xx| {
        let row = &mut cols[p * row_len..(p + 1) * row_len];
        let kxs = columns(xx, k, pad, s);
        for ky in 0..k {
            let dst = &mut row[ky * k * c..(ky + 1) * k * c];
            match (y + ky).checked_sub(pad).filter(|&iy| iy < s) {
                Some(iy) => {
                    if kxs.len() < k {
                        dst[..kxs.start * c].fill(0.0);
                        dst[kxs.end * c..].fill(0.0);
                    }
                    let src = ((img * s + iy) * s + xx + kxs.start - pad) * c;
                    copy_short(&mut dst[kxs.start * c..kxs.end * c], &x[src..src + kxs.len() * c]);
                }
                None => dst.fill(0.0),
            }
        }
    });
}

/// Adds the im2col rows' gradient `dcols` back onto the input's `dx` (`[n, side, side, C_in]`,
/// overwritten).
pub fn col2im(b: &ConvBlock, k: usize, n: usize, dcols: &[f32], dx: &mut [f32]) {
    let (s, c, pad) = (b.side, b.c_in, k / 2);
    let row_len = k * k * c;
    dx[..n * s * s * c].fill(0.0);
    for_pixels(n, s, |p, img, y, xx| {
        let row = &dcols[p * row_len..(p + 1) * row_len];
        let kxs = columns(xx, k, pad, s);
        for ky in 0..k {
            if let Some(iy) = (y + ky).checked_sub(pad).filter(|&iy| iy < s) {
                let dst = ((img * s + iy) * s + xx + kxs.start - pad) * c;
                let src = &row[(ky * k + kxs.start) * c..(ky * k + kxs.end) * c];
                for (d, &g) in dx[dst..dst + src.len()].iter_mut().zip(src) {
                    *d += g;
                }
            }
        }
    });
}

/// `pooled = relu(max over each p × p window of out + bias)` (`out [n, side, side, C_out]`
/// without the bias, `pooled [n, out_side, out_side, C_out]`; rows and columns past the last
/// whole window are dropped). Adding the per-channel bias after the maximum is exact: rounding
/// is monotonic, so `max(v + b) = max(v) + b` in `f32` too.
pub fn relu_pool(b: &ConvBlock, p: usize, n: usize, out: &[f32], bias: &[f32], pooled: &mut [f32]) {
    let (s, so, c) = (b.side, b.out_side, b.c_out);
    for img in 0..n {
        for py in 0..so {
            for px in 0..so {
                let o = ((img * so + py) * so + px) * c;
                let best = &mut pooled[o..o + c];
                let first = ((img * s + py * p) * s + px * p) * c;
                best.copy_from_slice(&out[first..first + c]);
                for dy in 0..p {
                    let i = ((img * s + py * p + dy) * s + px * p) * c;
                    for v in out[i..i + p * c].chunks_exact(c) {
                        // `if` rather than f32::max: no NaN branch, so this vectorises.
                        best.iter_mut().zip(v).for_each(|(b, &v)| *b = if v > *b { v } else { *b });
                    }
                }
                for (v, &b) in best.iter_mut().zip(bias) {
                    let y = *v + b;
                    *v = if y > 0.0 { y } else { 0.0 };
                }
            }
        }
    }
}

/// The convolution output's gradient `dout` (overwritten) from the pooled one: each window's
/// gradient goes to its first maximum of `out + bias` (libtorch's argmax), found again here,
/// where the pooled value is positive (else the ReLU stops it).
#[allow(clippy::too_many_arguments)] // the block, its forward values, gradients in and out
pub fn relu_pool_backward(
    b: &ConvBlock,
    p: usize,
    n: usize,
    out: &[f32],
    bias: &[f32],
    pooled: &[f32],
    dpooled: &[f32],
    dout: &mut [f32],
) {
    let (s, so, c) = (b.side, b.out_side, b.c_out);
    let dout = &mut dout[..n * s * s * c];
    if s % p != 0 {
        dout.fill(0.0); // the dropped rows and columns
    }
    // Per channel: the gradient still to place (zero once placed or where the ReLU stops it).
    let mut left = vec![0.0f32; c];
    for img in 0..n {
        for py in 0..so {
            for px in 0..so {
                let o = ((img * so + py) * so + px) * c;
                let m = &pooled[o..o + c];
                for ((l, &g), &m) in left.iter_mut().zip(&dpooled[o..o + c]).zip(m) {
                    *l = if m > 0.0 { g } else { 0.0 };
                }
                for dy in 0..p {
                    let i = ((img * s + py * p + dy) * s + px * p) * c;
                    for (v, d) in out[i..i + p * c].chunks_exact(c).zip(dout[i..i + p * c].chunks_exact_mut(c)) {
                        // Arithmetic selects: the comparisons of random data would mispredict.
                        for ((((d, &v), l), &m), &b) in d.iter_mut().zip(v).zip(left.iter_mut()).zip(m).zip(bias) {
                            let hit = if v + b == m { *l } else { 0.0 };
                            *d = hit;
                            *l -= hit;
                        }
                    }
                }
            }
        }
    }
}

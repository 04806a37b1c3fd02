//! The image blocks "conv k × k (stride 1, same padding) → ReLU → max-pool p × p", channels-last
//! (`[n, side, side, C]`). The convolution is one matrix product over the whole batch: im2col
//! lays each output pixel's `k · k · C_in` inputs in a row (order `ky, kx, c`, zeros outside
//! the image), and the rows times the weight repacked to `[C_out, k · k · C_in]` give the
//! output `[n · side², C_out]`. ReLU and max-pool are fused (`max(relu(·)) = relu(max(·))`) and
//! keep each window's argmax (the first maximum, as libtorch) for the backward pass, which
//! routes the pooled gradient to it where the pooled value is positive; the convolution's
//! gradients are `∂W = ∂outᵀ · cols` and `∂cols = ∂out · W`, scattered back by col2im.

use super::arch::ConvBlock;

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

/// The in-bounds input pixel of output pixel `(y, x)` under kernel offset `(ky, kx)`.
fn source(y: usize, x: usize, ky: usize, kx: usize, pad: usize, side: usize) -> Option<(usize, usize)> {
    let (iy, ix) = ((y + ky).checked_sub(pad)?, (x + kx).checked_sub(pad)?);
    (iy < side && ix < side).then_some((iy, ix))
}

/// Rows `[n · side², k · k · C_in]` of `x` (`[n, side, side, C_in]`).
pub fn im2col(b: &ConvBlock, k: usize, n: usize, x: &[f32], cols: &mut [f32]) {
    let (s, c, pad) = (b.side, b.c_in, k / 2);
    let row_len = k * k * c;
    for (p, row) in cols[..n * s * s * row_len].chunks_exact_mut(row_len).enumerate() {
        let (img, y, xx) = (p / (s * s), p / s % s, p % s);
        for ky in 0..k {
            for kx in 0..k {
                let dst = &mut row[(ky * k + kx) * c..][..c];
                match source(y, xx, ky, kx, pad, s) {
                    Some((iy, ix)) => dst.copy_from_slice(&x[((img * s + iy) * s + ix) * c..][..c]),
                    None => dst.fill(0.0),
                }
            }
        }
    }
}

/// Adds the im2col rows' gradient `dcols` back onto the input's `dx` (`[n, side, side, C_in]`,
/// overwritten).
pub fn col2im(b: &ConvBlock, k: usize, n: usize, dcols: &[f32], dx: &mut [f32]) {
    let (s, c, pad) = (b.side, b.c_in, k / 2);
    let row_len = k * k * c;
    dx[..n * s * s * c].fill(0.0);
    for (p, row) in dcols[..n * s * s * row_len].chunks_exact(row_len).enumerate() {
        let (img, y, xx) = (p / (s * s), p / s % s, p % s);
        for ky in 0..k {
            for kx in 0..k {
                if let Some((iy, ix)) = source(y, xx, ky, kx, pad, s) {
                    let dst = &mut dx[((img * s + iy) * s + ix) * c..][..c];
                    for (d, &g) in dst.iter_mut().zip(&row[(ky * k + kx) * c..][..c]) {
                        *d += g;
                    }
                }
            }
        }
    }
}

/// `pooled = relu(max over each p × p window of out)` (`out [n, side, side, C_out]`, `pooled
/// [n, out_side, out_side, C_out]`), with the index in `out` of each window's first maximum.
pub fn relu_pool(b: &ConvBlock, p: usize, n: usize, out: &[f32], pooled: &mut [f32], argmax: &mut [u32]) {
    let (s, so, c) = (b.side, b.out_side, b.c_out);
    for img in 0..n {
        for py in 0..so {
            for px in 0..so {
                let o = ((img * so + py) * so + px) * c;
                let (best, arg) = (&mut pooled[o..o + c], &mut argmax[o..o + c]);
                for dy in 0..p {
                    for dx in 0..p {
                        let i = ((img * s + py * p + dy) * s + px * p + dx) * c;
                        let src = &out[i..i + c];
                        if dy == 0 && dx == 0 {
                            best.copy_from_slice(src);
                            arg.iter_mut().enumerate().for_each(|(ch, a)| *a = (i + ch) as u32);
                            continue;
                        }
                        for ch in 0..c {
                            if src[ch] > best[ch] {
                                best[ch] = src[ch];
                                arg[ch] = (i + ch) as u32;
                            }
                        }
                    }
                }
                best.iter_mut().for_each(|v| *v = v.max(0.0));
            }
        }
    }
}

/// The convolution output's gradient `dout` (overwritten) from the pooled one.
pub fn relu_pool_backward(dpooled: &[f32], pooled: &[f32], argmax: &[u32], dout: &mut [f32]) {
    dout.fill(0.0);
    for ((&g, &v), &a) in dpooled.iter().zip(pooled).zip(argmax) {
        if v > 0.0 {
            dout[a as usize] = g;
        }
    }
}

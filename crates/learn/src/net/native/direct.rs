//! Direct convolution kernels for the image blocks whose channel counts are 8, 16, 32 or 64
//! (the CPU preset's 16 and 32): each output pixel's `C_out` values are accumulated in vector
//! registers straight from a zero-bordered channels-last copy of the input, a few pixels at a
//! time, with no im2col copy and no GEMM packing, which [`super::conv`]'s im2col path spends
//! as much time on as on its products. The weight is held "taps-major", `[k · k · C_in,
//! C_out]` (the transpose of the im2col packing), so a tap's `C_out` weights are one run.
//!
//! - [`forward`]: `out[p, :] (+)= Σ_tap Σ_c xpad[p + tap, c] · w[tap, c, :]`;
//! - [`weight_grad`]: `g[tap, c, :] (+)= Σ_p xpad[p + tap, c] · ∂out[p, :]`;
//! - the input's gradient is [`forward`] on the zero-bordered `∂out` with the weight flipped
//!   and transposed ([`flip`]), a "full" convolution.
//!
//! Every sum runs in a fixed order (taps, then channels; pixels in order), so results do not
//! depend on anything but the inputs. On x86-64 CPUs with AVX2 and FMA the same code is
//! compiled for them (fused multiply-adds) and chosen at run time; elsewhere it is plain
//! multiply-adds, so the two agree to rounding, as libtorch's kernels on two machines do.

/// Whether the direct kernels take `c` as a vector width (output channels of a pass).
pub fn supports(c: usize) -> bool {
    matches!(c, 8 | 16 | 32 | 64)
}

/// Copies images `x` (`[n, side, side, c]`) into `out` (`[n, side + 2·pad, side + 2·pad, c]`)
/// with a zero border of `pad` pixels.
pub fn pad(n: usize, side: usize, c: usize, pad: usize, x: &[f32], out: &mut [f32]) {
    let sp = side + 2 * pad;
    out[..n * sp * sp * c].fill(0.0);
    for img in 0..n {
        for y in 0..side {
            let src = ((img * side + y) * side) * c;
            let dst = ((img * sp + y + pad) * sp + pad) * c;
            out[dst..dst + side * c].copy_from_slice(&x[src..src + side * c]);
        }
    }
}

/// The im2col-packed weight (`[C_out, k · k · C_in]`) as taps-major (`[k · k · C_in, C_out]`).
pub fn taps_major(c_out: usize, kkc: usize, packed: &[f32], out: &mut [f32]) {
    for o in 0..c_out {
        for t in 0..kkc {
            out[t * c_out + o] = packed[o * kkc + t];
        }
    }
}

/// The inverse of [`taps_major`] (for the weight's gradient).
pub fn packed_from_taps(c_out: usize, kkc: usize, taps: &[f32], out: &mut [f32]) {
    for o in 0..c_out {
        for t in 0..kkc {
            out[o * kkc + t] = taps[t * c_out + o];
        }
    }
}

/// The weight of the input-gradient pass: `w` (`[k·k·C_in, C_out]`) with its taps reversed and
/// its channels swapped, `[k·k·C_out, C_in]`.
pub fn flip(k: usize, c_in: usize, c_out: usize, w: &[f32], out: &mut [f32]) {
    let kk = k * k;
    for t in 0..kk {
        for c in 0..c_in {
            for o in 0..c_out {
                out[((kk - 1 - t) * c_out + o) * c_in + c] = w[(t * c_in + c) * c_out + o];
            }
        }
    }
}

/// The geometry of one pass: `n` images of `side × side` output pixels, a `k × k` kernel over
/// `c_in` input channels, read from the input zero-bordered by `k / 2`.
#[derive(Debug, Clone, Copy)]
pub struct Pass {
    pub n: usize,
    pub side: usize,
    pub k: usize,
    pub c_in: usize,
}

impl Pass {
    fn padded_side(&self) -> usize {
        self.side + 2 * (self.k / 2)
    }
}

/// `out` (`[n, side, side, C_out]`) = (or, with `accumulate`, +=) the convolution of the
/// zero-bordered `xpad` (`[n, side + 2·(k/2), …, c_in]`) with the taps-major `w`.
///
/// # Panics
/// When `C_out` (`w.len() / (k·k·c_in)`) is not [`supports`]ed or a buffer is short: the
/// callers size them from one layout.
pub fn forward(p: Pass, xpad: &[f32], w: &[f32], accumulate: bool, out: &mut [f32]) {
    let c_out = w.len() / (p.k * p.k * p.c_in);
    assert!(supports(c_out) && w.len() == p.k * p.k * p.c_in * c_out, "direct::forward: {c_out} output channels");
    assert!(xpad.len() >= p.n * p.padded_side().pow(2) * p.c_in && out.len() >= p.n * p.side * p.side * c_out);
    run(p, xpad, accumulate, Op::Forward { w, out });
}

/// `g` (`[k·k·c_in, C_out]`) = (or, with `accumulate`, +=) the weight gradient of [`forward`]
/// for the output gradient `dout` (`[n, side, side, C_out]`).
///
/// # Panics
/// As [`forward`].
pub fn weight_grad(p: Pass, xpad: &[f32], dout: &[f32], accumulate: bool, g: &mut [f32]) {
    weight_grad_taps(p, xpad, dout, accumulate, 0..p.k * p.k, g);
}

/// [`weight_grad`]'s rows of the taps `taps` (`g`: `[taps.len()·c_in, C_out]`), each computed
/// as [`weight_grad`] computes it: a tap's rows depend on nothing but the tap, so a pass split
/// into tasks of taps gives the same bits.
///
/// # Panics
/// As [`weight_grad`], and when `taps` reaches past the `k·k` taps.
pub fn weight_grad_taps(
    p: Pass,
    xpad: &[f32],
    dout: &[f32],
    accumulate: bool,
    taps: std::ops::Range<usize>,
    g: &mut [f32],
) {
    let rows = taps.len() * p.c_in;
    let c_out = g.len() / rows.max(1);
    assert!(
        supports(c_out) && g.len() == rows * c_out && taps.end <= p.k * p.k,
        "direct::weight_grad: {c_out} output channels, taps {taps:?}"
    );
    assert!(xpad.len() >= p.n * p.padded_side().pow(2) * p.c_in && dout.len() >= p.n * p.side * p.side * c_out);
    run(p, xpad, accumulate, Op::WeightGrad { dout, g, taps });
}

/// What a pass computes, with its operands (checked by the caller).
enum Op<'a> {
    Forward { w: &'a [f32], out: &'a mut [f32] },
    WeightGrad { dout: &'a [f32], g: &'a mut [f32], taps: std::ops::Range<usize> },
}

/// Runs `op` compiled for AVX2 + FMA where the CPU has them, else for the baseline.
fn run(p: Pass, xpad: &[f32], accumulate: bool, op: Op) {
    #[cfg(target_arch = "x86_64")]
    if fma() {
        // SAFETY: the CPU has AVX2 and FMA.
        return unsafe { run_fma(p, xpad, accumulate, op) };
    }
    run_any::<false>(p, xpad, accumulate, op);
}

/// Whether the CPU has AVX2 and FMA (asked once).
#[cfg(target_arch = "x86_64")]
fn fma() -> bool {
    static HAS: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *HAS.get_or_init(|| std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_fma(p: Pass, xpad: &[f32], accumulate: bool, op: Op) {
    run_any::<true>(p, xpad, accumulate, op);
}

/// `a · b + c`, fused where the caller is compiled for FMA.
#[inline(always)]
fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

// Register tiles of R pixels (forward) or R input channels (weight gradient) by C_out: 64
// accumulator floats, 8 of the 16 AVX2 registers; the rest hold weights or gradients and
// broadcasts.
#[inline(always)]
fn run_any<const FMA: bool>(p: Pass, xpad: &[f32], accumulate: bool, op: Op) {
    macro_rules! by_width {
        ($c_out:expr, $f:ident($($arg:expr),*)) => {
            match $c_out {
                8 => $f::<8, 8, FMA>($($arg),*),
                16 => $f::<16, 4, FMA>($($arg),*),
                32 => $f::<32, 2, FMA>($($arg),*),
                _ => $f::<64, 1, FMA>($($arg),*),
            }
        };
    }
    let kkc = p.k * p.k * p.c_in;
    match op {
        Op::Forward { w, out } => by_width!(w.len() / kkc, forward_co(p, xpad, w, accumulate, out)),
        Op::WeightGrad { dout, g, taps } => {
            by_width!(g.len() / (taps.len() * p.c_in), weight_grad_co(p, xpad, dout, accumulate, taps, g))
        }
    }
}

#[inline(always)]
fn forward_co<const CO: usize, const R: usize, const FMA: bool>(
    p: Pass,
    xpad: &[f32],
    w: &[f32],
    accumulate: bool,
    out: &mut [f32],
) {
    // The first block's shape (3 × 3 over 4 channels) with its loops known, so the compiler
    // unrolls them; any other shape with its loops counted at run time.
    if (p.k, p.c_in) == (3, 4) {
        forward_rows::<CO, R, FMA, 3, 4>(p, xpad, w, accumulate, out)
    } else {
        forward_rows::<CO, R, FMA, 0, 0>(p, xpad, w, accumulate, out)
    }
}

#[inline(always)]
fn forward_rows<const CO: usize, const R: usize, const FMA: bool, const K: usize, const CI: usize>(
    p: Pass,
    xpad: &[f32],
    w: &[f32],
    accumulate: bool,
    out: &mut [f32],
) {
    let (s, sp, ci) = (p.side, p.padded_side(), p.c_in);
    for img in 0..p.n {
        let xi = &xpad[img * sp * sp * ci..(img + 1) * sp * sp * ci];
        for y in 0..s {
            let row = &mut out[(img * s + y) * s * CO..(img * s + y + 1) * s * CO];
            let mut x = 0;
            while x + R <= s {
                forward_tile::<CO, R, FMA, K, CI>(p, xi, w, y, x, accumulate, &mut row[x * CO..(x + R) * CO]);
                x += R;
            }
            while x < s {
                forward_tile::<CO, 1, FMA, K, CI>(p, xi, w, y, x, accumulate, &mut row[x * CO..(x + 1) * CO]);
                x += 1;
            }
        }
    }
}

/// Output pixels `x .. x + R` of row `y` of one image; `K`, `CI`: the kernel side and input
/// channels when known at compile time (0: read from `p`).
#[inline(always)]
fn forward_tile<const CO: usize, const R: usize, const FMA: bool, const K: usize, const CI: usize>(
    p: Pass,
    xi: &[f32],
    w: &[f32],
    y: usize,
    x: usize,
    accumulate: bool,
    out: &mut [f32],
) {
    let (k, ci) = (if K > 0 { K } else { p.k }, if CI > 0 { CI } else { p.c_in });
    let sp = p.side + 2 * (k / 2);
    let mut acc = [[0.0f32; CO]; R];
    if accumulate {
        for (r, a) in acc.iter_mut().enumerate() {
            a.copy_from_slice(&out[r * CO..(r + 1) * CO]);
        }
    }
    for ky in 0..k {
        for kx in 0..k {
            let base = ((y + ky) * sp + x + kx) * ci;
            let taps = &w[(ky * k + kx) * ci * CO..(ky * k + kx + 1) * ci * CO];
            let xs = &xi[base..base + (R - 1) * ci + ci];
            for (c, wc) in taps.chunks_exact(CO).enumerate() {
                let wc: &[f32; CO] = wc.try_into().expect("CO weights");
                for (r, a) in acc.iter_mut().enumerate() {
                    let v = xs[r * ci + c];
                    for j in 0..CO {
                        a[j] = madd::<FMA>(wc[j], v, a[j]);
                    }
                }
            }
        }
    }
    for (r, a) in acc.iter().enumerate() {
        out[r * CO..(r + 1) * CO].copy_from_slice(a);
    }
}

#[inline(always)]
fn weight_grad_co<const CO: usize, const R: usize, const FMA: bool>(
    p: Pass,
    xpad: &[f32],
    dout: &[f32],
    accumulate: bool,
    taps: std::ops::Range<usize>,
    g: &mut [f32],
) {
    let (k, s, sp, ci) = (p.k, p.side, p.padded_side(), p.c_in);
    let t0 = taps.start;
    // R input channels of one tap at a time, over every pixel of every image.
    for t in taps {
        let (ky, kx) = (t / k, t % k);
        let mut c0 = 0;
        while c0 < ci {
            let r_here = R.min(ci - c0);
            let mut acc = [[0.0f32; CO]; R];
            // Row r of this tile in `g`, which holds the rows of `taps` only.
            let row = |r: usize| ((t - t0) * ci + c0 + r) * CO..((t - t0) * ci + c0 + r + 1) * CO;
            if accumulate {
                for (r, a) in acc.iter_mut().enumerate().take(r_here) {
                    a.copy_from_slice(&g[row(r)]);
                }
            }
            for img in 0..p.n {
                let xi = &xpad[img * sp * sp * ci..(img + 1) * sp * sp * ci];
                let di = &dout[img * s * s * CO..(img + 1) * s * s * CO];
                for y in 0..s {
                    for (x, d) in di[y * s * CO..(y + 1) * s * CO].chunks_exact(CO).enumerate() {
                        let d: &[f32; CO] = d.try_into().expect("CO gradients");
                        let base = ((y + ky) * sp + x + kx) * ci + c0;
                        // A full tile's slice has its length known when compiled, so the loop
                        // over it unrolls; the last, partial tile is the same sum.
                        if r_here == R {
                            accumulate_outer::<CO, FMA>(&mut acc, &xi[base..base + R], d);
                        } else {
                            accumulate_outer::<CO, FMA>(&mut acc, &xi[base..base + r_here], d);
                        }
                    }
                }
            }
            for (r, a) in acc.iter().enumerate().take(r_here) {
                g[row(r)].copy_from_slice(a);
            }
            c0 += r_here;
        }
    }
}

/// `acc[r] += xs[r] · d` for the `xs.len()` first rows of `acc`.
#[inline(always)]
fn accumulate_outer<const CO: usize, const FMA: bool>(acc: &mut [[f32; CO]], xs: &[f32], d: &[f32; CO]) {
    for (a, &v) in acc.iter_mut().zip(xs) {
        for j in 0..CO {
            a[j] = madd::<FMA>(d[j], v, a[j]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The convolution by its definition, in f64, and the gradients of `Σ out ⊙ dout` with
    /// respect to the weight and the input by the chain rule, term by term: `[n, s, s, co]`
    /// from unpadded `[n, s, s, ci]` and a taps-major weight.
    #[allow(clippy::type_complexity, clippy::too_many_arguments)] // the shapes, inputs and gradient
    fn reference(
        n: usize,
        s: usize,
        k: usize,
        ci: usize,
        co: usize,
        x: &[f32],
        w: &[f32],
        dout: &[f32],
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let pad = k / 2;
        let (mut out, mut gw, mut gx) =
            (vec![0.0f64; n * s * s * co], vec![0.0f64; k * k * ci * co], vec![0.0f64; n * s * s * ci]);
        for img in 0..n {
            for y in 0..s {
                for xx in 0..s {
                    for ky in 0..k {
                        for kx in 0..k {
                            let (iy, ix) = ((y + ky) as i64 - pad as i64, (xx + kx) as i64 - pad as i64);
                            if iy < 0 || ix < 0 || iy >= s as i64 || ix >= s as i64 {
                                continue;
                            }
                            for c in 0..ci {
                                let xi = ((img * s + iy as usize) * s + ix as usize) * ci + c;
                                for o in 0..co {
                                    let (oi, wi) =
                                        (((img * s + y) * s + xx) * co + o, ((ky * k + kx) * ci + c) * co + o);
                                    out[oi] += x[xi] as f64 * w[wi] as f64;
                                    gw[wi] += x[xi] as f64 * dout[oi] as f64;
                                    gx[xi] += w[wi] as f64 * dout[oi] as f64;
                                }
                            }
                        }
                    }
                }
            }
        }
        (out, gw, gx)
    }

    fn data(len: usize, seed: u32) -> Vec<f32> {
        // A small LCG: deterministic values in [-1, 1).
        let mut s = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
        (0..len)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (s >> 8) as f32 / (1u32 << 23) as f32 - 1.0
            })
            .collect()
    }

    #[test]
    fn forward_weight_and_input_gradients_match_the_definition() {
        for (n, s, k, ci, co) in
            [(2, 16, 3, 4, 16), (3, 8, 3, 16, 32), (1, 5, 5, 3, 8), (2, 7, 3, 32, 64), (1, 4, 1, 2, 16)]
        {
            let pad = k / 2;
            let sp = s + 2 * pad;
            let (x, w) = (data(n * s * s * ci, 1), data(k * k * ci * co, 2));
            let mut xpad = vec![0.0; n * sp * sp * ci];
            super::pad(n, s, ci, pad, &x, &mut xpad);
            let p = Pass { n, side: s, k, c_in: ci };
            // Forward, and accumulating onto a start value.
            let dout = data(n * s * s * co, 3);
            let (want, want_gw, want_gx) = reference(n, s, k, ci, co, &x, &w, &dout);
            let close = |what: &str, got: &[f32], want: &[f64]| {
                for (i, (a, b)) in got.iter().zip(want).enumerate() {
                    assert!(
                        (*a as f64 - b).abs() < 1e-3 * (1.0 + b.abs()),
                        "{what} n {n} side {s} k {k} ci {ci} co {co} [{i}]: {a} vs {b}"
                    );
                }
            };
            let mut out = vec![0.0; n * s * s * co];
            forward(p, &xpad, &w, false, &mut out);
            close("forward", &out, &want);
            let mut out2 = vec![0.5; n * s * s * co];
            forward(p, &xpad, &w, true, &mut out2);
            close("accumulated forward", &out2, &want.iter().map(|v| v + 0.5).collect::<Vec<_>>());
            let mut g = vec![0.0; k * k * ci * co];
            weight_grad(p, &xpad, &dout, false, &mut g);
            close("weight gradient", &g, &want_gw);
            let mut g2 = vec![1.0; k * k * ci * co];
            weight_grad(p, &xpad, &dout, true, &mut g2);
            close("accumulated weight gradient", &g2, &want_gw.iter().map(|v| v + 1.0).collect::<Vec<_>>());
            // One tap at a time (the tasks of the parallel backward pass): the same bits.
            let mut by_tap = vec![0.0; k * k * ci * co];
            for (t, rows) in by_tap.chunks_mut(ci * co).enumerate() {
                weight_grad_taps(p, &xpad, &dout, false, t..t + 1, rows);
            }
            assert_eq!(
                by_tap.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                g.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            if supports(ci) {
                let mut dpad = vec![0.0; n * sp * sp * co];
                super::pad(n, s, co, pad, &dout, &mut dpad);
                let mut wf = vec![0.0; k * k * co * ci];
                flip(k, ci, co, &w, &mut wf);
                let mut dx = vec![0.0; n * s * s * ci];
                forward(Pass { c_in: co, ..p }, &dpad, &wf, false, &mut dx);
                close("input gradient", &dx, &want_gx);
            }
        }
    }

    #[test]
    fn layouts_round_trip() {
        let (co, kkc) = (16, 36);
        let packed = data(co * kkc, 4);
        let (mut taps, mut back) = (vec![0.0; co * kkc], vec![0.0; co * kkc]);
        taps_major(co, kkc, &packed, &mut taps);
        packed_from_taps(co, kkc, &taps, &mut back);
        assert_eq!(packed, back);
        assert_eq!(taps[5 * co + 3], packed[3 * kkc + 5]);
    }
}

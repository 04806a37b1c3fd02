//! The CPU preset's three convolutions (batch 64: 16² × 4 → 16, 8² × 16 → 32, 4² × 32 → 32,
//! 3 × 3) on the native network's two paths, one thread: `cargo run --release -p
//! firefront-learn --example conv_profile [REPS]` prints the time per call (best of 7 rounds)
//! of the forward product, the weight gradient and the input gradient on the im2col + SGEMM
//! path and on the direct kernels, and the GFLOP/s of each (the direct input gradient needs
//! 8, 16, 32 or 64 input channels: the first block's row is left out).

use firefront_learn::net::arch::ConvBlock;
use firefront_learn::net::native::conv;
use firefront_learn::net::native::direct::{self, Pass};
use firefront_learn::net::native::gemm::{View, gemm};
use std::time::Instant;

/// Seconds per call: the best of 7 rounds of `reps` calls (the machine is shared and its
/// clock varies; the best round is the least disturbed).
fn time(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    (0..7)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..reps {
                f();
            }
            start.elapsed().as_secs_f64() / reps as f64
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let reps: usize = std::env::args().nth(1).map(|a| a.parse().expect("REPS: a number")).unwrap_or(50);
    let (n, k) = (64, 3);
    println!("{:<22} {:>10} {:>10} {:>10} {:>10}", "block (per call)", "im2col ms", "GFLOP/s", "direct ms", "GFLOP/s");
    for (side, ci, co) in [(16, 4, 16), (8, 16, 32), (4, 32, 32)] {
        let b = ConvBlock { c_in: ci, c_out: co, side, out_side: side / 2, weight: 0, bias: 0 };
        let (px, kkc, sp) = (n * side * side, k * k * ci, side + 2);
        let x: Vec<f32> = (0..px * ci).map(|i| ((i * 7919) % 13) as f32 / 13.0 - 0.5).collect();
        let w: Vec<f32> = (0..co * kkc).map(|i| ((i * 104_729) % 17) as f32 / 17.0 - 0.5).collect();
        let dout: Vec<f32> = (0..px * co).map(|i| ((i * 31) % 11) as f32 / 11.0 - 0.5).collect();
        let (mut cols, mut out, mut g, mut dcols, mut dx) =
            (vec![0.0; px * kkc], vec![0.0; px * co], vec![0.0; co * kkc], vec![0.0; px * kkc], vec![0.0; px * ci]);
        let (mut xpad, mut taps, mut dpad, mut wf) =
            (vec![0.0; n * sp * sp * ci], vec![0.0; co * kkc], vec![0.0; n * sp * sp * co], vec![0.0; co * kkc]);
        let flop = 2.0 * (px * kkc * co) as f64 * 1e-9;
        let pass = Pass { n, side, k, c_in: ci };
        let rows: [(&str, f64, f64); 3] = [
            (
                "forward",
                time(reps, || {
                    conv::im2col(&b, k, n, &x, &mut cols);
                    gemm(View::rows(&cols, px, kkc), View::rows(&w, co, kkc).t(), 0.0, &mut out);
                }),
                time(reps, || {
                    direct::pad(n, side, ci, 1, &x, &mut xpad);
                    direct::taps_major(co, kkc, &w, &mut taps);
                    direct::forward(pass, &xpad, &taps, false, &mut out);
                }),
            ),
            (
                "weight gradient",
                time(reps, || {
                    conv::im2col(&b, k, n, &x, &mut cols);
                    gemm(View::rows(&dout, px, co).t(), View::rows(&cols, px, kkc), 0.0, &mut g);
                }),
                time(reps, || direct::weight_grad(pass, &xpad, &dout, false, &mut taps)),
            ),
            (
                if direct::supports(ci) { "input gradient" } else { "" },
                time(reps, || {
                    gemm(View::rows(&dout, px, co), View::rows(&w, co, kkc), 0.0, &mut dcols);
                    conv::col2im(&b, k, n, &dcols, &mut dx);
                }),
                time(reps, || {
                    direct::pad(n, side, co, 1, &dout, &mut dpad);
                    direct::flip(k, ci, co, &w, &mut wf);
                    if direct::supports(ci) {
                        direct::forward(Pass { c_in: co, ..pass }, &dpad, &wf, false, &mut dx);
                    }
                }),
            ),
        ];
        for (what, a, d) in rows.into_iter().filter(|r| !r.0.is_empty()) {
            let name = format!("{side}²×{ci}→{co} {what}");
            println!("{name:<22} {:>10.3} {:>10.1} {:>10.3} {:>10.1}", a * 1e3, flop / a, d * 1e3, flop / d);
        }
    }
}

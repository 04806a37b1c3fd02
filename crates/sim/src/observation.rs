//! The observation each UAV's Q-network sees (SPEC §5, paper §V-B): an egocentric image and a
//! vector.
//!
//! **Image.** For each view scale `k` of [`ObservationConfig::scales`], two layers of
//! `size × size` pixels: belief (1.0 where `b̂ = 1`) and coverage (age / 255; 0.0 = measured in
//! the last step, 1.0 = never or ≥ 255 steps ago). With `k = 1` pixel `(r, c)` shows the cell
//! containing the world point `p + (h − r)·f + (c − h)·s`, `h = size / 2`, where `p` is the UAV
//! position, `f` the forward unit vector (fixed-wing `(cos ψ, sin ψ)`, multi-copter north) and
//! `s` the right-hand one (`(−sin ψ, cos ψ)`, multi-copter east): the UAV sits at pixel `(h, h)`
//! and, for the fixed-wing, its heading points up. Off-map pixels read belief 0.0, coverage 1.0.
//! A view with `k > 1` is the `k × k` pooling of the `k`-times-larger view rendered the same way
//! (belief: max, coverage: mean), so one pixel covers `k × k` cells.
//!
//! **Vector.** Multi-copter: own `[x, y]`, then per other UAV `j` (in index order)
//! `[Δx, Δy, d, a_{t−1}^j]` (the last action is −1 before the first step). Fixed-wing: own
//! `[φ]`, then per other UAV `[d, Δβ, Δψ, φ_j]`, with Δβ the bearing of `j` relative to own
//! heading and Δψ = ψ_j − ψ, both wrapped to `[−π, π)`. Lengths in cells, angles in radians.
//! Under restricted communication (SPEC §8) the block of a teammate the UAV does not reach is
//! zeros ([`hide_unreachable`]).
//!
//! Rendering is the hot path of training: the team's belief and coverage are turned into two
//! float planes once per step ([`Renderer::prepare`], or [`Renderer::prepare_from`] for the
//! replay memory's rebuilt frames), then every UAV's image is sampled from them into a
//! caller-provided buffer, with no allocation; on CPUs with AVX2 eight pixels at a time.

use crate::belief::{BeliefMap, LOG_ODDS_MAX, MAX_AGE, SeenCells};
use crate::config::{EnvConfig, ObservationConfig};
use crate::uav::{Pose, UavKind, wrap_angle};

/// Shapes of one UAV's observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObservationShape {
    /// Image layers.
    pub channels: usize,
    /// Image side in pixels.
    pub size: usize,
    /// Length of the vector observation.
    pub vector_len: usize,
}

impl ObservationShape {
    /// The shape of one UAV's observation in environments of `cfg`: the environment renders
    /// it, and the replay memory re-renders it.
    pub fn of(cfg: &EnvConfig) -> Self {
        Self {
            channels: cfg.observation.channels(),
            size: cfg.observation.size,
            vector_len: vector_len(cfg.uav.kind, cfg.uav.agents),
        }
    }

    /// Floats in one image.
    pub fn image_len(&self) -> usize {
        self.channels * self.size * self.size
    }
}

/// Length of the vector observation of a team of `agents` UAVs of `kind`.
pub fn vector_len(kind: UavKind, agents: usize) -> usize {
    let own = match kind {
        UavKind::MultiCopter => 2,
        UavKind::FixedWing => 1,
    };
    own + 4 * (agents - 1)
}

/// Off-map pixel value: belief 0, coverage 1.
const OFF_MAP: [f32; 2] = [0.0, 1.0];
/// Added before truncating to get `floor` of a coordinate without a libm call: exact to 2^-32
/// for coordinates above −2^20 cells.
const FLOOR_OFFSET: f64 = 1_048_576.0;
/// The same for 32.32 fixed-point values: exact to 2^-9 units (2^-41 cells) above −2^43 units.
const FIXED_OFFSET: f64 = 8_796_093_022_208.0;

#[inline(always)]
fn to_fixed(v: f64) -> i64 {
    (v * 4_294_967_296.0 + FIXED_OFFSET) as i64 - FIXED_OFFSET as i64
}

#[inline(always)]
fn floor_i64(v: f64) -> i64 {
    (v + FLOOR_OFFSET) as i64 - FLOOR_OFFSET as i64
}

/// `max` of two belief values (0.0 or 1.0, never NaN): `f32::max` without its NaN handling,
/// which costs a third of the pooled view's inner loop.
#[inline(always)]
fn max01(a: f32, b: f32) -> f32 {
    if b > a { b } else { a }
}

/// Coverage layer value of an age (0–255): `age / 255`, rounded once.
#[inline(always)]
fn coverage(age: u32) -> f32 {
    age as i32 as f32 / MAX_AGE as f32
}

/// Renders image observations from a belief map. Holds the per-step float planes.
#[derive(Debug, Clone)]
pub struct Renderer {
    size: usize,
    scales: Vec<usize>,
    height: usize,
    width: usize,
    /// Belief and coverage per cell, row-major, as of the last [`Renderer::prepare`].
    belief: Vec<f32>,
    cover: Vec<f32>,
    /// Whether the rotated views are sampled with AVX2 gathers (8 pixels at a time, the same
    /// values in the same order as the scalar loop).
    simd: bool,
}

impl Renderer {
    /// A renderer for `cfg` over a `height × width` grid.
    pub fn new(cfg: &ObservationConfig, height: usize, width: usize) -> Self {
        let cells = height * width;
        Self {
            size: cfg.size,
            scales: cfg.scales.clone(),
            height,
            width,
            belief: vec![OFF_MAP[0]; cells],
            cover: vec![OFF_MAP[1]; cells],
            simd: simd::available(),
        }
    }

    /// The same renderer with the AVX2 sampling on or off (off: the portable scalar loop; on
    /// where the CPU lacks AVX2 changes nothing). For tests that compare the two.
    pub fn with_simd(mut self, on: bool) -> Self {
        self.simd = on && simd::available();
        self
    }

    /// Converts the belief and coverage to floats; call once per step before [`Self::render`].
    pub fn prepare(&mut self, map: &BeliefMap) {
        self.prepare_from(&map.cells());
        // The `bayes` rule (SPEC §10): the belief layer is max(0, L) / log 99.
        if let Some(l) = map.log_odds() {
            for (b, &l) in self.belief.iter_mut().zip(l) {
                *b = l.max(0.0) / LOG_ODDS_MAX;
            }
        }
    }

    /// [`Self::prepare`] from cells held as [`SeenCells`] (the replay memory's rebuilt frames).
    pub fn prepare_from(&mut self, cells: &SeenCells) {
        assert_eq!(cells.belief.len(), self.belief.len(), "Renderer::prepare_from: the map has another size");
        if self.simd {
            // SAFETY: `simd` is set only where the CPU has AVX2.
            unsafe { simd::convert(cells, &mut self.belief, &mut self.cover) }
        } else {
            convert(cells, &mut self.belief, &mut self.cover)
        }
    }

    /// Writes the image of a UAV at `pose` into `out` (`2 · scales · size²` floats, layer-major)
    /// from the planes of the last [`Self::prepare`].
    pub fn render(&self, kind: UavKind, pose: &Pose, out: &mut [f32]) {
        let n2 = self.size * self.size;
        debug_assert_eq!(out.len(), 2 * self.scales.len() * n2);
        for (v, &k) in self.scales.iter().enumerate() {
            let (belief, cover) = out[2 * v * n2..2 * (v + 1) * n2].split_at_mut(n2);
            match (kind, k) {
                (UavKind::MultiCopter, 1) => self.render_axis_aligned(pose, belief, cover),
                _ => self.render_rotated(kind, pose, k, belief, cover),
            }
        }
    }

    /// Multi-copter at full resolution: each image row is a run of one grid row.
    fn render_axis_aligned(&self, pose: &Pose, belief: &mut [f32], cover: &mut [f32]) {
        let (n, h) = (self.size, (self.size / 2) as i64);
        let (i_uav, j_uav) = (floor_i64(pose.x), floor_i64(pose.y));
        let j_first = j_uav - h;
        for r in 0..n {
            let i = i_uav + h - r as i64;
            let (brow, crow) = (&mut belief[r * n..(r + 1) * n], &mut cover[r * n..(r + 1) * n]);
            brow.fill(OFF_MAP[0]);
            crow.fill(OFF_MAP[1]);
            if i < 0 || i >= self.height as i64 {
                continue;
            }
            // Columns c with 0 ≤ j_first + c < width.
            let c_lo = (-j_first).clamp(0, n as i64) as usize;
            let c_hi = (self.width as i64 - j_first).clamp(0, n as i64) as usize;
            if c_lo >= c_hi {
                continue;
            }
            let first = i as usize * self.width + (j_first + c_lo as i64) as usize;
            let len = c_hi - c_lo;
            brow[c_lo..c_hi].copy_from_slice(&self.belief[first..first + len]);
            crow[c_lo..c_hi].copy_from_slice(&self.cover[first..first + len]);
        }
    }

    /// Any frame and scale: nearest-neighbour sampling of the rotated window, pooled `k × k`.
    fn render_rotated(&self, kind: UavKind, pose: &Pose, k: usize, belief: &mut [f32], cover: &mut [f32]) {
        let (fx, fy, sx, sy) = match kind {
            UavKind::FixedWing => {
                let (s, c) = pose.psi.sin_cos();
                (c, s, -s, c)
            }
            UavKind::MultiCopter => (1.0, 0.0, 0.0, 1.0),
        };
        let n = self.size;
        let h = ((n / 2) * k) as f64;
        // Along a row of samples the point moves by `s` per sample. It is stepped in 32.32
        // fixed point from the row's first point (computed in f64), which makes `floor` a shift;
        // the drift over a row is below 1e-7 cells.
        let (dx, dy) = (to_fixed(sx), to_fixed(sy));
        belief.fill(0.0);
        cover.fill(0.0);
        // The pixels the AVX2 kernel takes, 8 at a time; the scalar loop does the rest. Its
        // gathers pay only in the pooled views (k ≥ 4 samples per pixel and sample row):
        // measured with `examples/render_profile`.
        let wide = if self.simd && k >= simd::MIN_SAMPLES { n / simd::LANES * simd::LANES } else { 0 };
        // Sample row `rr` of the `n·k`-wide window feeds pixel row `rr / k`; each pixel takes
        // its k × k samples row by row, left to right (the order of the coverage sum).
        for (pr, (brow, crow)) in belief.chunks_exact_mut(n).zip(cover.chunks_exact_mut(n)).enumerate() {
            for sub in 0..k {
                let a = h - (pr * k + sub) as f64;
                let (ox, oy) = (pose.x + a * fx, pose.y + a * fy);
                let (qx, qy) = (to_fixed(ox - h * sx), to_fixed(oy - h * sy));
                if wide > 0 {
                    // SAFETY: `simd` is set only where the CPU has AVX2.
                    unsafe { simd::sample_row(self, (qx, qy), (dx, dy), k, &mut brow[..wide], &mut crow[..wide]) };
                }
                // The first sample of pixel `wide`: `wide · k` steps along the row.
                let skip = (wide * k) as i64;
                self.sample_row(
                    ((qx + skip * dx), (qy + skip * dy)),
                    (dx, dy),
                    k,
                    &mut brow[wide..],
                    &mut crow[wide..],
                );
            }
        }
        if k > 1 {
            let inv = 1.0 / (k * k) as f32;
            for v in cover.iter_mut() {
                *v *= inv;
            }
        }
    }

    /// Accumulates one row of `brow.len() · k` samples from the fixed-point point `q` in steps
    /// of `d` into the pixel row: belief by max, coverage by sum.
    #[inline(always)]
    fn sample_row(&self, q: (i64, i64), d: (i64, i64), k: usize, brow: &mut [f32], crow: &mut [f32]) {
        if brow.is_empty() {
            return;
        }
        let ((mut qx, mut qy), (dx, dy)) = (q, d);
        let last = (brow.len() * k - 1) as i64;
        // The samples lie on a segment, so the row is inside the map when both ends are: then
        // no sample needs the off-map test.
        let inside = |q: i64, d: i64, lim: usize| {
            let (a, b) = (q >> 32, (q + last * d) >> 32);
            (a as u64) < lim as u64 && (b as u64) < lim as u64
        };
        let w = self.width;
        let cell = |c: usize| [self.belief[c], self.cover[c]];
        if inside(qx, dx, self.height) && inside(qy, dy, w) {
            for (b, c) in brow.iter_mut().zip(crow.iter_mut()) {
                let (mut bm, mut cs) = (*b, *c);
                for _ in 0..k {
                    let g = cell((qx >> 32) as usize * w + (qy >> 32) as usize);
                    bm = max01(bm, g[0]);
                    cs += g[1];
                    qx += dx;
                    qy += dy;
                }
                (*b, *c) = (bm, cs);
            }
        } else {
            for (b, c) in brow.iter_mut().zip(crow.iter_mut()) {
                let (mut bm, mut cs) = (*b, *c);
                for _ in 0..k {
                    let (i, j) = (qx >> 32, qy >> 32);
                    let g = if (i as u64) < self.height as u64 && (j as u64) < w as u64 {
                        cell(i as usize * w + j as usize)
                    } else {
                        OFF_MAP
                    };
                    bm = max01(bm, g[0]);
                    cs += g[1];
                    qx += dx;
                    qy += dy;
                }
                (*b, *c) = (bm, cs);
            }
        }
    }
}

/// The float planes of `cells` (the same operations whatever the instruction set: the
/// conversions and the division are exact or correctly rounded).
#[inline(always)]
fn convert(cells: &SeenCells, belief: &mut [f32], cover: &mut [f32]) {
    for (b, &v) in belief.iter_mut().zip(cells.belief) {
        *b = v as f32;
    }
    for (c, &seen) in cover.iter_mut().zip(cells.seen) {
        *c = coverage((cells.now.wrapping_sub(seen) as u32).min(MAX_AGE));
    }
}

/// The rotated views' sampling with AVX2 gathers: the 8 lanes are 8 adjacent pixels of a pixel
/// row, and lane `l` walks its pixel's `k` samples of the sample row in order, so every pixel
/// takes the same cells in the same order as in [`Renderer::sample_row`] and the image is the
/// same bit for bit (`max_ps(g, b)` is `if g > b { g } else { b }`; the adds are the same adds).
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{OFF_MAP, Renderer};
    use std::arch::x86_64::*;

    /// Pixels per call of the kernel.
    pub const LANES: usize = 8;
    /// The fewest samples per pixel and sample row for which the kernel is used.
    pub const MIN_SAMPLES: usize = 4;

    pub fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2")
    }

    /// [`super::convert`] compiled for AVX2 (eight cells per instruction).
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    #[target_feature(enable = "avx2")]
    pub unsafe fn convert(cells: &super::SeenCells, belief: &mut [f32], cover: &mut [f32]) {
        super::convert(cells, belief, cover)
    }

    /// The high 32 bits (the integer part, `floor`) of eight 32.32 fixed-point values held as
    /// two vectors of four `i64`, in lane order.
    #[inline(always)]
    fn hi32(a: __m256i, b: __m256i) -> __m256i {
        // SAFETY: register-only AVX2 operations (`sample_row` enables AVX2).
        unsafe {
            let s = _mm256_shuffle_ps::<0b11_01_11_01>(_mm256_castsi256_ps(a), _mm256_castsi256_ps(b));
            _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_castps_si256(s))
        }
    }

    /// [`Renderer::sample_row`] for `brow.len()` pixels, a multiple of [`LANES`].
    ///
    /// # Safety
    /// The CPU must have AVX2 ([`available`]).
    #[target_feature(enable = "avx2")]
    pub unsafe fn sample_row(r: &Renderer, q: (i64, i64), d: (i64, i64), k: usize, brow: &mut [f32], crow: &mut [f32]) {
        debug_assert!(brow.len().is_multiple_of(LANES) && brow.len() == crow.len());
        let ((qx, qy), (dx, dy)) = (q, d);
        let (h, w) = (_mm256_set1_epi32(r.height as i32), _mm256_set1_epi32(r.width as i32));
        let minus1 = _mm256_set1_epi32(-1);
        let (off_b, off_c) = (_mm256_set1_ps(OFF_MAP[0]), _mm256_set1_ps(OFF_MAP[1]));
        let (dxv, dyv) = (_mm256_set1_epi64x(dx), _mm256_set1_epi64x(dy));
        let (bp, cp) = (r.belief.as_ptr(), r.cover.as_ptr());
        for (g, (bc, cc)) in brow.chunks_exact_mut(LANES).zip(crow.chunks_exact_mut(LANES)).enumerate() {
            // Lane l starts at sample (8g + l)·k of the row.
            let s0 = (g * LANES * k) as i64;
            let at = |l: i64| (qx + (s0 + l * k as i64) * dx, qy + (s0 + l * k as i64) * dy);
            let p: [(i64, i64); LANES] = std::array::from_fn(|l| at(l as i64));
            let mut x =
                [_mm256_set_epi64x(p[3].0, p[2].0, p[1].0, p[0].0), _mm256_set_epi64x(p[7].0, p[6].0, p[5].0, p[4].0)];
            let mut y =
                [_mm256_set_epi64x(p[3].1, p[2].1, p[1].1, p[0].1), _mm256_set_epi64x(p[7].1, p[6].1, p[5].1, p[4].1)];
            // SAFETY: the chunks hold 8 floats each; unaligned loads and stores.
            let (mut bm, mut cs) = unsafe { (_mm256_loadu_ps(bc.as_ptr()), _mm256_loadu_ps(cc.as_ptr())) };
            for _ in 0..k {
                let (i, j) = (hi32(x[0], x[1]), hi32(y[0], y[1]));
                // 0 ≤ i < height and 0 ≤ j < width.
                let inside = _mm256_and_si256(
                    _mm256_and_si256(_mm256_cmpgt_epi32(i, minus1), _mm256_cmpgt_epi32(h, i)),
                    _mm256_and_si256(_mm256_cmpgt_epi32(j, minus1), _mm256_cmpgt_epi32(w, j)),
                );
                let c = _mm256_add_epi32(_mm256_mullo_epi32(i, w), j);
                let m = _mm256_castsi256_ps(inside);
                // SAFETY: only lanes whose cell lies inside the map (so inside the planes) are
                // read; the others take the off-map value.
                let (gb, gc) = unsafe {
                    (_mm256_mask_i32gather_ps::<4>(off_b, bp, c, m), _mm256_mask_i32gather_ps::<4>(off_c, cp, c, m))
                };
                bm = _mm256_max_ps(gb, bm);
                cs = _mm256_add_ps(cs, gc);
                x = [_mm256_add_epi64(x[0], dxv), _mm256_add_epi64(x[1], dxv)];
                y = [_mm256_add_epi64(y[0], dyv), _mm256_add_epi64(y[1], dyv)];
            }
            // SAFETY: as the loads.
            unsafe {
                _mm256_storeu_ps(bc.as_mut_ptr(), bm);
                _mm256_storeu_ps(cc.as_mut_ptr(), cs);
            }
        }
    }
}

/// No AVX2 off x86-64: the scalar loop renders everything.
#[cfg(not(target_arch = "x86_64"))]
mod simd {
    pub const LANES: usize = 8;
    pub const MIN_SAMPLES: usize = 4;

    pub fn available() -> bool {
        false
    }

    pub unsafe fn sample_row(
        _: &super::Renderer,
        _: (i64, i64),
        _: (i64, i64),
        _: usize,
        _: &mut [f32],
        _: &mut [f32],
    ) {
        unreachable!("simd is never on without AVX2")
    }

    pub unsafe fn convert(_: &super::SeenCells, _: &mut [f32], _: &mut [f32]) {
        unreachable!("simd is never on without AVX2")
    }
}

/// Writes the vector observation of UAV `agent` into `out` ([`vector_len`] floats).
pub fn write_vector(kind: UavKind, poses: &[Pose], last_actions: &[i32], agent: usize, out: &mut [f32]) {
    let me = &poses[agent];
    let mut o = 0;
    match kind {
        UavKind::MultiCopter => {
            out[0] = me.x as f32;
            out[1] = me.y as f32;
            o = 2;
        }
        UavKind::FixedWing => {
            out[0] = me.phi as f32;
            o += 1;
        }
    }
    for (j, other) in poses.iter().enumerate() {
        if j == agent {
            continue;
        }
        let (dx, dy) = (other.x - me.x, other.y - me.y);
        let d = dx.hypot(dy);
        let v = match kind {
            UavKind::MultiCopter => [dx, dy, d, last_actions[j] as f64],
            UavKind::FixedWing => [d, wrap_angle(dy.atan2(dx) - me.psi), wrap_angle(other.psi - me.psi), other.phi],
        };
        for (slot, x) in out[o..o + 4].iter_mut().zip(v) {
            *slot = x as f32;
        }
        o += 4;
    }
}

/// Zeroes the teammate blocks of a vector written by [`write_vector`] whose flag in `present`
/// (one per other UAV, in index order) is false (SPEC §8: a UAV knows nothing of a teammate it
/// does not reach).
pub fn hide_unreachable(kind: UavKind, present: &[bool], out: &mut [f32]) {
    let own = vector_len(kind, 1);
    for (block, _) in out[own..].chunks_exact_mut(4).zip(present).filter(|(_, p)| !**p) {
        block.fill(0.0);
    }
}

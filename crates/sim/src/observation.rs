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
//!
//! Rendering is the hot path of training: the team's belief and coverage are turned into a
//! float grid once per step ([`Renderer::prepare`]), then every UAV's image is sampled from it
//! into a caller-provided buffer, with no allocation.

use crate::belief::{BeliefMap, MAX_AGE};
use crate::config::ObservationConfig;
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

/// Coverage layer value of each age, `age / 255` rounded once.
fn coverage_lut() -> [f32; MAX_AGE as usize + 1] {
    std::array::from_fn(|a| a as f32 / MAX_AGE as f32)
}

/// Where a [`Renderer`] reads the cells it samples: each in-map cell's `[belief, coverage]`,
/// by row-major index. The environment reads its per-step float grid ([`Renderer::prepare`]);
/// the replay memory reads a rebuilt frame directly ([`SeenCells`]), which saves converting
/// the whole grid for the few hundred to few thousand cells one observation samples.
pub trait CellSource {
    /// `[belief, coverage]` of the in-map cell `c` (row-major).
    fn cell(&self, c: usize) -> [f32; 2];
}

/// The renderer's own float grid, as of the last [`Renderer::prepare`].
struct Grid<'a>(&'a [[f32; 2]]);

impl CellSource for Grid<'_> {
    #[inline(always)]
    fn cell(&self, c: usize) -> [f32; 2] {
        self.0[c]
    }
}

/// A belief map held as belief bits and the step of each cell's last measurement (how
/// [`BeliefMap`] and the replay memory's rebuilt frames hold it), read without conversion:
/// coverage = `min(now − seen, 255) / 255`, exactly the value [`Renderer::prepare`] writes.
#[derive(Debug, Clone)]
pub struct SeenCells<'a> {
    belief: &'a [u8],
    seen: &'a [i32],
    now: i32,
    lut: [f32; MAX_AGE as usize + 1],
}

impl<'a> SeenCells<'a> {
    /// Cells with belief `belief` (0/1) last measured at steps `seen` (row-major, equal
    /// lengths; a never-measured cell has a `seen` at least 255 steps before `now`), at `now`.
    pub fn new(belief: &'a [u8], seen: &'a [i32], now: i32) -> Self {
        assert_eq!(belief.len(), seen.len(), "SeenCells: belief and seen have different lengths");
        Self { belief, seen, now, lut: coverage_lut() }
    }
}

impl SeenCells<'_> {
    /// Steps since cell `c` was last measured, capped at [`MAX_AGE`] (as `BeliefMap::age`: a
    /// corrupt future step wraps to a large age and is capped).
    #[inline(always)]
    pub fn age(&self, c: usize) -> u32 {
        (self.now.wrapping_sub(self.seen[c]) as u32).min(MAX_AGE)
    }
}

impl CellSource for SeenCells<'_> {
    #[inline(always)]
    fn cell(&self, c: usize) -> [f32; 2] {
        [self.belief[c] as f32, self.lut[self.age(c) as usize]]
    }
}

/// Renders image observations from a belief map. Holds the per-step float grid.
#[derive(Debug, Clone)]
pub struct Renderer {
    size: usize,
    scales: Vec<usize>,
    height: usize,
    width: usize,
    /// `[belief, coverage]` per cell, row-major, as of the last [`Renderer::prepare`].
    grid: Vec<[f32; 2]>,
}

impl Renderer {
    /// A renderer for `cfg` over a `height × width` grid.
    pub fn new(cfg: &ObservationConfig, height: usize, width: usize) -> Self {
        Self { size: cfg.size, scales: cfg.scales.clone(), height, width, grid: vec![OFF_MAP; height * width] }
    }

    /// Converts the belief and coverage to floats; call once per step before [`Self::render`].
    pub fn prepare(&mut self, map: &BeliefMap) {
        let lut = coverage_lut();
        for (c, g) in self.grid.iter_mut().enumerate() {
            *g = [map.belief()[c] as f32, lut[map.age(c) as usize]];
        }
    }

    /// Writes the image of a UAV at `pose` into `out` (`2 · scales · size²` floats, layer-major)
    /// from the grid of the last [`Self::prepare`].
    pub fn render(&self, kind: UavKind, pose: &Pose, out: &mut [f32]) {
        self.render_from(&Grid(&self.grid), kind, pose, out);
    }

    /// [`Self::render`] reading the cells from `cells` (a `height × width` map) instead of
    /// the prepared grid; the same image, bit for bit, as from a grid prepared from them.
    pub fn render_from(&self, cells: &impl CellSource, kind: UavKind, pose: &Pose, out: &mut [f32]) {
        let n2 = self.size * self.size;
        debug_assert_eq!(out.len(), 2 * self.scales.len() * n2);
        for (v, &k) in self.scales.iter().enumerate() {
            let (belief, cover) = out[2 * v * n2..2 * (v + 1) * n2].split_at_mut(n2);
            match (kind, k) {
                (UavKind::MultiCopter, 1) => self.render_axis_aligned(cells, pose, belief, cover),
                _ => self.render_rotated(cells, kind, pose, k, belief, cover),
            }
        }
    }

    /// Multi-copter at full resolution: each image row is a run of one grid row.
    fn render_axis_aligned(&self, cells: &impl CellSource, pose: &Pose, belief: &mut [f32], cover: &mut [f32]) {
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
            for (c, (b, cv)) in brow[c_lo..c_hi].iter_mut().zip(&mut crow[c_lo..c_hi]).enumerate() {
                [*b, *cv] = cells.cell(first + c);
            }
        }
    }

    /// Any frame and scale: nearest-neighbour sampling of the rotated window, pooled `k × k`.
    fn render_rotated(&self, cells: &impl CellSource, kind: UavKind, pose: &Pose, k: usize, belief: &mut [f32], cover: &mut [f32]) {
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
        // Sample row `rr` of the `n·k`-wide window feeds pixel row `rr / k`; each pixel takes
        // its k × k samples row by row, left to right (the order of the coverage sum).
        for (pr, (brow, crow)) in belief.chunks_exact_mut(n).zip(cover.chunks_exact_mut(n)).enumerate() {
            for sub in 0..k {
                let a = h - (pr * k + sub) as f64;
                let (ox, oy) = (pose.x + a * fx, pose.y + a * fy);
                let (qx, qy) = (to_fixed(ox - h * sx), to_fixed(oy - h * sy));
                self.sample_row(cells, (qx, qy), (dx, dy), k, brow, crow);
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
    fn sample_row(&self, cells: &impl CellSource, q: (i64, i64), d: (i64, i64), k: usize, brow: &mut [f32], crow: &mut [f32]) {
        let ((mut qx, mut qy), (dx, dy)) = (q, d);
        let last = (brow.len() * k - 1) as i64;
        // The samples lie on a segment, so the row is inside the map when both ends are: then
        // no sample needs the off-map test.
        let inside = |q: i64, d: i64, lim: usize| {
            let (a, b) = (q >> 32, (q + last * d) >> 32);
            (a as u64) < lim as u64 && (b as u64) < lim as u64
        };
        let w = self.width;
        if inside(qx, dx, self.height) && inside(qy, dy, w) {
            for (b, c) in brow.iter_mut().zip(crow.iter_mut()) {
                let (mut bm, mut cs) = (*b, *c);
                for _ in 0..k {
                    let g = cells.cell((qx >> 32) as usize * w + (qy >> 32) as usize);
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
                        cells.cell(i as usize * w + j as usize)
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
            UavKind::FixedWing => {
                [d, wrap_angle(dy.atan2(dx) - me.psi), wrap_angle(other.psi - me.psi), other.phi]
            }
        };
        for (slot, x) in out[o..o + 4].iter_mut().zip(v) {
            *slot = x as f32;
        }
        o += 4;
    }
}

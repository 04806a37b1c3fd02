//! The stochastic grid wildfire with wind: paper Algorithm 1 and eqs. (1)–(2), SPEC §1.
//!
//! Each cell holds its remaining fuel `f` and whether it is burning `b`. One [`Fire::step`]
//! updates every cell synchronously from the previous state: a burning cell with fuel consumes
//! one unit, a burning cell without fuel goes out (for good, since it has no fuel left), and a
//! non-burning cell with fuel ignites with probability
//! `P = 1 − Π (1 − clamp(κ/‖d‖² + κ (w·d)/‖d‖², 0, 1))` over its burning neighbours at
//! `0 < ‖d‖ < d_max`, `d` pointing from the burning cell to the candidate (fire spreads downwind).
//!
//! The per-neighbour factor depends only on the offset `d` and the wind, so it is computed once
//! per wind ([`Fire::kernel`], rebuilt by [`Fire::set_wind`] when the wind changes, SPEC §10);
//! a step costs one pass over the burning cells times 20 offsets plus one pass over the cells
//! near the fire.
//!
//! The layout of SPEC §10 ([`crate::layout`]) adds initial blocks, fire breaks (fuel 0) and a κ
//! per cell. With a κ per cell the factor of a burning neighbour uses the **candidate's** κ (the
//! cell that is to catch fire: how readily its fuel ignites), `1 − clamp(κ_c/‖d‖² +
//! κ_c (w·d)/‖d‖², 0, 1)`; that path ([`Fire::step`] with a κ field) computes the factors per
//! candidate and leaves the uniform-κ path's code as it was.
//!
//! Random numbers are drawn in a fixed order (fuel row-major, wind speed, wind direction, then
//! per step one uniform per candidate cell with `P > 0`, row-major), so a seed fixes the fire.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::layout::Layout;

mod config;
pub use config::FireConfig;

/// One of the four cardinal wind directions: where the wind blows *to*.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Cardinal {
    /// Towards +i (axis 0).
    North,
    /// Towards +j (axis 1).
    East,
    /// Towards −i.
    South,
    /// Towards −j.
    West,
}

impl Cardinal {
    /// All four, in the order a uniform index selects them.
    pub const ALL: [Cardinal; 4] = [Cardinal::North, Cardinal::East, Cardinal::South, Cardinal::West];

    /// Unit vector `(i, j)`.
    pub fn unit(self) -> (f64, f64) {
        match self {
            Cardinal::North => (1.0, 0.0),
            Cardinal::East => (0.0, 1.0),
            Cardinal::South => (-1.0, 0.0),
            Cardinal::West => (0.0, -1.0),
        }
    }
}

/// The wind of an episode (of a stretch of it, when the wind changes: SPEC §10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wind {
    /// Speed, uniform in `[0, w_max]`.
    pub speed: f64,
    /// Direction the wind blows to.
    pub direction: Cardinal,
}

impl Wind {
    /// The wind vector `w = speed · unit(direction)` in `(i, j)`.
    pub fn vector(&self) -> (f64, f64) {
        let (a, b) = self.direction.unit();
        (self.speed * a, self.speed * b)
    }
}

/// One neighbour offset `d = candidate − burning` and the probability `1 − P_nmkl` that a burning
/// cell at `−d` does *not* ignite the candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KernelEntry {
    /// Offset along axis 0.
    pub di: i32,
    /// Offset along axis 1.
    pub dj: i32,
    /// `1 − clamp(κ/‖d‖² + κ (w·d)/‖d‖², 0, 1)`.
    pub survive: f64,
}

/// The neighbour offsets `0 < ‖d‖ < d_max` in row-major order, with their non-ignition factor.
pub fn kernel(kappa: f64, d_max: f64, wind: (f64, f64)) -> Vec<KernelEntry> {
    let r = d_max.ceil() as i32;
    let mut k = Vec::new();
    for di in -r..=r {
        for dj in -r..=r {
            let d2 = (di * di + dj * dj) as f64;
            if d2 == 0.0 || d2.sqrt() >= d_max {
                continue;
            }
            let dot = wind.0 * di as f64 + wind.1 * dj as f64;
            let p = (kappa / d2 + kappa * dot / d2).clamp(0.0, 1.0);
            k.push(KernelEntry { di, dj, survive: 1.0 - p });
        }
    }
    k
}

/// The fire's state on the grid and the episode's constants.
#[derive(Debug, Clone)]
pub struct Fire {
    height: usize,
    width: usize,
    /// Remaining fuel, row-major (`i * width + j`).
    fuel: Vec<u8>,
    /// 1 while burning, row-major.
    burning: Vec<u8>,
    wind: Wind,
    kernel: Vec<KernelEntry>,
    /// Reach of the kernel along each axis.
    reach: usize,
    /// Non-ignition factor of a burning cell at `(i + a − reach, j + b − reach)` for the candidate
    /// `(i, j)`, at `a · (2 reach + 1) + b`; 1.0 where the kernel has no entry.
    window: Vec<f64>,
    /// 64-bit words per grid row in the bit masks. Column `j` is bit `j + reach`, so that the
    /// `2 reach + 1` columns around any cell are one shift of two words away.
    words: usize,
    /// Bit mask of the candidates: cells not burning with fuel left.
    candidates: Vec<u64>,
    /// Bit mask of the burning cells.
    mask: Vec<u64>,
    /// Scratch: OR of the burning masks of the rows within reach of one row.
    rows_or: Vec<u64>,
    /// Scratch: bit mask of one row's cells within reach of a burning cell.
    near: Vec<u64>,
    /// Burning cells, row-major order.
    burning_list: Vec<u32>,
    /// Cells that ignited in the last step.
    ignited: Vec<u32>,
    /// Cells that went out in the last step.
    extinguished: Vec<u32>,
    steps: usize,
    /// κ and d_max, to rebuild the kernel when the wind changes.
    kappa: f64,
    d_max: f64,
    /// κ per cell, row-major; empty where κ is uniform (the paper), which takes the fast path.
    kappa_field: Vec<f64>,
    /// With a κ field: the ignition probability per unit of κ, `(1 + w·d)/‖d‖²`, of the burning
    /// cell at each slot of `window`; 0 where the kernel has no entry (a factor of exactly 1).
    per_kappa: Vec<f64>,
}

impl Fire {
    /// A new fire in the paper's layout: fuel and wind drawn from `rng`, the centred initial
    /// block burning. The keys of SPEC §10 are not read here: [`crate::timeline::FireTimeline::simulate`]
    /// applies them (by hand: [`Fire::with_layout`] with [`Layout::draw`], and [`Fire::set_wind`]).
    /// The config must have passed [`crate::EnvConfig::validate`].
    pub fn new(cfg: &FireConfig, rng: &mut impl rand::Rng) -> Self {
        Self::with_layout(cfg, &Layout::paper(cfg), rng)
    }

    /// A new fire in `layout` (one of this config's grid, as [`Layout::draw`] makes it): fuel and
    /// wind drawn from `rng` (the same draws whatever the layout), the fuel of the break cells
    /// set to 0, the layout's blocks burning.
    pub fn with_layout(cfg: &FireConfig, layout: &Layout, rng: &mut impl rand::Rng) -> Self {
        let (h, w) = (cfg.height, cfg.width);
        let mut fuel = draw_fuel(h * w, cfg.fuel_min, cfg.fuel_max, rng);
        let speed = rng.random::<f64>() * cfg.wind_max;
        let direction = Cardinal::ALL[rng.random_range(0..4usize)];
        let wind = Wind { speed: cfg.wind_speed.unwrap_or(speed), direction: cfg.wind_direction.unwrap_or(direction) };
        if let Some(breaks) = &layout.breaks {
            for (f, _) in fuel.iter_mut().zip(breaks).filter(|(_, b)| **b) {
                *f = 0;
            }
        }
        let mut burning = vec![0u8; h * w];
        let s = cfg.initial_fire_size;
        for &(i0, j0) in &layout.blocks {
            for i in i0..i0 + s {
                burning[i * w + j0..i * w + j0 + s].fill(1);
            }
        }
        let kernel = kernel(cfg.kappa, cfg.d_max, wind.vector());
        // The offsets do not depend on the wind, so neither does the reach.
        let reach = kernel.iter().map(|e| e.di.unsigned_abs().max(e.dj.unsigned_abs())).max().unwrap_or(0) as usize;
        let window = window(&kernel, reach, |e| e.survive, 1.0);
        let words = (w + 2 * reach).div_ceil(64) + 1;
        let kappa_field = layout.kappa.clone().unwrap_or_default();
        let per_kappa = if kappa_field.is_empty() { Vec::new() } else { per_kappa(&kernel, reach, wind) };
        let mut fire = Self {
            height: h,
            width: w,
            fuel,
            burning,
            wind,
            kernel,
            reach,
            window,
            words,
            candidates: vec![0; h * words],
            mask: vec![0; h * words],
            rows_or: vec![0; words],
            near: vec![0; words],
            burning_list: Vec::new(),
            ignited: Vec::new(),
            extinguished: Vec::new(),
            steps: 0,
            kappa: cfg.kappa,
            d_max: cfg.d_max,
            kappa_field,
            per_kappa,
        };
        for c in 0..h * w {
            if fire.burning[c] != 0 {
                fire.burning_list.push(c as u32);
                let (word, bit) = fire.bit(c);
                fire.mask[word] |= bit;
            } else if fire.fuel[c] > 0 {
                let (word, bit) = fire.bit(c);
                fire.candidates[word] |= bit;
            }
        }
        fire
    }

    /// Word index and bit of cell `c` in the row bit masks.
    #[inline]
    fn bit(&self, c: usize) -> (usize, u64) {
        let (i, j) = (c / self.width, c % self.width + self.reach);
        (i * self.words + j / 64, 1u64 << (j % 64))
    }

    /// Grid extent along axis 0.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Grid extent along axis 1.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The wind now.
    pub fn wind(&self) -> Wind {
        self.wind
    }

    /// Changes the wind from the next step on (SPEC §10, `fire.wind_change`): the kernel and its
    /// window are rebuilt.
    pub fn set_wind(&mut self, wind: Wind) {
        if wind == self.wind {
            return;
        }
        self.wind = wind;
        self.kernel = kernel(self.kappa, self.d_max, wind.vector());
        self.window = window(&self.kernel, self.reach, |e| e.survive, 1.0);
        if !self.kappa_field.is_empty() {
            self.per_kappa = per_kappa(&self.kernel, self.reach, wind);
        }
    }

    /// κ per cell, row-major, if it varies (SPEC §10, `fire.kappa_variation`).
    pub fn kappa_field(&self) -> Option<&[f64]> {
        (!self.kappa_field.is_empty()).then_some(&self.kappa_field[..])
    }

    /// Remaining fuel per cell, row-major.
    pub fn fuel(&self) -> &[u8] {
        &self.fuel
    }

    /// 1 where burning, row-major.
    pub fn burning(&self) -> &[u8] {
        &self.burning
    }

    /// Number of burning cells.
    pub fn burning_count(&self) -> usize {
        self.burning_list.len()
    }

    /// The burning cells, row-major.
    pub fn burning_cells(&self) -> &[u32] {
        &self.burning_list
    }

    /// Fire steps taken so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The neighbour offsets and their non-ignition factors for the current wind (for κ itself:
    /// with a κ field, a candidate's factors use its own κ).
    pub fn kernel(&self) -> &[KernelEntry] {
        &self.kernel
    }

    /// `Π (1 − P_nmkl)` over the burning neighbours of candidate `(i, j)` (rows `k0..=k1` hold
    /// them), multiplied in row-major order of the neighbours, the order of the product in
    /// eq. (1).
    #[inline]
    fn survive_at(&self, i: usize, j: usize, k0: usize, k1: usize) -> f64 {
        let (r, words) = (self.reach, self.words);
        let side = 2 * r + 1;
        let span = (1u64 << side) - 1;
        // Columns j − r ..= j + r of a mask row are its bits j ..= j + 2r.
        let (jw, js) = (j / 64, j % 64);
        let window_of = |k: usize| {
            let base = k * words + jw;
            ((((self.mask[base] as u128) | ((self.mask[base + 1] as u128) << 64)) >> js) as u64) & span
        };
        let mut survive = 1.0;
        if side * side <= 64 {
            // All neighbours as one pattern, bit `(k − i + r) · side + (l − j + r)` for (k, l):
            // its set bits in increasing order are the neighbours in row-major order.
            let mut pattern = 0u64;
            for k in k0..=k1 {
                pattern |= window_of(k) << ((k + r - i) * side);
            }
            while pattern != 0 {
                survive *= self.window[pattern.trailing_zeros() as usize];
                pattern &= pattern - 1;
            }
        } else {
            for k in k0..=k1 {
                let factors = &self.window[(k + r - i) * side..(k + r - i + 1) * side];
                let mut win = window_of(k);
                while win != 0 {
                    survive *= factors[win.trailing_zeros() as usize];
                    win &= win - 1;
                }
            }
        }
        survive
    }

    /// [`Fire::survive_at`] with a κ per cell: the factors `1 − clamp(κ_c (1 + w·d)/‖d‖², 0, 1)`
    /// use the candidate's κ_c, one multiplication each (the uniform path's
    /// `κ/‖d‖² + κ (w·d)/‖d‖²` is the same number up to rounding).
    #[inline]
    fn survive_at_field(&self, i: usize, j: usize, k0: usize, k1: usize) -> f64 {
        let (r, words) = (self.reach, self.words);
        let side = 2 * r + 1;
        let span = (1u64 << side) - 1;
        let kc = self.kappa_field[i * self.width + j];
        let (jw, js) = (j / 64, j % 64);
        let mut survive = 1.0;
        for k in k0..=k1 {
            let base = k * words + jw;
            let mut win = ((((self.mask[base] as u128) | ((self.mask[base + 1] as u128) << 64)) >> js) as u64) & span;
            // Set bits in increasing order: the row's neighbours left to right, as eq. (1) orders them.
            while win != 0 {
                let g = self.per_kappa[(k + r - i) * side + win.trailing_zeros() as usize];
                survive *= 1.0 - (kc * g).clamp(0.0, 1.0);
                win &= win - 1;
            }
        }
        survive
    }

    /// One synchronous fire step (Algorithm 1). Returns the cells that ignited and the cells
    /// that went out, each in row-major order.
    ///
    /// Only candidates (not burning, fuel left) within the kernel's reach of a burning cell can
    /// ignite; they are found with row bit masks, and each multiplies the factors of its burning
    /// neighbours in row-major order of those neighbours.
    pub fn step(&mut self, rng: &mut impl rand::Rng) -> (&[u32], &[u32]) {
        self.steps += 1;
        self.ignited.clear();
        self.extinguished.clear();
        let (Some(&first), Some(&last)) = (self.burning_list.first(), self.burning_list.last()) else {
            return (&self.ignited, &self.extinguished);
        };
        // Rows that hold burning cells (the list is row-major).
        let (imin, imax) = (first as usize / self.width, last as usize / self.width);
        // 1. Ignition draws; one monomorphised copy per κ path, so the uniform one is as it was.
        if self.kappa_field.is_empty() {
            self.draw_ignitions(rng, imin, imax, Self::survive_at);
        } else {
            self.draw_ignitions(rng, imin, imax, Self::survive_at_field);
        }
        self.burn_and_ignite();
        (&self.ignited, &self.extinguished)
    }

    /// Ignition draws from the previous state into `ignited`, candidates in row-major order;
    /// `survive_at` gives a candidate's product of non-ignition factors.
    #[inline(always)]
    fn draw_ignitions(
        &mut self,
        rng: &mut impl rand::Rng,
        imin: usize,
        imax: usize,
        survive_at: impl Fn(&Self, usize, usize, usize, usize) -> f64,
    ) {
        let (h, w, r, words) = (self.height, self.width, self.reach, self.words);
        for i in imin.saturating_sub(r)..=(imax + r).min(h - 1) {
            let (k0, k1) = (i.saturating_sub(r).max(imin), (i + r).min(imax));
            self.rows_or.fill(0);
            for k in k0..=k1 {
                for (n, &m) in self.rows_or.iter_mut().zip(&self.mask[k * words..(k + 1) * words]) {
                    *n |= m;
                }
            }
            dilate_row(&self.rows_or, &mut self.near, r);
            for wi in 0..words {
                let mut bits = self.near[wi] & self.candidates[i * words + wi];
                while bits != 0 {
                    // Column of the candidate; its window of columns j − r ..= j + r is bits j ..= j + 2r.
                    let j = wi * 64 + bits.trailing_zeros() as usize - r;
                    bits &= bits - 1;
                    let survive = survive_at(self, i, j, k0, k1);
                    if survive < 1.0 && rng.random::<f64>() < 1.0 - survive {
                        self.ignited.push((i * w + j) as u32);
                    }
                }
            }
        }
    }

    /// Burning cells consume fuel or go out, then the ignitions take effect.
    #[inline(always)]
    fn burn_and_ignite(&mut self) {
        // 2. Burning cells consume fuel or go out; a cell that went out has no fuel, so it is
        //    never a candidate again.
        let mut still = Vec::with_capacity(self.burning_list.len());
        for k in 0..self.burning_list.len() {
            let c = self.burning_list[k] as usize;
            if self.fuel[c] > 0 {
                self.fuel[c] -= 1;
                still.push(c as u32);
            } else {
                self.burning[c] = 0;
                let (word, bit) = self.bit(c);
                self.mask[word] &= !bit;
                self.extinguished.push(c as u32);
            }
        }
        // 3. The ignitions take effect.
        for k in 0..self.ignited.len() {
            let c = self.ignited[k] as usize;
            self.burning[c] = 1;
            let (word, bit) = self.bit(c);
            self.candidates[word] &= !bit;
            self.mask[word] |= bit;
        }
        // The new burning list, kept in row-major order: merge of two sorted lists.
        self.burning_list.clear();
        let (mut a, mut b) = (still.iter().peekable(), self.ignited.iter().peekable());
        while let (Some(&&x), Some(&&y)) = (a.peek(), b.peek()) {
            if x < y {
                self.burning_list.push(x);
                a.next();
            } else {
                self.burning_list.push(y);
                b.next();
            }
        }
        self.burning_list.extend(a);
        self.burning_list.extend(b);
    }
}

/// The `(2 reach + 1)²` window of a kernel: at `a · (2 reach + 1) + b`, `value` of the entry
/// whose burning cell sits at `(a − reach, b − reach)` from the candidate (at `−d`), `empty`
/// where the kernel has none.
fn window<T: Copy>(kernel: &[KernelEntry], reach: usize, value: impl Fn(&KernelEntry) -> T, empty: T) -> Vec<T> {
    let side = 2 * reach + 1;
    let mut window = vec![empty; side * side];
    for e in kernel {
        let (a, b) = ((reach as i32 - e.di) as usize, (reach as i32 - e.dj) as usize);
        window[a * side + b] = value(e);
    }
    window
}

/// The window of `(1 + w·d)/‖d‖²` (ignition probability per unit of κ) for a κ per cell, 0
/// where the kernel has no entry.
fn per_kappa(kernel: &[KernelEntry], reach: usize, wind: Wind) -> Vec<f64> {
    let (wi, wj) = wind.vector();
    let g = |e: &KernelEntry| (1.0 + wi * e.di as f64 + wj * e.dj as f64) / (e.di * e.di + e.dj * e.dj) as f64;
    window(kernel, reach, g, 0.0)
}

/// `cells` fuel values uniform in `lo..=hi`, row-major: each byte of a 64-bit draw gives one
/// value by rejection (a byte below the largest multiple of the range's size is accepted), eight
/// times fewer draws than one per cell.
fn draw_fuel(cells: usize, lo: u8, hi: u8, rng: &mut impl rand::Rng) -> Vec<u8> {
    let n = hi as u32 - lo as u32 + 1;
    if n == 1 {
        return vec![lo; cells];
    }
    let limit = (256 / n) * n;
    let mut fuel = Vec::with_capacity(cells);
    while fuel.len() < cells {
        for b in rng.next_u64().to_le_bytes() {
            if (b as u32) < limit && fuel.len() < cells {
                fuel.push(lo + (b as u32 % n) as u8);
            }
        }
    }
    fuel
}

/// Writes into `out` the bit mask `src` dilated by `r < 64` columns to each side.
#[inline]
fn dilate_row(src: &[u64], out: &mut [u64], r: usize) {
    let n = src.len();
    for wi in 0..n {
        let mut v = src[wi];
        for s in 1..=r {
            v |= src[wi] << s | src[wi] >> s;
            if wi > 0 {
                v |= src[wi - 1] >> (64 - s);
            }
            if wi + 1 < n {
                v |= src[wi + 1] << (64 - s);
            }
        }
        out[wi] = v;
    }
}

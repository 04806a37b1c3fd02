//! The stochastic grid wildfire with wind: paper Algorithm 1 and eqs. (1)–(2), SPEC §1.
//!
//! Each cell holds its remaining fuel `f` and whether it is burning `b`. One [`Fire::step`]
//! updates every cell synchronously from the previous state: a burning cell with fuel consumes
//! one unit, a burning cell without fuel goes out (for good, since it has no fuel left), and a
//! non-burning cell with fuel ignites with probability
//! `P = 1 − Π (1 − clamp(κ/‖d‖² + κ (w·d)/‖d‖², 0, 1))` over its burning neighbours at
//! `0 < ‖d‖ < d_max`, `d` pointing from the burning cell to the candidate (fire spreads downwind).
//!
//! The per-neighbour factor depends only on the offset `d` and the episode's constant wind, so it
//! is computed once per episode ([`Fire::kernel`]); a step costs one pass over the burning cells
//! times 20 offsets plus one pass over the cells near the fire.
//!
//! Random numbers are drawn in a fixed order (fuel row-major, wind speed, wind direction, then
//! per step one uniform per candidate cell with `P > 0`, row-major), so a seed fixes the fire.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::config::FireConfig;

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

/// The wind of one episode.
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
    /// Scratch: product of non-ignition factors per cell.
    survive: Vec<f64>,
    /// Scratch: burning cells of the previous state.
    burning_list: Vec<u32>,
    steps: usize,
}

impl Fire {
    /// A new fire: fuel and wind drawn from `rng`, the centred initial block burning.
    /// The config must have passed [`crate::EnvConfig::validate`].
    pub fn new(cfg: &FireConfig, rng: &mut impl rand::Rng) -> Self {
        let (h, w) = (cfg.height, cfg.width);
        let fuel: Vec<u8> = (0..h * w).map(|_| rng.random_range(cfg.fuel_min..=cfg.fuel_max)).collect();
        let speed = rng.random::<f64>() * cfg.wind_max;
        let direction = Cardinal::ALL[rng.random_range(0..4usize)];
        let wind = Wind { speed, direction };
        let mut burning = vec![0u8; h * w];
        let s = cfg.initial_fire_size;
        let (i0, j0) = (h / 2 - s / 2, w / 2 - s / 2);
        for i in i0..i0 + s {
            for j in j0..j0 + s {
                burning[i * w + j] = 1;
            }
        }
        let kernel = kernel(cfg.kappa, cfg.d_max, wind.vector());
        let reach = kernel.iter().map(|e| e.di.unsigned_abs().max(e.dj.unsigned_abs())).max().unwrap_or(0) as usize;
        Self { height: h, width: w, fuel, burning, wind, kernel, reach, survive: vec![1.0; h * w], burning_list: Vec::new(), steps: 0 }
    }

    /// Grid extent along axis 0.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Grid extent along axis 1.
    pub fn width(&self) -> usize {
        self.width
    }

    /// The episode's wind.
    pub fn wind(&self) -> Wind {
        self.wind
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
        self.burning.iter().map(|&b| b as usize).sum()
    }

    /// Fire steps taken so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The neighbour offsets and their non-ignition factors for this episode's wind.
    pub fn kernel(&self) -> &[KernelEntry] {
        &self.kernel
    }

    /// One synchronous fire step (Algorithm 1).
    pub fn step(&mut self, rng: &mut impl rand::Rng) {
        let (h, w) = (self.height, self.width);
        self.burning_list.clear();
        let (mut imin, mut imax, mut jmin, mut jmax) = (usize::MAX, 0, usize::MAX, 0);
        for (c, &b) in self.burning.iter().enumerate() {
            if b != 0 {
                self.burning_list.push(c as u32);
                let (i, j) = (c / w, c % w);
                imin = imin.min(i);
                imax = imax.max(i);
                jmin = jmin.min(j);
                jmax = jmax.max(j);
            }
        }
        self.steps += 1;
        if self.burning_list.is_empty() {
            return;
        }
        // Cells that a burning cell can reach: the burning bounding box grown by the kernel reach.
        let (i0, i1) = (imin.saturating_sub(self.reach), (imax + self.reach).min(h - 1));
        let (j0, j1) = (jmin.saturating_sub(self.reach), (jmax + self.reach).min(w - 1));
        for i in i0..=i1 {
            self.survive[i * w + j0..=i * w + j1].fill(1.0);
        }
        for &c in &self.burning_list {
            let (k, l) = ((c as usize / w) as i32, (c as usize % w) as i32);
            for e in &self.kernel {
                let (n, m) = (k + e.di, l + e.dj);
                if n >= 0 && m >= 0 && (n as usize) < h && (m as usize) < w {
                    self.survive[n as usize * w + m as usize] *= e.survive;
                }
            }
        }
        // Burning cells consume fuel or go out; both read only the previous state of their own cell.
        for &c in &self.burning_list {
            let c = c as usize;
            if self.fuel[c] > 0 {
                self.fuel[c] -= 1;
            } else {
                self.burning[c] = 0;
            }
        }
        // Ignition of cells that were not burning and have fuel (a cell that went out has none).
        for i in i0..=i1 {
            for c in i * w + j0..=i * w + j1 {
                if self.burning[c] == 0 && self.fuel[c] > 0 && self.survive[c] < 1.0 {
                    let p = 1.0 - self.survive[c];
                    if rng.random::<f64>() < p {
                        self.burning[c] = 1;
                    }
                }
            }
        }
    }
}

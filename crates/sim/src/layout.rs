//! The layout of an episode's fire (SPEC §10, ours): where it starts, the fire breaks and the
//! spatial κ field, each drawn from a random stream of its own (see [`crate::seeds`]).
//!
//! With `fire.ignitions = 1`, `fire.breaks = 0` and `fire.kappa_variation = 0` (the defaults)
//! the layout is the paper's, [`Layout::paper`]: one block at the centre, no breaks, κ the same
//! everywhere, and nothing is drawn. Each key reads only its own stream, so switching one on
//! changes nothing the others (or the fire's own stream: fuel, wind, ignitions) draw.
//!
//! - **Ignitions** (`IGNITION_STREAM`): the first block at the centre, as in the paper; every
//!   further block of side `s = initial_fire_size` lies inside the grid, its top-left corner at
//!   Chebyshev distance ≥ 2s from every block placed before (so a gap of at least one block's
//!   side separates any two blocks), drawn uniformly among the positions that satisfy this. The
//!   draw is rejection sampling, [`BLOCK_TRIES`] tries of a uniform position, then an exact
//!   draw among the enumerated valid positions; both are uniform over the valid positions.
//!   [`crate::EnvConfig::validate`] checks that a valid position always remains.
//! - **Breaks** (`BREAK_STREAM`): per break a point uniform in `[0, height) × [0, width)` and an
//!   angle uniform in `[0, π)` (three uniforms, in that order); the break is every cell whose
//!   centre lies less than `break_width / 2` from the line through the point at that angle
//!   (perpendicular distance): exactly `break_width` cells across when the line is parallel to
//!   an axis. A break runs across the whole grid. It spares the cells of the initial fire
//!   blocks: they keep their fuel and burn, so the initial fire is the same with or without
//!   breaks. A break cell has fuel 0: it never burns, but the fire can jump it (`d_max`).
//! - **κ field** (`KAPPA_STREAM`): white Gaussian noise (polar method) on the grid padded by
//!   `3σ` cells on every side, smoothed by a separable Gaussian filter of standard deviation
//!   `σ = KAPPA_CORRELATION / 2` (the field's correlation is then `exp(−r² / L²)`, `1/e` at
//!   `L = KAPPA_CORRELATION` cells), cut back to the grid and standardised empirically to mean 0
//!   and variance 1: `z`. κ of a cell is `κ · exp(v · z)`.

use rand::RngExt;

use crate::fire::FireConfig;
use crate::seeds;

/// Uniform tries of an ignition block's position before the exact draw among all valid ones.
pub const BLOCK_TRIES: usize = 64;

/// Correlation length of the κ field in cells (the distance at which its correlation is `1/e`).
pub const KAPPA_CORRELATION: f64 = 10.0;

/// Where an episode's fire starts, where it cannot burn, and how easily each cell ignites.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Top-left corners `(i, j)` of the initial fire blocks (side `initial_fire_size`), the
    /// centred one first.
    pub blocks: Vec<(usize, usize)>,
    /// Cells of the fire breaks (their fuel is 0), row-major; `None` without breaks.
    pub breaks: Option<Vec<bool>>,
    /// κ per cell, row-major; `None` where κ is the same everywhere.
    pub kappa: Option<Vec<f64>>,
}

impl Layout {
    /// The paper's layout: the centred block, no breaks, uniform κ. Draws nothing.
    pub fn paper(cfg: &FireConfig) -> Self {
        Self { blocks: vec![centre_block(cfg)], breaks: None, kappa: None }
    }

    /// The layout of the episode `seed`: the keys `fire.ignitions`, `fire.breaks`,
    /// `fire.break_width` and `fire.kappa_variation`, each from its own stream. The config must
    /// have passed [`crate::EnvConfig::validate`].
    pub fn draw(cfg: &FireConfig, seed: u64) -> Self {
        let mut layout = Self::paper(cfg);
        if cfg.ignitions > 1 {
            let mut rng = seeds::stream(seed, seeds::IGNITION_STREAM);
            draw_blocks(cfg, &mut layout.blocks, &mut rng);
        }
        if cfg.breaks > 0 {
            let mut rng = seeds::stream(seed, seeds::BREAK_STREAM);
            layout.breaks = Some(draw_breaks(cfg, &layout.blocks, &mut rng));
        }
        if cfg.kappa_variation > 0.0 {
            let mut rng = seeds::stream(seed, seeds::KAPPA_STREAM);
            let z = smooth_field(cfg.height, cfg.width, KAPPA_CORRELATION / 2.0, &mut rng);
            layout.kappa = Some(z.iter().map(|z| cfg.kappa * (cfg.kappa_variation * z).exp()).collect());
        }
        layout
    }
}

/// Top-left corner of the centred block: the paper's `48..=52 × 48..=52` on 100 × 100.
pub fn centre_block(cfg: &FireConfig) -> (usize, usize) {
    let s = cfg.initial_fire_size;
    (cfg.height / 2 - s / 2, cfg.width / 2 - s / 2)
}

/// Whether a block of side `s` at `(i, j)` is at least a block apart from every one of `blocks`.
fn apart(blocks: &[(usize, usize)], (i, j): (usize, usize), s: usize) -> bool {
    blocks.iter().all(|&(a, b)| i.abs_diff(a).max(j.abs_diff(b)) >= 2 * s)
}

/// Appends blocks to `blocks` (which holds the centred one) up to `cfg.ignitions`.
fn draw_blocks(cfg: &FireConfig, blocks: &mut Vec<(usize, usize)>, rng: &mut impl rand::Rng) {
    let s = cfg.initial_fire_size;
    let cols = cfg.width - s + 1;
    let positions = (cfg.height - s + 1) * cols;
    let at = |p: usize| (p / cols, p % cols);
    while blocks.len() < cfg.ignitions {
        let tried = (0..BLOCK_TRIES).map(|_| at(rng.random_range(0..positions))).find(|&p| apart(blocks, p, s));
        let chosen = tried.or_else(|| {
            // Crowded grid: an exact uniform draw among the valid positions.
            let valid = (0..positions).filter(|&p| apart(blocks, at(p), s)).count();
            let k = (valid > 0).then(|| rng.random_range(0..valid))?;
            (0..positions).map(at).filter(|&p| apart(blocks, p, s)).nth(k)
        });
        // Validation guarantees a position; without one the fire keeps the blocks it has.
        let Some(p) = chosen else { break };
        blocks.push(p);
    }
}

/// Whether `n` blocks of side `s` always find a place at least a block apart in `h × w`, however
/// the earlier ones fell: each placed block rules out at most `(4s − 1)²` top-left corners.
pub fn blocks_fit(n: usize, s: usize, h: usize, w: usize) -> bool {
    if s > h || s > w {
        return false;
    }
    let positions = ((h - s + 1) * (w - s + 1)) as u64;
    let excluded = ((4 * s - 1) as u64).pow(2);
    (n.saturating_sub(1) as u64).saturating_mul(excluded) < positions
}

/// The break mask: cells within `break_width / 2` of each break's line, the blocks spared.
fn draw_breaks(cfg: &FireConfig, blocks: &[(usize, usize)], rng: &mut impl rand::Rng) -> Vec<bool> {
    let (h, w, s) = (cfg.height, cfg.width, cfg.initial_fire_size);
    let half = cfg.break_width as f64 / 2.0;
    let mut mask = vec![false; h * w];
    for _ in 0..cfg.breaks {
        let (pi, pj) = (rng.random::<f64>() * h as f64, rng.random::<f64>() * w as f64);
        let angle = rng.random::<f64>() * std::f64::consts::PI;
        // Unit normal of the line's direction (cos θ, sin θ).
        let (ni, nj) = (-angle.sin(), angle.cos());
        for i in 0..h {
            let di = ni * (i as f64 + 0.5 - pi);
            for j in 0..w {
                if (di + nj * (j as f64 + 0.5 - pj)).abs() < half {
                    mask[i * w + j] = true;
                }
            }
        }
    }
    for &(a, b) in blocks {
        for i in a..a + s {
            mask[i * w + b..i * w + b + s].fill(false);
        }
    }
    mask
}

/// A smooth random field on `h × w`, zero mean and unit variance over the grid: white Gaussian
/// noise smoothed by a separable Gaussian filter of standard deviation `sigma` cells. A grid of
/// one cell, whose field has no spread, gets 0.
pub fn smooth_field(h: usize, w: usize, sigma: f64, rng: &mut impl rand::Rng) -> Vec<f64> {
    // Padding keeps the noise filtered near the edges as in the middle.
    let pad = (3.0 * sigma).ceil() as usize;
    let taps: Vec<f64> =
        (0..=2 * pad).map(|k| (-((k as f64 - pad as f64).powi(2)) / (2.0 * sigma * sigma)).exp()).collect();
    let (ph, pw) = (h + 2 * pad, w + 2 * pad);
    let mut noise = Vec::with_capacity(ph * pw + 1);
    while noise.len() < ph * pw {
        // Marsaglia's polar method: a point uniform in the unit disc gives two independent
        // standard normals.
        let (u, v) = (2.0 * rng.random::<f64>() - 1.0, 2.0 * rng.random::<f64>() - 1.0);
        let s = u * u + v * v;
        if s > 0.0 && s < 1.0 {
            let m = (-2.0 * s.ln() / s).sqrt();
            noise.extend([u * m, v * m]);
        }
    }
    // Rows first (ph × w), then columns (h × w); each pass adds one tap's shifted row at a time
    // (a loop the compiler vectorises).
    let mut rows = vec![0.0; ph * w];
    for (out, src) in rows.chunks_exact_mut(w).zip(noise.chunks_exact(pw)) {
        for (k, &t) in taps.iter().enumerate() {
            out.iter_mut().zip(&src[k..k + w]).for_each(|(o, &x)| *o += t * x);
        }
    }
    let mut field = vec![0.0; h * w];
    for (i, out) in field.chunks_exact_mut(w).enumerate() {
        for (k, &t) in taps.iter().enumerate() {
            out.iter_mut().zip(&rows[(i + k) * w..(i + k + 1) * w]).for_each(|(o, &x)| *o += t * x);
        }
    }
    let n = field.len() as f64;
    let mean = field.iter().sum::<f64>() / n;
    let sd = (field.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    for x in field.iter_mut() {
        *x = if sd > 0.0 && sd.is_finite() { (*x - mean) / sd } else { 0.0 };
    }
    field
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One-cell blocks on a 4 × 4 grid, more than fit: the tries fail once no valid position is
    /// left, the exact draw finds none and the placing stops; every placed block is apart.
    #[test]
    fn a_crowded_grid_places_what_fits_apart() {
        let cfg = FireConfig { height: 4, width: 4, initial_fire_size: 1, ignitions: 16, ..FireConfig::default() };
        assert!(!blocks_fit(cfg.ignitions, 1, 4, 4));
        let mut counts = Vec::new();
        for seed in 0..50 {
            let mut blocks = vec![centre_block(&cfg)];
            draw_blocks(&cfg, &mut blocks, &mut seeds::stream(seed, seeds::IGNITION_STREAM));
            for (a, p) in blocks.iter().enumerate() {
                assert!(apart(&blocks[a + 1..], *p, 1), "seed {seed}: {blocks:?}");
            }
            counts.push(blocks.len());
        }
        // At most 4 one-cell blocks fit two cells apart in 4 × 4, and at least 2 always do.
        assert!(counts.iter().all(|&n| (2..=4).contains(&n)), "{counts:?}");
    }

    #[test]
    fn the_paper_layout_draws_nothing() {
        let cfg = FireConfig::default();
        assert_eq!(Layout::paper(&cfg).blocks, vec![(48, 48)]);
        assert!(blocks_fit(16, 5, 100, 100) && !blocks_fit(17 * 4, 5, 100, 100));
    }
}

//! Position error (SPEC §10): each UAV believes it is where it is not.
//!
//! Each axis of UAV `a`'s error `e` is a first-order Gauss–Markov process: `e₀ ~ N(0, σ²)`,
//! `e_{t+1} = a e_t + √(1 − a²) σ n_t` with `a = exp(−1/τ)` and `n_t ~ N(0, 1)`, so its standard
//! deviation stays σ and its lag-1 autocorrelation is `a` (GNSS drift: slow, not white). The
//! error advances once per UAV step, after the move, from the episode's own stream
//! ([`crate::seeds::LOCALISATION_STREAM`]: two normals per UAV and step, x then y, in UAV
//! order, present or not), so it does not depend on the policy.
//!
//! The believed pose is the true pose plus `e`; the heading stays exact. Observations, the
//! teammates' poses in the vector and the heuristic's decisions use believed poses; a UAV's
//! reports are written where it believes it measured: its true footprint shifted by `e`
//! rounded to whole cells (see [`crate::env`]).

use rand::Rng;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, check};
use crate::seeds;
use crate::uav::Pose;

/// The position error of SPEC §10; `Default` is exact localisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalisationConfig {
    /// Standard deviation σ (cells) of each axis of the position error; 0: exact.
    pub sigma: f64,
    /// Correlation time τ of the error, in UAV steps (60 steps = 30 s, a GNSS drift's scale).
    pub correlation: f64,
}

impl Default for LocalisationConfig {
    fn default() -> Self {
        Self { sigma: 0.0, correlation: 60.0 }
    }
}

impl LocalisationConfig {
    /// Whether every UAV knows its position exactly (no draws, believed = true pose).
    pub fn is_exact(&self) -> bool {
        self.sigma == 0.0
    }

    /// Checks σ ≥ 0 and τ > 0, naming the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check(
            self.sigma.is_finite() && (0.0..=100.0).contains(&self.sigma),
            "localisation.sigma",
            format!("must be a number of cells in [0, 100], got {}", self.sigma),
        )?;
        check(
            self.correlation.is_finite() && self.correlation > 0.0,
            "localisation.correlation",
            format!("must be a number of steps > 0, got {}", self.correlation),
        )
    }
}

/// One standard normal draw (Box–Muller, the cosine branch: one normal per two uniforms, so
/// the stream's use per draw is fixed).
pub fn normal(rng: &mut impl Rng) -> f64 {
    // 1 − u in (0, 1]: the logarithm is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The position errors of a team during one episode.
#[derive(Debug, Clone)]
pub struct PositionError {
    sigma: f64,
    /// `exp(−1/τ)`.
    a: f64,
    /// `√(1 − a²) σ`.
    step_sd: f64,
    rng: ChaCha8Rng,
    /// `(e_x, e_y)` per UAV.
    errors: Vec<(f64, f64)>,
}

impl PositionError {
    /// The errors of `agents` UAVs under `cfg` (drawn at [`Self::reset`]).
    pub fn new(cfg: &LocalisationConfig, agents: usize) -> Self {
        let a = (-1.0 / cfg.correlation).exp();
        Self {
            sigma: cfg.sigma,
            a,
            step_sd: (1.0 - a * a).sqrt() * cfg.sigma,
            rng: seeds::stream(0, seeds::LOCALISATION_STREAM),
            errors: vec![(0.0, 0.0); agents],
        }
    }

    /// Starts the episode of `seed`: `e₀ ~ N(0, σ²)` per UAV and axis.
    pub fn reset(&mut self, seed: u64) {
        self.rng = seeds::stream(seed, seeds::LOCALISATION_STREAM);
        for e in &mut self.errors {
            *e = (self.sigma * normal(&mut self.rng), self.sigma * normal(&mut self.rng));
        }
    }

    /// One step of the process for every UAV.
    pub fn advance(&mut self) {
        for e in &mut self.errors {
            let (nx, ny) = (normal(&mut self.rng), normal(&mut self.rng));
            *e = (self.a * e.0 + self.step_sd * nx, self.a * e.1 + self.step_sd * ny);
        }
    }

    /// UAV `a`'s error `(e_x, e_y)` in cells.
    pub fn error(&self, a: usize) -> (f64, f64) {
        self.errors[a]
    }

    /// UAV `a`'s error rounded to whole cells: the shift of its written reports.
    pub fn shift(&self, a: usize) -> (i64, i64) {
        let (x, y) = self.errors[a];
        (x.round() as i64, y.round() as i64)
    }

    /// Writes the believed poses of `poses` into `out` (same heading and bank).
    pub fn believe(&self, poses: &[Pose], out: &mut [Pose]) {
        for ((o, p), e) in out.iter_mut().zip(poses).zip(&self.errors) {
            *o = Pose { x: p.x + e.0, y: p.y + e.1, ..*p };
        }
    }
}

//! Team changes (SPEC §10): a launch base, launches at an interval and UAV losses.
//!
//! The team of an episode is fixed (`uav.agents`), but a UAV may be **absent** at a step:
//! before its launch, or after its loss. An absent UAV takes no action (whatever it is given),
//! measures nothing and is in nobody's observation (its teammate block is zeros, as a teammate
//! out of reach under SPEC §8); what it had shared stays shared.
//!
//! ```text
//! start.mode = "base"   every UAV starts at the centre of cell start.base, heading to the
//!                       grid's centre (the start poses are still drawn, then replaced, so no
//!                       other stream shifts)
//! launch_interval = k   UAV a is launched at step a · k (present from that step's action on);
//!                       0: every UAV present from the start
//! uav.loss_rate = p     after each step's measurements every present UAV is lost with
//!                       probability p: one uniform per UAV and step, present or not, from the
//!                       episode's LOSS_STREAM
//! ```

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, check};
use crate::seeds;
use crate::uav::Pose;

/// Where the UAVs start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StartMode {
    /// The paper's start: uniform over the forest, uniform heading.
    #[default]
    Uniform,
    /// Every UAV at the base cell, heading to the grid centre.
    Base,
}

/// The start of SPEC §10; `Default` is the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    /// `"uniform"` (the paper) or `"base"`.
    pub mode: StartMode,
    /// The base cell `[i, j]` (`start.mode = "base"`), inside the grid.
    pub base: [usize; 2],
    /// Steps between launches from the base (UAV `a` at step `a · interval`); 0: all at once.
    pub launch_interval: usize,
}

impl Default for StartConfig {
    fn default() -> Self {
        Self { mode: StartMode::Uniform, base: [2, 2], launch_interval: 0 }
    }
}

impl StartConfig {
    /// Whether this is the paper's start (uniform, every UAV present from the start).
    pub fn is_paper(&self) -> bool {
        *self == Self::default()
    }

    /// Checks the base (where used) against the grid and the interval, naming the key.
    pub fn validate(&self, height: usize, width: usize) -> Result<(), ConfigError> {
        check(
            self.mode != StartMode::Base || (self.base[0] < height && self.base[1] < width),
            "start.base",
            format!("the cell {:?} is outside the {height} × {width} grid", self.base),
        )?;
        check(self.launch_interval <= 100_000, "start.launch_interval", "at most 100000 steps")
    }
}

/// Who is present at the current step of an episode.
#[derive(Debug, Clone)]
pub struct Roster {
    interval: usize,
    loss_rate: f64,
    rng: ChaCha8Rng,
    present: Vec<bool>,
    lost: Vec<bool>,
    /// Per UAV, the other UAVs' presence in index order (the teammate blocks of its vector).
    blocks: Vec<bool>,
}

impl Roster {
    /// The roster of `agents` UAVs.
    pub fn new(start: &StartConfig, loss_rate: f64, agents: usize) -> Self {
        Self {
            interval: start.launch_interval,
            loss_rate,
            rng: seeds::stream(0, seeds::LOSS_STREAM),
            present: vec![true; agents],
            lost: vec![false; agents],
            blocks: vec![true; agents * agents.saturating_sub(1)],
        }
    }

    /// Whether any UAV can ever be absent under this config.
    pub fn changes(start: &StartConfig, loss_rate: f64, agents: usize) -> bool {
        Self::changing_key(start, loss_rate, agents).is_some()
    }

    /// The key that makes UAVs come and go (`uav.loss_rate` first, else
    /// `start.launch_interval`), for errors that name it; `None` for a fixed team.
    pub fn changing_key(start: &StartConfig, loss_rate: f64, agents: usize) -> Option<&'static str> {
        if loss_rate > 0.0 {
            Some("uav.loss_rate")
        } else if start.launch_interval > 0 && agents > 1 {
            Some("start.launch_interval")
        } else {
            None
        }
    }

    /// Starts the episode of `seed`: UAV 0 (and all, without launches) present.
    pub fn reset(&mut self, seed: u64) {
        self.rng = seeds::stream(seed, seeds::LOSS_STREAM);
        self.lost.fill(false);
        self.update(0);
    }

    /// Presence for step `t` (launches due by then), before its actions.
    pub fn update(&mut self, t: usize) {
        for (a, (p, &lost)) in self.present.iter_mut().zip(&self.lost).enumerate() {
            *p = !lost && a * self.interval <= t;
        }
        let n = self.present.len();
        let mut k = 0;
        for a in 0..n {
            for b in (0..n).filter(|&b| b != a) {
                self.blocks[k] = self.present[b];
                k += 1;
            }
        }
    }

    /// The losses after a step's measurements: one draw per UAV. Returns whether any UAV was
    /// lost.
    pub fn draw_losses(&mut self) -> bool {
        let mut any = false;
        for (lost, &present) in self.lost.iter_mut().zip(&self.present) {
            let u: f64 = self.rng.random();
            if present && u < self.loss_rate {
                *lost = true;
                any = true;
            }
        }
        any
    }

    /// Whether UAV `a` is present now.
    pub fn present(&self, a: usize) -> bool {
        self.present[a]
    }

    /// Presence of every UAV now.
    pub fn all(&self) -> &[bool] {
        &self.present
    }

    /// Per UAV, the presence of its teammates' blocks (as [`crate::Observations::reachable`]).
    pub fn blocks(&self) -> &[bool] {
        &self.blocks
    }
}

/// The pose at the base cell `[i, j]` heading to the centre of a `height × width` grid.
pub fn base_pose(base: [usize; 2], height: usize, width: usize) -> Pose {
    let (x, y) = (base[0] as f64 + 0.5, base[1] as f64 + 0.5);
    let (dx, dy) = (height as f64 / 2.0 - x, width as f64 / 2.0 - y);
    // At the centre itself any heading is "to the centre": north.
    let psi = if dx == 0.0 && dy == 0.0 { 0.0 } else { crate::uav::wrap_angle(dy.atan2(dx)) };
    Pose { x, y, psi, phi: 0.0 }
}

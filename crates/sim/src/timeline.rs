//! The whole fire of one episode, simulated at reset and replayed as events.
//!
//! The fire does not depend on what the UAVs do, and it draws from its own random stream
//! (see [`crate::seeds`]). So the environment simulates it once at reset, keeps for every fire
//! step the cells that ignite and that go out, and applies those events as the episode runs.
//! Two gains: a UAV step never pays for a fire step's 10 000-cell pass, and the denominator of the
//! fire miss (eq. 4, `Σ_t burning_t` over the episode) is known from the first step, so `M_t` is
//! exact at every step rather than only at the end. The same seed gives the same fire whatever
//! the policy, the number of UAVs or the thread count (common random numbers across methods).

use crate::config::{EnvConfig, FireConfig};
use crate::fire::{Fire, Wind};
use crate::seeds;

/// Burning state of a cell, as the environment and the renderer see it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum CellState {
    /// Has fuel, has never burnt.
    Unburnt = 0,
    /// Burning now.
    Burning = 1,
    /// Burnt out: no fuel left, never burns again.
    BurntOut = 2,
}

/// A fire history: the initial state and the changes of every fire step.
#[derive(Debug, Clone)]
pub struct FireTimeline {
    height: usize,
    width: usize,
    wind: Wind,
    initial_fuel: Vec<u8>,
    initial_burning: Vec<u32>,
    /// `ignitions[k]`: cells that start burning at fire step `k + 1`.
    ignitions: Vec<Vec<u32>>,
    /// `extinctions[k]`: cells that go out at fire step `k + 1`.
    extinctions: Vec<Vec<u32>>,
    /// `burning_counts[k]`: burning cells after `k` fire steps.
    burning_counts: Vec<u32>,
}

impl FireTimeline {
    /// Simulates `steps` fire steps of the episode with this seed.
    pub fn simulate(cfg: &FireConfig, seed: u64, steps: usize) -> Self {
        let mut rng = seeds::stream(seed, seeds::FIRE_STREAM);
        let mut fire = Fire::new(cfg, &mut rng);
        let initial_fuel = fire.fuel().to_vec();
        let initial_burning = fire.burning_cells().to_vec();
        let mut burning_counts = Vec::with_capacity(steps + 1);
        burning_counts.push(initial_burning.len() as u32);
        let (mut ignitions, mut extinctions) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
        for _ in 0..steps {
            let (ign, ext) = fire.step(&mut rng);
            ignitions.push(ign.to_vec());
            extinctions.push(ext.to_vec());
            burning_counts.push(fire.burning_count() as u32);
        }
        Self {
            height: cfg.height,
            width: cfg.width,
            wind: fire.wind(),
            initial_fuel,
            initial_burning,
            ignitions,
            extinctions,
            burning_counts,
        }
    }

    /// Fire steps an episode of this config needs: the pre-burn plus one every
    /// `fire_update_every` UAV steps that a later UAV step observes (a fire step due after the
    /// last UAV step is seen by nobody and not simulated).
    pub fn steps_for(cfg: &EnvConfig) -> usize {
        cfg.episode.pre_burn_steps + (cfg.episode.length - 1) / cfg.episode.fire_update_every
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

    /// Initial fuel per cell, row-major.
    pub fn initial_fuel(&self) -> &[u8] {
        &self.initial_fuel
    }

    /// Fire steps simulated.
    pub fn steps(&self) -> usize {
        self.ignitions.len()
    }

    /// Burning cells after `k` fire steps (`k ≤ steps()`).
    pub fn burning_count(&self, k: usize) -> u32 {
        self.burning_counts[k]
    }

    /// Cells that ignite and that go out at fire step `k` (`1 ≤ k ≤ steps()`).
    pub fn events(&self, k: usize) -> (&[u32], &[u32]) {
        (&self.ignitions[k - 1], &self.extinctions[k - 1])
    }

    /// Writes the cell states after `k` fire steps into `state` (row-major, `height · width`).
    pub fn state_at(&self, k: usize, state: &mut [u8]) {
        state.fill(CellState::Unburnt as u8);
        for &c in &self.initial_burning {
            state[c as usize] = CellState::Burning as u8;
        }
        for step in 1..=k {
            self.apply(step, state);
        }
    }

    /// Applies the events of fire step `k` to a state that is at step `k − 1`.
    pub fn apply(&self, k: usize, state: &mut [u8]) {
        let (ign, ext) = self.events(k);
        for &c in ign {
            state[c as usize] = CellState::Burning as u8;
        }
        for &c in ext {
            state[c as usize] = CellState::BurntOut as u8;
        }
    }
}

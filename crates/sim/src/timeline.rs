//! The whole fire of one episode, simulated at reset and replayed as events.
//!
//! The fire does not depend on what the UAVs do, and it draws from its own random stream
//! (see [`crate::seeds`]). So the environment simulates it once at reset, keeps for every fire
//! step the cells that ignite and that go out, and applies those events as the episode runs.
//! Two gains: a UAV step never pays for a fire step's 10 000-cell pass, and the denominator of the
//! fire miss (eq. 4, `Σ_t burning_t` over the episode) is known from the first step, so `M_t` is
//! exact at every step rather than only at the end. The same seed gives the same fire whatever
//! the policy, the number of UAVs or the thread count (common random numbers across methods).
//!
//! The fire shifts of SPEC §10 are applied here: the layout ([`Layout::draw`]: ignition blocks,
//! fire breaks, κ field) before the first step, and the wind changes (`fire.wind_change`) after
//! each step, each from its own stream, so the fire is still a function of the seed and the
//! config alone.

use crate::config::{EnvConfig, FireConfig};
use crate::fire::{Cardinal, Fire, Wind};
use crate::layout::Layout;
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
    /// `winds[k]`: the wind after `k` fire steps, which drives step `k + 1`.
    winds: Vec<Wind>,
    /// Fire-break cells, row-major (SPEC §10); `None` without breaks.
    breaks: Option<Vec<bool>>,
    /// κ per cell, row-major (SPEC §10); `None` where κ is uniform.
    kappa_field: Option<Vec<f64>>,
    /// Top-left corners of the initial fire blocks, the centred one first.
    blocks: Vec<(usize, usize)>,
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
    /// Simulates `steps` fire steps of the episode with this seed, in the layout of
    /// [`Layout::draw`] and with the wind changes of `fire.wind_change`.
    pub fn simulate(cfg: &FireConfig, seed: u64, steps: usize) -> Self {
        let layout = Layout::draw(cfg, seed);
        let mut rng = seeds::stream(seed, seeds::FIRE_STREAM);
        let mut fire = Fire::with_layout(cfg, &layout, &mut rng);
        // Nothing drawn without wind changes: the default's cost is unchanged.
        let mut gusts = (cfg.wind_change > 0.0).then(|| seeds::stream(seed, seeds::WIND_CHANGE_STREAM));
        let mut winds = Vec::with_capacity(steps + 1);
        winds.push(fire.wind());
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
            if let Some(g) = &mut gusts {
                fire.set_wind(next_wind(cfg, fire.wind(), g));
            }
            winds.push(fire.wind());
        }
        Self {
            height: cfg.height,
            width: cfg.width,
            winds,
            breaks: layout.breaks,
            kappa_field: layout.kappa,
            blocks: layout.blocks,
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

    /// The wind at the start (before the first fire step); constant for the episode unless
    /// `fire.wind_change` > 0.
    pub fn wind(&self) -> Wind {
        self.winds[0]
    }

    /// The wind after `fire_step` fire steps (`fire_step ≤ steps()`): the wind blowing while the
    /// fire is in that state, which drives fire step `fire_step + 1`. During UAV step `t` (from
    /// 0) the environment's fire is at fire step `pre_burn_steps + t / fire_update_every`.
    pub fn wind_at(&self, fire_step: usize) -> Wind {
        self.winds[fire_step]
    }

    /// Fire-break cells (fuel 0), row-major, or `None` without breaks (SPEC §10).
    pub fn breaks(&self) -> Option<&[bool]> {
        self.breaks.as_deref()
    }

    /// κ per cell, row-major, or `None` where κ is uniform (SPEC §10, `fire.kappa_variation`).
    pub fn kappa_field(&self) -> Option<&[f64]> {
        self.kappa_field.as_deref()
    }

    /// Top-left corners `(i, j)` of the initial fire blocks (side `initial_fire_size`), the
    /// centred one first.
    pub fn initial_blocks(&self) -> &[(usize, usize)] {
        &self.blocks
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

/// The wind after a fire step: three draws from the wind-change stream whatever happens (a
/// uniform against `fire.wind_change`, then a speed and a direction as at the start), so the
/// winds proposed do not depend on the probability; the fixed `wind_speed` / `wind_direction`
/// still fix theirs.
fn next_wind(cfg: &FireConfig, now: Wind, rng: &mut impl rand::Rng) -> Wind {
    use rand::RngExt;
    let change = rng.random::<f64>() < cfg.wind_change;
    let speed = rng.random::<f64>() * cfg.wind_max;
    let direction = Cardinal::ALL[rng.random_range(0..4usize)];
    if change {
        Wind { speed: cfg.wind_speed.unwrap_or(speed), direction: cfg.wind_direction.unwrap_or(direction) }
    } else {
        now
    }
}

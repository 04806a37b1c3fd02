//! The fire's section of the environment config (`[fire]`, SPEC §1 and §10), beside the fire
//! that reads it; [`crate::config`] re-exports it with the other sections and validates the
//! whole config.

use serde::{Deserialize, Serialize};

use super::Cardinal;
use crate::defaults::{is_one, is_zero, is_zero_usize};

/// The stochastic wildfire of SPEC §1 (paper §III-A, Algorithm 1, eqs. 1–2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FireConfig {
    /// Grid extent along axis 0 (`i`, "x", north), in cells of 10 m.
    pub height: usize,
    /// Grid extent along axis 1 (`j`, "y", east), in cells of 10 m.
    pub width: usize,
    /// Smallest initial fuel of a cell (inclusive); drawn uniformly per cell per episode.
    pub fuel_min: u8,
    /// Largest initial fuel of a cell (inclusive).
    pub fuel_max: u8,
    /// Side of the square block of cells burning at the start, centred on the grid
    /// (the paper's 5 × 5 block `48..=52 × 48..=52` on a 100 × 100 grid).
    pub initial_fire_size: usize,
    /// Largest wind speed `w_max`; the speed is uniform in `[0, w_max]`, the direction one of the
    /// four cardinal directions, constant for an episode.
    pub wind_max: f64,
    /// Ignition factor κ of eqs. (2b)–(2c).
    pub kappa: f64,
    /// Maximum ignition distance `d_max` in cells: a burning cell can ignite cells with
    /// `0 < ‖d‖ < d_max` (2.5 gives exactly 20 neighbour offsets).
    pub d_max: f64,
    /// Fixes the wind speed instead of drawing it (the draw still happens, so the rest of the
    /// episode's randomness is unchanged); e.g. 0 for a fire without wind.
    pub wind_speed: Option<f64>,
    /// Fixes the wind direction (`north`, `east`, `south`, `west`) instead of drawing it.
    pub wind_direction: Option<Cardinal>,
    /// Probability in [0, 1] per fire step that the wind is drawn again after the step, as at
    /// the start (speed uniform in `[0, wind_max]`, one of four directions; `wind_speed` and
    /// `wind_direction`, when set, still fix theirs); the next step spreads under the new wind
    /// (SPEC §10). 0 (the default): the paper's constant wind.
    #[serde(skip_serializing_if = "is_zero")]
    pub wind_change: f64,
    /// Number of initial fire blocks of side `initial_fire_size`, 1 to 16: the first at the
    /// centre, the others uniform among the positions inside the grid at Chebyshev distance
    /// ≥ 2 · `initial_fire_size` from every other block (a block's side apart; SPEC §10).
    #[serde(skip_serializing_if = "is_one")]
    pub ignitions: usize,
    /// Number of fire breaks, 0 to 32: straight lines of cells without fuel across the grid,
    /// each through a uniform point at a uniform angle; they spare the initial fire blocks, and
    /// the fire can jump them (`d_max`; SPEC §10).
    #[serde(skip_serializing_if = "is_zero_usize")]
    pub breaks: usize,
    /// Width of a fire break in cells, ≥ 1: the cells whose centre lies less than half of it
    /// from the break's line.
    #[serde(skip_serializing_if = "is_one")]
    pub break_width: usize,
    /// Variation `v` of κ over the forest, in [0, 3]: κ of a cell is `κ · exp(v · z)`, `z` a
    /// smooth random field of mean 0 and variance 1 over the grid (correlation length 10
    /// cells), drawn per episode; a burning cell ignites a candidate with the candidate's κ
    /// (SPEC §10). 0 (the default): the paper's uniform κ.
    #[serde(skip_serializing_if = "is_zero")]
    pub kappa_variation: f64,
}

impl Default for FireConfig {
    fn default() -> Self {
        Self {
            height: 100,
            width: 100,
            fuel_min: 15,
            fuel_max: 20,
            initial_fire_size: 5,
            wind_max: 1.0,
            kappa: 0.05,
            d_max: 2.5,
            wind_speed: None,
            wind_direction: None,
            wind_change: 0.0,
            ignitions: 1,
            breaks: 0,
            break_width: 1,
            kappa_variation: 0.0,
        }
    }
}

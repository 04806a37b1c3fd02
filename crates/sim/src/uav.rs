//! UAV models of SPEC §3 (paper §III-B): the multi-copter and the fixed-wing aircraft.
//!
//! Positions are in cell units (cell `(i, j)` covers `[i, i+1) × [j, j+1)`), headings in radians
//! from axis 0 (north) towards axis 1 (east), so a positive bank angle turns right (clockwise on
//! a north-up map).
//!
//! - **Multi-copter**: actions 0, 1, 2, 3 move one cell north (+i), east (+j), south (−i),
//!   west (−j); a move that would leave the grid leaves the UAV where it is.
//! - **Fixed-wing**: action 0 banks 5° left (φ −= 5°), action 1 banks 5° right (φ += 5°),
//!   clamped to ±50°; then eq. (3) is integrated over one step in Euler sub-steps.

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::defaults::is_zero;
use crate::fire::FireConfig;

/// The UAV team of SPEC §3 (paper §III-B).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UavConfig {
    /// UAV model: `fixed-wing` (2 actions: bank ±5°) or `multi-copter` (4 actions: N, E, S, W).
    pub kind: UavKind,
    /// Number of UAVs in the team, N.
    pub agents: usize,
    /// Airspeed in m/s (fixed-wing). At 20 m/s and 0.5 s per step a UAV covers one cell per step.
    pub speed: f64,
    /// Edge of one grid cell in metres.
    pub cell_size: f64,
    /// Duration of one UAV step in seconds.
    pub step_duration: f64,
    /// Euler sub-steps per UAV step when integrating the fixed-wing motion (eq. 3).
    pub substeps: usize,
    /// Bank-angle change of one fixed-wing action, in degrees.
    pub bank_step_deg: f64,
    /// Largest absolute bank angle of the fixed-wing, in degrees.
    pub bank_max_deg: f64,
    /// Standard gravity in m/s², for the fixed-wing turn rate `ψ̇ = (g / v) tan φ`.
    pub gravity: f64,
    /// Probability in [0, 1] that the executed action is drawn uniformly instead of the chosen
    /// one (gusts, control faults; SPEC §10), per UAV and step.
    #[serde(skip_serializing_if = "is_zero")]
    pub action_noise: f64,
    /// Cells per step per unit of wind speed that each UAV is pushed downwind (SPEC §10):
    /// the fixed-wing continuously after its move; the multi-copter as the probability of a
    /// one-cell push in the wind's direction after its move (so at most 1 per unit wind).
    #[serde(skip_serializing_if = "is_zero")]
    pub wind_drift: f64,
    /// Probability in [0, 1) per UAV and step that the UAV is lost: it is absent from then on;
    /// what it had shared stays shared (SPEC §10).
    #[serde(skip_serializing_if = "is_zero")]
    pub loss_rate: f64,
}

impl Default for UavConfig {
    fn default() -> Self {
        Self {
            kind: UavKind::FixedWing,
            agents: 3,
            speed: 20.0,
            cell_size: 10.0,
            step_duration: 0.5,
            substeps: 5,
            bank_step_deg: 5.0,
            bank_max_deg: 50.0,
            gravity: 9.81,
            action_noise: 0.0,
            wind_drift: 0.0,
            loss_rate: 0.0,
        }
    }
}

/// The UAV model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum UavKind {
    /// Fixed-wing aircraft: constant speed, controlled through its bank angle (2 actions).
    FixedWing,
    /// Multi-copter: one cell north, east, south or west per step (4 actions).
    MultiCopter,
}

impl UavKind {
    /// Every UAV type.
    pub const ALL: [UavKind; 2] = [UavKind::FixedWing, UavKind::MultiCopter];

    /// Number of discrete actions.
    pub fn n_actions(self) -> usize {
        match self {
            UavKind::FixedWing => 2,
            UavKind::MultiCopter => 4,
        }
    }

    /// The name used in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            UavKind::FixedWing => "fixed-wing",
            UavKind::MultiCopter => "multi-copter",
        }
    }
}

impl fmt::Display for UavKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for UavKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "fixed-wing" | "fixed_wing" | "fixedwing" => Ok(UavKind::FixedWing),
            "multi-copter" | "multi_copter" | "multicopter" => Ok(UavKind::MultiCopter),
            _ => Err(format!("unknown UAV type `{s}`: expected `fixed-wing` or `multi-copter`")),
        }
    }
}

/// A UAV's state: position `(x, y)` in cells, heading ψ and bank angle φ in radians.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position along axis 0 (north), in cells.
    pub x: f64,
    /// Position along axis 1 (east), in cells.
    pub y: f64,
    /// Heading ψ in `[−π, π)`, from north towards east.
    pub psi: f64,
    /// Bank angle φ (fixed-wing; 0 for the multi-copter).
    pub phi: f64,
}

/// Wraps an angle to `[−π, π)`.
pub fn wrap_angle(a: f64) -> f64 {
    let w = a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor();
    // Rounding can land exactly on π; the interval is half-open.
    if w >= PI { w - 2.0 * PI } else { w }
}

/// Motion model of one UAV type, with the config's constants in cell units.
#[derive(Debug, Clone)]
pub struct Dynamics {
    kind: UavKind,
    height: usize,
    width: usize,
    /// Speed in cells per second.
    speed: f64,
    /// Sub-step duration in seconds.
    dt: f64,
    substeps: usize,
    /// `g / v` in 1/s.
    turn_rate: f64,
    bank_step: f64,
    bank_max: f64,
}

impl Dynamics {
    /// The motion model of `uav` over the `fire` grid.
    pub fn new(uav: &UavConfig, fire: &FireConfig) -> Self {
        Self {
            kind: uav.kind,
            height: fire.height,
            width: fire.width,
            speed: uav.speed / uav.cell_size,
            dt: uav.step_duration / uav.substeps as f64,
            substeps: uav.substeps,
            turn_rate: uav.gravity / uav.speed,
            bank_step: uav.bank_step_deg.to_radians(),
            bank_max: uav.bank_max_deg.to_radians(),
        }
    }

    /// The UAV model.
    pub fn kind(&self) -> UavKind {
        self.kind
    }

    /// Largest bank angle in radians.
    pub fn bank_max(&self) -> f64 {
        self.bank_max
    }

    /// Speed in cells per UAV step (fixed-wing).
    pub fn cells_per_step(&self) -> f64 {
        self.speed * self.dt * self.substeps as f64
    }

    /// A random start: uniform over the forest (a cell centre for the multi-copter), heading
    /// uniform in `[−π, π)`, bank 0.
    pub fn random_start(&self, rng: &mut impl rand::Rng) -> Pose {
        let psi = rng.random::<f64>() * 2.0 * PI - PI;
        match self.kind {
            UavKind::MultiCopter => {
                let i = rng.random_range(0..self.height);
                let j = rng.random_range(0..self.width);
                Pose { x: i as f64 + 0.5, y: j as f64 + 0.5, psi, phi: 0.0 }
            }
            UavKind::FixedWing => {
                let x = rng.random::<f64>() * self.height as f64;
                let y = rng.random::<f64>() * self.width as f64;
                Pose { x, y, psi, phi: 0.0 }
            }
        }
    }

    /// Applies one action (already checked to be `< n_actions`) for one UAV step.
    pub fn apply(&self, pose: &mut Pose, action: usize) {
        match self.kind {
            UavKind::MultiCopter => {
                let (di, dj) = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][action];
                let (x, y) = (pose.x + di, pose.y + dj);
                if x >= 0.0 && y >= 0.0 && x < self.height as f64 && y < self.width as f64 {
                    pose.x = x;
                    pose.y = y;
                }
            }
            UavKind::FixedWing => {
                let delta = if action == 0 { -self.bank_step } else { self.bank_step };
                pose.phi = (pose.phi + delta).clamp(-self.bank_max, self.bank_max);
                let yaw_rate = self.turn_rate * pose.phi.tan();
                for _ in 0..self.substeps {
                    let (sin, cos) = pose.psi.sin_cos();
                    pose.x += self.speed * cos * self.dt;
                    pose.y += self.speed * sin * self.dt;
                    pose.psi = wrap_angle(pose.psi + yaw_rate * self.dt);
                }
            }
        }
    }
}

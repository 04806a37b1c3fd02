//! Configuration of one monitoring scenario: fire, wind, UAVs, sensor, episode and observation.
//!
//! Every number of SPEC.md §1–5 and §8 is a field here; `Default` is the **paper preset** (Table 4 of
//! the paper). The doc comment of each field is the reference for the TOML config files and the
//! Python keyword arguments. [`EnvConfig::validate`] rejects out-of-range values naming the key,
//! so that a bad config is an error at load time, never a panic or a silent wrong answer later.

use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, check, finite_pos, prob};
use crate::fire::Cardinal;
use crate::uav::UavKind;

pub use crate::belief::BeliefRule;
pub use crate::localisation::LocalisationConfig;
pub use crate::roster::{StartConfig, StartMode};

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

// Defaults of the SPEC §10 keys are not written, so configs without them round-trip unchanged.
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_zero_usize(v: &usize) -> bool {
    *v == 0
}

fn is_one(v: &usize) -> bool {
    *v == 1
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

/// The downward-looking thermal camera of SPEC §4, and its errors (SPEC §10).
///
/// Every cell of the footprint is reported once per step; with the defaults the report is the
/// truth. Otherwise a burning cell is reported burning with probability `detection`, scaled
/// linearly from 1 at the UAV to `detection_edge` at `d_sight`, and a cell that does not burn
/// with probability `false_alarm`, independently per cell and step, from the episode's sensor
/// stream ([`crate::seeds::SENSOR_STREAM`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Sight range `d_sight` in cells: every cell whose centre lies within this Euclidean
    /// distance of the UAV is measured (10 cells = 100 m).
    pub d_sight: f64,
    /// P(report burning | burning) at the footprint's centre, in [0, 1].
    #[serde(skip_serializing_if = "is_one_f64")]
    pub detection: f64,
    /// P(report burning | not burning), in [0, 1).
    #[serde(skip_serializing_if = "is_zero")]
    pub false_alarm: f64,
    /// Detection at the footprint's edge as a share of the centre's, in [0, 1]; linear in the
    /// distance between.
    #[serde(skip_serializing_if = "is_one_f64")]
    pub detection_edge: f64,
    /// How reports become the map (a property of the team, not of the world): `"last"` (the
    /// paper: the most recent report) or `"bayes"` (log-odds of every report; [`BeliefRule`]).
    #[serde(skip_serializing_if = "BeliefRule::is_last")]
    pub belief: BeliefRule,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self { d_sight: 10.0, detection: 1.0, false_alarm: 0.0, detection_edge: 1.0, belief: BeliefRule::Last }
    }
}

impl SensorConfig {
    /// Whether reports can differ from the truth (some draw is needed).
    pub fn is_noisy(&self) -> bool {
        self.detection < 1.0 || self.false_alarm > 0.0 || self.detection_edge < 1.0
    }
}

fn is_one_f64(v: &f64) -> bool {
    *v == 1.0
}

/// Episode timing of SPEC §2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Monitored UAV steps per episode, `l`; the episode is truncated (a time limit) after it.
    pub length: usize,
    /// UAV steps per fire step, `n_fire_update`: the fire steps after UAV step `t` when
    /// `(t + 1) % fire_update_every == 0`.
    pub fire_update_every: usize,
    /// Fire steps burnt before monitoring starts.
    pub pre_burn_steps: usize,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self { length: 320, fire_update_every: 5, pre_burn_steps: 12 }
    }
}

/// The egocentric image observation of SPEC §5.
///
/// The image is `2 · scales.len()` layers of `size × size` pixels: for each scale, a belief
/// layer and a coverage layer. The paper preset is one scale of 1 cell per pixel and
/// `size` = grid size. A scale `k > 1` max-pools the belief (and averages the coverage) over
/// `k × k` samples per pixel, so one pixel covers `k × k` cells: `size = 32, scales = [1, 4]`
/// gives a full-resolution local view plus a coarse view of a 128-cell window (the paper's
/// future-work proposal), far cheaper for the network than 100 × 100.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationConfig {
    /// Image side in pixels; the UAV sits at pixel `(size / 2, size / 2)`.
    pub size: usize,
    /// Cells per pixel of each view, each an integer ≥ 1; one belief and one coverage layer per
    /// view, stacked in this order.
    pub scales: Vec<usize>,
}

impl Default for ObservationConfig {
    fn default() -> Self {
        Self { size: 100, scales: vec![1] }
    }
}

impl ObservationConfig {
    /// Number of image layers (channels).
    pub fn channels(&self) -> usize {
        2 * self.scales.len()
    }

    /// Floats in one UAV's image.
    pub fn image_len(&self) -> usize {
        self.channels() * self.size * self.size
    }
}

/// Restricted communication between the UAVs (SPEC §8, ours; the paper's §VIII future work).
///
/// The default is the paper's perfect communication: every measurement reaches every UAV at
/// once and the team shares one belief map. With a finite `range` or a `loss` above 0 each UAV
/// keeps its own belief and coverage map, merged with the maps of the UAVs it can reach after
/// every step (see [`crate::comm`]). In TOML the infinite range is the key left out,
/// `range = inf` or `range = "inf"`; a config with perfect communication is written without an
/// `[env.comm]` / `[comm]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommConfig {
    /// Link range in cells, Euclidean between UAV positions: two UAVs at most this far apart
    /// can exchange maps. `inf` (the default) for no limit; 0 for no links at all.
    #[serde(with = "range_serde")]
    pub range: f64,
    /// Probability in [0, 1) that a link between two UAVs in range is down during a step,
    /// drawn per link and step from the episode's own link stream.
    pub loss: f64,
    /// Whether maps travel along chains of working links in the same step (the connected
    /// components of the link graph); false: only between direct neighbours, one hop per step.
    pub relay: bool,
}

impl Default for CommConfig {
    fn default() -> Self {
        Self { range: f64::INFINITY, loss: 0.0, relay: true }
    }
}

impl CommConfig {
    /// Whether this is the paper's perfect communication (infinite range, no loss): one shared
    /// map, no per-UAV maps and no link draws.
    pub fn is_full(&self) -> bool {
        self.range == f64::INFINITY && self.loss == 0.0
    }
}

/// Replacements of some keys of a [`CommConfig`] (e.g. the command line's `--comm-range`,
/// `--comm-loss`, `--no-relay` over a config file's `[comm]`); `Default` replaces nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CommOverride {
    /// Replaces `range`.
    pub range: Option<f64>,
    /// Replaces `loss`.
    pub loss: Option<f64>,
    /// Replaces `relay`.
    pub relay: Option<bool>,
}

impl CommOverride {
    /// Writes the replacements into `comm` (validate the config afterwards).
    pub fn apply(&self, comm: &mut CommConfig) {
        if let Some(r) = self.range {
            comm.range = r;
        }
        if let Some(l) = self.loss {
            comm.loss = l;
        }
        if let Some(r) = self.relay {
            comm.relay = r;
        }
    }
}

/// `comm.range` in TOML and JSON: a number, or the string `"inf"` (how an infinite range is
/// written, since JSON has no infinity).
mod range_serde {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if *v == f64::INFINITY { s.serialize_str("inf") } else { s.serialize_f64(*v) }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Range {
        Number(f64),
        Text(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Range::deserialize(d)? {
            Range::Number(v) => Ok(v),
            Range::Text(t) if matches!(t.as_str(), "inf" | "infinity") => Ok(f64::INFINITY),
            Range::Text(t) => {
                Err(serde::de::Error::custom(format!("expected a number of cells or \"inf\", got \"{t}\"")))
            }
        }
    }
}

/// One `[lo, hi]` range of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Draw {
    /// Dotted key below `[env]`, e.g. `sensor.detection`.
    pub key: String,
    /// Low end (inclusive).
    pub lo: f64,
    /// High end (inclusive for an integer key).
    pub hi: f64,
    /// Whether the key holds an integer (drawn uniformly in `lo..=hi`).
    pub integer: bool,
}

/// The per-episode draws of an [`EnvConfig`]: empty for a fixed world.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Draws(pub Vec<Draw>);

impl Draws {
    /// Whether the world is the same in every episode.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// A whole monitoring scenario; `Default` is the paper preset with 3 fixed-wing UAVs.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// The wildfire and wind.
    pub fire: FireConfig,
    /// The UAV team.
    pub uav: UavConfig,
    /// The UAVs' sensor.
    pub sensor: SensorConfig,
    /// Episode timing.
    pub episode: EpisodeConfig,
    /// The image observation each UAV sees.
    pub observation: ObservationConfig,
    /// Communication between the UAVs (SPEC §8); perfect by default, and then not written.
    #[serde(skip_serializing_if = "CommConfig::is_full")]
    pub comm: CommConfig,
    /// Each UAV's position error (SPEC §10); none by default, and then not written.
    #[serde(skip_serializing_if = "LocalisationConfig::is_exact")]
    pub localisation: LocalisationConfig,
    /// Where and when the UAVs start (SPEC §10); the paper's uniform start by default, and
    /// then not written.
    #[serde(skip_serializing_if = "StartConfig::is_paper")]
    pub start: StartConfig,
    /// A scenario's per-episode `[lo, hi]` draws ([`crate::scenario`]); empty for a fixed
    /// world. Not a config key: set by [`crate::scenario::Scenario::apply`].
    #[serde(skip)]
    pub draws: Draws,
}

impl EnvConfig {
    /// The paper preset for `agents` UAVs of the given kind.
    pub fn paper(kind: UavKind, agents: usize) -> Self {
        let mut c = Self::default();
        c.uav.kind = kind;
        c.uav.agents = agents;
        c
    }

    /// Checks every value; the error names the offending key (e.g. `fire.kappa`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let f = &self.fire;
        check(f.height >= 1 && f.width >= 1, "fire.height", "the grid needs at least one cell")?;
        check(f.height <= 4096 && f.width <= 4096, "fire.width", "the grid is limited to 4096 × 4096 cells")?;
        check(f.initial_fire_size >= 1, "fire.initial_fire_size", "at least one cell must burn initially")?;
        check(
            f.initial_fire_size <= f.height && f.initial_fire_size <= f.width,
            "fire.initial_fire_size",
            format!(
                "a {0} × {0} initial fire does not fit in a {1} × {2} grid",
                f.initial_fire_size, f.height, f.width
            ),
        )?;
        check(f.fuel_min <= f.fuel_max, "fire.fuel_min", format!("must be ≤ fire.fuel_max ({})", f.fuel_max))?;
        check(
            f.wind_max.is_finite() && f.wind_max >= 0.0,
            "fire.wind_max",
            format!("must be ≥ 0, got {}", f.wind_max),
        )?;
        if let Some(v) = f.wind_speed {
            check(v.is_finite() && v >= 0.0, "fire.wind_speed", format!("must be ≥ 0, got {v}"))?;
        }
        check(f.kappa.is_finite() && f.kappa >= 0.0, "fire.kappa", format!("must be ≥ 0, got {}", f.kappa))?;
        check(
            f.d_max.is_finite() && f.d_max > 1.0 && f.d_max <= 16.0,
            "fire.d_max",
            format!("must be in (1, 16], got {}", f.d_max),
        )?;
        check(
            (0.0..=1.0).contains(&f.wind_change),
            "fire.wind_change",
            format!("must be a probability in [0, 1], got {}", f.wind_change),
        )?;
        check((1..=16).contains(&f.ignitions), "fire.ignitions", format!("must be in 1..=16, got {}", f.ignitions))?;
        check(
            crate::layout::blocks_fit(f.ignitions, f.initial_fire_size, f.height, f.width),
            "fire.ignitions",
            format!(
                "{0} blocks of {1} × {1} cells do not surely fit a block apart in a {2} × {3} grid; \
                 lower fire.ignitions or fire.initial_fire_size",
                f.ignitions, f.initial_fire_size, f.height, f.width
            ),
        )?;
        check(f.breaks <= 32, "fire.breaks", format!("at most 32 fire breaks, got {}", f.breaks))?;
        check(
            f.break_width >= 1 && f.break_width <= f.height.max(f.width),
            "fire.break_width",
            format!("must be in 1..={} cells (the grid's larger side), got {}", f.height.max(f.width), f.break_width),
        )?;
        check(
            f.kappa_variation.is_finite() && (0.0..=3.0).contains(&f.kappa_variation),
            "fire.kappa_variation",
            format!("must be in [0, 3], got {}", f.kappa_variation),
        )?;

        let u = &self.uav;
        check(u.agents >= 1, "uav.agents", "the team needs at least one UAV")?;
        check(u.agents <= 64, "uav.agents", format!("at most 64 UAVs, got {}", u.agents))?;
        finite_pos(u.speed, "uav.speed")?;
        finite_pos(u.cell_size, "uav.cell_size")?;
        finite_pos(u.step_duration, "uav.step_duration")?;
        finite_pos(u.gravity, "uav.gravity")?;
        check(u.substeps >= 1, "uav.substeps", "at least one Euler sub-step")?;
        finite_pos(u.bank_step_deg, "uav.bank_step_deg")?;
        check(
            u.bank_max_deg.is_finite() && u.bank_max_deg > 0.0 && u.bank_max_deg < 90.0,
            "uav.bank_max_deg",
            format!("must be in (0, 90), got {}", u.bank_max_deg),
        )?;

        prob(u.action_noise, "uav.action_noise", true)?;
        check(
            u.wind_drift.is_finite() && u.wind_drift >= 0.0 && u.wind_drift <= 10.0,
            "uav.wind_drift",
            format!("must be in [0, 10] cells per step per unit wind, got {}", u.wind_drift),
        )?;
        prob(u.loss_rate, "uav.loss_rate", false)?;

        let s = &self.sensor;
        check(s.d_sight.is_finite() && s.d_sight >= 0.0, "sensor.d_sight", format!("must be ≥ 0, got {}", s.d_sight))?;
        prob(s.detection, "sensor.detection", true)?;
        prob(s.false_alarm, "sensor.false_alarm", false)?;
        prob(s.detection_edge, "sensor.detection_edge", true)?;
        if s.belief == BeliefRule::Bayes {
            check(
                s.detection > s.false_alarm,
                "sensor.detection",
                format!(
                    "the \"bayes\" belief needs detection > false_alarm (a report must be evidence), got {} and {}",
                    s.detection, s.false_alarm
                ),
            )?;
        }
        self.localisation.validate()?;
        self.start.validate(f.height, f.width)?;

        let e = &self.episode;
        check(e.length >= 1, "episode.length", "at least one monitored step")?;
        check(e.fire_update_every >= 1, "episode.fire_update_every", "must be ≥ 1")?;
        check(e.pre_burn_steps <= 10_000, "episode.pre_burn_steps", "at most 10000")?;

        let o = &self.observation;
        check(o.size >= 2 && o.size <= 1024, "observation.size", format!("must be in [2, 1024], got {}", o.size))?;
        check(!o.scales.is_empty(), "observation.scales", "at least one view")?;
        check(o.scales.len() <= 8, "observation.scales", "at most 8 views")?;
        check(
            o.scales.iter().all(|&k| (1..=32).contains(&k)),
            "observation.scales",
            format!("every scale must be an integer in [1, 32], got {:?}", o.scales),
        )?;

        let c = &self.comm;
        check(c.range >= 0.0, "comm.range", format!("must be a number of cells ≥ 0 or inf, got {}", c.range))?;
        check((0.0..1.0).contains(&c.loss), "comm.loss", format!("must be in [0, 1), got {}", c.loss))?;
        Ok(())
    }
}

//! Configuration of one monitoring scenario: fire, wind, UAVs, sensor, episode and observation.
//!
//! Every number of SPEC.md §1–5 and §8–10 is a field of a section here; `Default` is the **paper
//! preset** (Table 4 of the paper). A section read by one room lives beside it and is re-exported
//! here: [`FireConfig`] in `fire/config.rs`, [`UavConfig`] in `uav.rs`, the position error's,
//! the launch base's and the belief rule's beside their code. The doc comment of each field is the reference for the TOML config files and the
//! Python keyword arguments. [`EnvConfig::validate`] rejects out-of-range values naming the key,
//! so that a bad config is an error at load time, never a panic or a silent wrong answer later.

use serde::{Deserialize, Serialize};

use crate::defaults::{is_one_f64, is_zero};
use crate::error::{ConfigError, check, finite_pos, prob};
use crate::uav::UavKind;

pub use crate::belief::BeliefRule;
pub use crate::fire::{Cardinal, FireConfig};
pub use crate::localisation::LocalisationConfig;
pub use crate::roster::{StartConfig, StartMode};
pub use crate::uav::UavConfig;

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

//! Scenarios (SPEC §10): a world other than the paper's, as a TOML file of `[env]` overrides.
//!
//! ```toml
//! description = "noisy thermal camera"   # optional
//! [env.sensor]
//! detection = [0.8, 1.0]                 # a range: drawn uniformly per episode
//! false_alarm = 0.01                     # a fixed value
//! [env.fire]
//! ignitions = [1, 3]                     # an integer key draws an integer, both ends included
//! ```
//!
//! The overrides apply over a given [`EnvConfig`] (the paper preset, or a trained model's
//! environment: its UAV type, team size and observation stay). Any numeric key may be a
//! `[lo, hi]` range, except those that fix array shapes or the episode's length
//! ([`FIXED_KEYS`]); keys whose value is itself a pair (`start.base`) are values, not ranges.
//! Ranges become the config's [`Draws`]: at every reset the environment draws each range, in
//! key order, from the episode seed's [`crate::seeds::SCENARIO_STREAM`], so a scenario is a
//! distribution of worlds and an episode is still a function of its seed. An unknown key, a
//! range with `lo > hi`, or a value that the config refuses at either end of its range is an
//! error naming the key.

use std::path::Path;

use rand::RngExt;
use toml::{Table, Value};

use crate::config::{Draw, Draws, EnvConfig};
use crate::error::ConfigError;
use crate::seeds;

/// Keys that may not be drawn per episode: they fix the shapes of observations and replay
/// memories (the footprint's size among them), or the episode's length.
pub const FIXED_KEYS: [&str; 9] = [
    "sensor.d_sight",
    "fire.height",
    "fire.width",
    "uav.kind",
    "uav.agents",
    "observation.size",
    "observation.scales",
    "episode.length",
    "start.base",
];

/// Keys whose value is a list: a two-element array there is a value, not a range.
const LIST_KEYS: [&str; 2] = ["observation.scales", "start.base"];

/// A parsed scenario file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The scenario's name: its file's stem, e.g. `gusts`.
    pub name: String,
    /// The optional `description`.
    pub description: Option<String>,
    /// The `[env]` overrides, each range at its low end.
    overrides: Table,
    /// The ranges, in key order.
    draws: Vec<Draw>,
}

impl Scenario {
    /// Reads and parses the scenario file at `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ConfigError::Scenario { file: file.clone(), why: format!("cannot read it: {e}") })?;
        let name = path.file_stem().map_or_else(|| file.clone(), |s| s.to_string_lossy().into_owned());
        Self::parse(&name, &text).map_err(|e| match e {
            ConfigError::Scenario { why, .. } => ConfigError::Scenario { file, why },
            other => other,
        })
    }

    /// Parses a scenario's TOML text; `name` names it in errors and reports.
    pub fn parse(name: &str, text: &str) -> Result<Self, ConfigError> {
        let err = |why: String| ConfigError::Scenario { file: name.to_string(), why };
        let mut root: Table = toml::from_str(text).map_err(|e| err(e.message().to_string()))?;
        let description = match root.remove("description") {
            None => None,
            Some(Value::String(s)) => Some(s),
            Some(_) => return Err(err("`description` must be a string".into())),
        };
        let env = match root.remove("env") {
            None => Table::new(),
            Some(Value::Table(t)) => t,
            Some(_) => return Err(err("`env` must be a table of sections such as [env.sensor]".into())),
        };
        if let Some(k) = root.keys().next() {
            return Err(err(format!("unknown key `{k}`: a scenario holds `description` and [env.*] sections")));
        }
        let mut overrides = env;
        let mut draws = Vec::new();
        collect_ranges(&mut overrides, "", &mut draws)?;
        // Unknown keys and wrong types: the paper preset with the overrides must parse.
        let probe = merged(&EnvConfig::default(), &overrides).map_err(|e| err(e.message().to_string()))?;
        for d in &mut draws {
            if FIXED_KEYS.contains(&d.key.as_str()) {
                return Err(ConfigError::Invalid {
                    key: d.key.clone(),
                    why: "cannot be a range: it fixes the shapes of observations or the episode's length".into(),
                });
            }
            // A key that takes a fraction is a float key, whatever the range's spelling.
            let mut t = to_table(&probe);
            set(&mut t, &d.key, Value::Float(d.lo + 0.5));
            d.integer = Value::Table(t).try_into::<EnvConfig>().is_err();
            if d.integer && (d.lo.fract() != 0.0 || d.hi.fract() != 0.0) {
                return Err(ConfigError::Invalid {
                    key: d.key.clone(),
                    why: format!("holds a whole number: its range must be two integers, got [{}, {}]", d.lo, d.hi),
                });
            }
            set(&mut overrides, &d.key, if d.integer { Value::Integer(d.lo as i64) } else { Value::Float(d.lo) });
        }
        Ok(Self { name: name.to_string(), description, overrides, draws })
    }

    /// Whether the scenario draws anything per episode.
    pub fn has_ranges(&self) -> bool {
        !self.draws.is_empty()
    }

    /// The ranges, in key order.
    pub fn draws(&self) -> &[Draw] {
        &self.draws
    }

    /// `base` with this scenario's overrides, its ranges as the config's [`Draws`]. Checked at
    /// both ends of every range (all ranges low, all high, each alone at its high end).
    pub fn apply(&self, base: &EnvConfig) -> Result<EnvConfig, ConfigError> {
        let err = |why: String| ConfigError::Scenario { file: self.name.clone(), why };
        let mut template = merged(base, &self.overrides).map_err(|e| err(e.message().to_string()))?;
        template.validate()?;
        template.draws = Draws(self.draws.clone());
        let corner = |pick: &dyn Fn(usize, &Draw) -> f64| -> Result<(), ConfigError> {
            let mut t = to_table(&template);
            for (k, d) in self.draws.iter().enumerate() {
                let v = pick(k, d);
                set(&mut t, &d.key, if d.integer { Value::Integer(v as i64) } else { Value::Float(v) });
            }
            let c: EnvConfig = Value::Table(t).try_into().map_err(|e: toml::de::Error| err(e.message().to_string()))?;
            c.validate()
        };
        if self.has_ranges() {
            corner(&|_, d| d.hi)?;
            for k in 0..self.draws.len() {
                corner(&|j, d| if j == k { d.hi } else { d.lo })?;
            }
        }
        Ok(template)
    }
}

/// The world of the episode of `seed`: `template` with every range of its [`Draws`]
/// drawn. The template's config is valid at both ends of every range, and every drawn
/// value lies between.
pub fn draw(template: &EnvConfig, seed: u64) -> EnvConfig {
    let mut rng = seeds::stream(seed, seeds::SCENARIO_STREAM);
    let mut table = to_table(template);
    for d in &template.draws.0 {
        let v = if d.integer {
            Value::Integer(rng.random_range(d.lo as i64..=d.hi as i64))
        } else {
            Value::Float(d.lo + rng.random::<f64>() * (d.hi - d.lo))
        };
        set(&mut table, &d.key, v);
    }
    let mut cfg: EnvConfig = Value::Table(table).try_into().expect("a drawn value within a validated range");
    cfg.draws = Draws::default();
    cfg
}

/// Replaces every `[lo, hi]` pair of numbers below `table` (not in [`LIST_KEYS`]) by `lo` and
/// records the range.
fn collect_ranges(table: &mut Table, prefix: &str, out: &mut Vec<Draw>) -> Result<(), ConfigError> {
    for (k, v) in table.iter_mut() {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            Value::Table(t) => collect_ranges(t, &key, out)?,
            Value::Array(a) if !LIST_KEYS.contains(&key.as_str()) => {
                let num = |v: &Value| match v {
                    Value::Integer(i) => Some(*i as f64),
                    Value::Float(f) => Some(*f),
                    _ => None,
                };
                let (lo, hi) = match a.as_slice() {
                    [l, h] => match (num(l), num(h)) {
                        (Some(l), Some(h)) => (l, h),
                        _ => return Err(invalid(&key, "a range is two numbers [lo, hi]")),
                    },
                    _ => return Err(invalid(&key, "a range is two numbers [lo, hi]")),
                };
                if !(lo.is_finite() && hi.is_finite()) || lo > hi {
                    return Err(invalid(&key, &format!("the range [{lo}, {hi}] needs finite lo ≤ hi")));
                }
                let integer = matches!(a[0], Value::Integer(_)) && matches!(a[1], Value::Integer(_));
                // A placeholder that every numeric key takes; the low end once the key's type is
                // known (see `Scenario::parse`).
                *v = Value::Integer(lo.floor() as i64);
                out.push(Draw { key, lo, hi, integer });
            }
            _ => {}
        }
    }
    Ok(())
}

fn invalid(key: &str, why: &str) -> ConfigError {
    ConfigError::Invalid { key: key.to_string(), why: why.to_string() }
}

/// `cfg` as a TOML table (every section present, an infinite link range as `"inf"`).
fn to_table(cfg: &EnvConfig) -> Table {
    match Value::try_from(cfg).expect("an EnvConfig serialises") {
        Value::Table(t) => t,
        _ => unreachable!("a struct serialises to a table"),
    }
}

/// `base` with `overrides` merged in, section by section.
fn merged(base: &EnvConfig, overrides: &Table) -> Result<EnvConfig, toml::de::Error> {
    let mut t = to_table(base);
    merge(&mut t, overrides);
    let mut cfg: EnvConfig = Value::Table(t).try_into()?;
    cfg.draws = base.draws.clone();
    Ok(cfg)
}

fn merge(into: &mut Table, from: &Table) {
    for (k, v) in from {
        match (into.get_mut(k), v) {
            (Some(Value::Table(a)), Value::Table(b)) => merge(a, b),
            _ => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Sets the dotted `key` of `table` (creating sections) to `v`.
fn set(table: &mut Table, key: &str, v: Value) {
    let mut parts = key.split('.').peekable();
    let mut t = table;
    while let Some(p) = parts.next() {
        if parts.peek().is_none() {
            t.insert(p.to_string(), v);
            return;
        }
        let entry = t.entry(p.to_string()).or_insert_with(|| Value::Table(Table::new()));
        if !entry.is_table() {
            *entry = Value::Table(Table::new());
        }
        t = entry.as_table_mut().expect("just made a table");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_fixed_values_and_errors() {
        let s = Scenario::parse(
            "t",
            "[env.sensor]\ndetection = [0.8, 1.0]\nfalse_alarm = 0.01\n[env.fire]\nwind_max = [0, 2]\n",
        )
        .unwrap();
        assert_eq!(s.draws().len(), 2);
        let wind = s.draws().iter().find(|d| d.key == "fire.wind_max").unwrap();
        assert!(!wind.integer, "wind_max takes fractions whatever the spelling");
        let cfg = s.apply(&EnvConfig::default()).unwrap();
        assert_eq!(cfg.sensor.false_alarm, 0.01);
        let a = draw(&cfg, 5);
        assert_eq!(a, draw(&cfg, 5), "a seed fixes the draw");
        assert!((0.8..=1.0).contains(&a.sensor.detection) && (0.0..=2.0).contains(&a.fire.wind_max));
        assert!(a.draws.is_empty());
        let k = |r: Result<Scenario, ConfigError>| match r.unwrap_err() {
            ConfigError::Invalid { key, .. } => key,
            ConfigError::Scenario { why, .. } => why,
        };
        assert_eq!(k(Scenario::parse("t", "[env.sensor]\ndetection = [1.0, 0.5]\n")), "sensor.detection");
        assert!(k(Scenario::parse("t", "[env.sensor]\nnope = 1\n")).contains("nope"));
        assert_eq!(k(Scenario::parse("t", "[env.uav]\nagents = [1, 3]\n")), "uav.agents");
        assert_eq!(k(Scenario::parse("t", "[env.episode]\npre_burn_steps = [1.5, 3]\n")), "episode.pre_burn_steps");
        // Valid to parse, out of range at the high end.
        let s = Scenario::parse("t", "[env.sensor]\ndetection = [0.5, 1.5]\n").unwrap();
        assert!(
            matches!(s.apply(&EnvConfig::default()), Err(ConfigError::Invalid { key, .. }) if key == "sensor.detection")
        );
    }

    #[test]
    fn integer_ranges_include_both_ends() {
        let s = Scenario::parse("t", "[env.episode]\npre_burn_steps = [10, 12]\n").unwrap();
        let cfg = s.apply(&EnvConfig::default()).unwrap();
        let got: std::collections::BTreeSet<usize> =
            (0..200).map(|seed| draw(&cfg, seed).episode.pre_burn_steps).collect();
        assert_eq!(got.into_iter().collect::<Vec<_>>(), vec![10, 11, 12]);
    }
}

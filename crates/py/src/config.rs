//! Environment configs from Python: the package turns keyword arguments into nested JSON
//! overrides `{section: {field: value}}` (sections `fire`, `uav`, `sensor`, `episode`,
//! `observation`, `comm`, `localisation`, `start`, as in the TOML files); here they are applied
//! on top of the paper preset and validated.
//!
//! Each override is first tried alone, so that a value of the wrong type is reported with the
//! key it was given for (serde's own messages do not name the field); then the whole config is
//! checked by [`EnvConfig::validate`], whose errors name the dotted key (e.g. `fire.kappa`).
//!
//! A scenario (SPEC §10) travels in the same JSON as a top-level `"scenario"` object
//! `{"name", "file", "text"}`: the file's stem, its path (for errors) and its TOML text (read by
//! the package, so that a pickled environment replays without the file). It is applied as
//! `firefront eval --scenario` applies it: over the paper preset, with the keyword arguments on
//! top. A keyword given for a key the scenario draws as a `[lo, hi]` range pins that range to
//! `[v, v]`, so the scenario's other ranges draw the same values as without the keyword.

use firefront_sim::EnvConfig;
use firefront_sim::scenario::Scenario;
use pyo3::prelude::*;
use serde_json::{Map, Value};

use crate::value_error;

/// Keys whose value is a list: a two-element array there is a value, not a range (as
/// `firefront_sim::scenario`).
const LIST_KEYS: [&str; 2] = ["observation.scales", "start.base"];

/// A scenario as the package sends it.
struct ScenarioText {
    name: String,
    file: String,
    text: String,
}

impl ScenarioText {
    fn from_json(v: &Value) -> PyResult<Self> {
        let field = |k: &str| {
            v.get(k)
                .and_then(Value::as_str)
                .map(str::to_string)
                .ok_or_else(|| value_error(format!("config `scenario` needs a string `{k}`")))
        };
        Ok(Self { name: field("name")?, file: field("file")?, text: field("text")? })
    }

    /// A scenario error names the file, as `Scenario::load`'s do.
    fn error(&self, e: firefront_sim::ConfigError) -> PyErr {
        match e {
            firefront_sim::ConfigError::Scenario { why, .. } => {
                value_error(firefront_sim::ConfigError::Scenario { file: self.file.clone(), why })
            }
            other => value_error(other),
        }
    }
}

/// Parses overrides `{section: {field: value}}` (and an optional `"scenario"`) into a
/// validated config.
pub fn parse(overrides_json: &str) -> PyResult<EnvConfig> {
    let mut overrides: Value =
        serde_json::from_str(overrides_json).map_err(|e| value_error(format!("config is not valid JSON: {e}")))?;
    let Value::Object(sections) = &mut overrides else {
        return Err(value_error("config must be an object of sections"));
    };
    let scenario = sections.remove("scenario").map(|s| ScenarioText::from_json(&s)).transpose()?;
    for (section, fields) in sections.iter() {
        let Value::Object(fields) = fields else {
            return Err(value_error(format!("config section `{section}` must be an object of fields")));
        };
        for (field, value) in fields {
            let single = Value::Object(Map::from_iter([(
                section.clone(),
                Value::Object(Map::from_iter([(field.clone(), value.clone())])),
            )]));
            serde_json::from_value::<EnvConfig>(single)
                .map_err(|e| value_error(format!("invalid value {value} for `{field}` ({section}.{field}): {e}")))?;
        }
    }
    let Some(scenario) = scenario else {
        let cfg: EnvConfig = serde_json::from_value(overrides).map_err(value_error)?;
        cfg.validate().map_err(value_error)?;
        return Ok(cfg);
    };
    // The scenario's own errors first, then the keyword arguments written into its [env].
    Scenario::parse(&scenario.name, &scenario.text).map_err(|e| scenario.error(e))?;
    let mut root: toml::Table = toml::from_str(&scenario.text).map_err(|e| value_error(e.to_string()))?;
    let not_table = |what: &str| value_error(format!("scenario `{}`: `{what}` must be a table", scenario.file));
    let env = root.entry("env").or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let env = env.as_table_mut().ok_or_else(|| not_table("env"))?;
    for (section, fields) in sections.iter() {
        let entry = env.entry(section.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let table = entry.as_table_mut().ok_or_else(|| not_table(&format!("env.{section}")))?;
        for (field, value) in fields.as_object().into_iter().flatten() {
            let key = format!("{section}.{field}");
            if value.is_null() {
                table.remove(field);
                continue;
            }
            let mut v =
                to_toml(value).ok_or_else(|| value_error(format!("invalid value {value} for `{field}` ({key})")))?;
            let ranged = matches!(table.get(field), Some(toml::Value::Array(_))) && !LIST_KEYS.contains(&key.as_str());
            if ranged && matches!(v, toml::Value::Integer(_) | toml::Value::Float(_)) {
                v = toml::Value::Array(vec![v.clone(), v]);
            }
            table.insert(field.clone(), v);
        }
    }
    let text = toml::to_string(&root).map_err(value_error)?;
    let cfg = Scenario::parse(&scenario.name, &text)
        .and_then(|s| s.apply(&EnvConfig::default()))
        .map_err(|e| scenario.error(e))?;
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

/// A JSON value as TOML (`None` for what TOML cannot hold: null in a list, nested objects,
/// integers beyond i64).
fn to_toml(v: &Value) -> Option<toml::Value> {
    Some(match v {
        Value::Bool(b) => toml::Value::Boolean(*b),
        Value::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None if n.is_f64() => toml::Value::Float(n.as_f64()?),
            None => return None,
        },
        Value::String(s) => toml::Value::String(s.clone()),
        Value::Array(a) => toml::Value::Array(a.iter().map(to_toml).collect::<Option<_>>()?),
        Value::Null | Value::Object(_) => return None,
    })
}

/// The paper preset as JSON `{section: {field: value}}`: the keyword arguments the package
/// accepts and their defaults.
#[pyfunction]
pub fn default_config() -> String {
    to_json(&EnvConfig::default())
}

/// A config as JSON `{section: {field: value}}`, every section and key included: perfect
/// communication, exact localisation, the paper's start and the SPEC §10 keys at their
/// defaults, which TOML files leave out (the keyword arguments need them).
pub fn to_json(cfg: &EnvConfig) -> String {
    let mut v = serde_json::to_value(cfg).expect("a config serialises");
    v["comm"] = json(&cfg.comm);
    v["localisation"] = json(&cfg.localisation);
    v["start"] = json(&cfg.start);
    let (f, u, s) = (&cfg.fire, &cfg.uav, &cfg.sensor);
    v["fire"]["wind_change"] = f.wind_change.into();
    v["fire"]["ignitions"] = f.ignitions.into();
    v["fire"]["breaks"] = f.breaks.into();
    v["fire"]["break_width"] = f.break_width.into();
    v["fire"]["kappa_variation"] = f.kappa_variation.into();
    v["uav"]["action_noise"] = u.action_noise.into();
    v["uav"]["wind_drift"] = u.wind_drift.into();
    v["uav"]["loss_rate"] = u.loss_rate.into();
    v["sensor"]["detection"] = s.detection.into();
    v["sensor"]["false_alarm"] = s.false_alarm.into();
    v["sensor"]["detection_edge"] = s.detection_edge.into();
    v["sensor"]["belief"] = json(&s.belief);
    v.to_string()
}

/// A part of a config as a JSON value.
fn json(part: &impl serde::Serialize) -> Value {
    serde_json::to_value(part).expect("a config serialises")
}

//! Environment configs from Python: the package turns keyword arguments into nested JSON
//! overrides `{section: {field: value}}` (sections `fire`, `uav`, `sensor`, `episode`,
//! `observation`, `comm`, as in the TOML files); here they are applied on top of the paper preset and
//! validated.
//!
//! Each override is first tried alone, so that a value of the wrong type is reported with the
//! key it was given for (serde's own messages do not name the field); then the whole config is
//! checked by [`EnvConfig::validate`], whose errors name the dotted key (e.g. `fire.kappa`).

use firefront_sim::EnvConfig;
use pyo3::prelude::*;
use serde_json::{Map, Value};

use crate::value_error;

/// Parses overrides `{section: {field: value}}` into a validated config.
pub fn parse(overrides_json: &str) -> PyResult<EnvConfig> {
    let overrides: Value =
        serde_json::from_str(overrides_json).map_err(|e| value_error(format!("config is not valid JSON: {e}")))?;
    let Value::Object(sections) = &overrides else {
        return Err(value_error("config must be an object of sections"));
    };
    for (section, fields) in sections {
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
    let cfg: EnvConfig = serde_json::from_value(overrides).map_err(value_error)?;
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

/// The paper preset as JSON `{section: {field: value}}`: the keyword arguments the package
/// accepts and their defaults.
#[pyfunction]
pub fn default_config() -> String {
    to_json(&EnvConfig::default())
}

/// A config as JSON `{section: {field: value}}`, every section included: perfect
/// communication, which TOML files leave out, too (the keyword arguments need its keys).
pub fn to_json(cfg: &EnvConfig) -> String {
    let mut v = serde_json::to_value(cfg).expect("a config serialises");
    v["comm"] = serde_json::to_value(&cfg.comm).expect("a config serialises");
    v.to_string()
}

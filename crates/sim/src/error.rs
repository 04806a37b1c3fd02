//! Error types of the simulator: a bad configuration or a bad call, reported with what was wrong.

use thiserror::Error;

/// A configuration value is out of range; `key` is its dotted path, e.g. `fire.kappa`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// The value of `key` is not allowed.
    #[error("invalid config value `{key}`: {why}")]
    Invalid {
        /// Dotted path of the key, as in the TOML file.
        key: String,
        /// What is wrong and what is allowed.
        why: String,
    },
    /// A scenario file (SPEC §10) cannot be read or parsed.
    #[error("scenario `{file}`: {why}")]
    Scenario {
        /// The file (or the scenario's name).
        file: String,
        /// What is wrong.
        why: String,
    },
}

/// A call on an environment that cannot be carried out.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EnvError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// `step` got a different number of actions than there are UAVs.
    #[error("expected {expected} actions (one per UAV), got {got}")]
    ActionCount {
        /// UAVs in the team.
        expected: usize,
        /// Actions given.
        got: usize,
    },
    /// An action index is not one of the UAV's actions.
    #[error("action {action} of UAV {agent} is out of range: a {kind} UAV has actions 0..{n_actions}")]
    ActionOutOfRange {
        /// Which UAV.
        agent: usize,
        /// The action given.
        action: usize,
        /// How many actions that UAV has.
        n_actions: usize,
        /// The UAV model.
        kind: &'static str,
    },
    /// `step` was called after the time limit without a `reset`.
    #[error("the episode is over (step {length} reached): call reset first")]
    EpisodeOver {
        /// Episode length.
        length: usize,
    },
    /// A caller-provided buffer has the wrong length.
    #[error("buffer `{name}` has length {got}, expected {expected}")]
    BufferSize {
        /// Which buffer.
        name: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A policy cannot act in this environment (e.g. a trained model in an environment of
    /// another UAV type, observation or team size than it serves).
    #[error("policy `{policy}`: {why}")]
    PolicyMismatch {
        /// The policy's name.
        policy: String,
        /// What does not fit.
        why: String,
    },
    /// A UAV index is out of range.
    #[error("UAV index {agent} is out of range: the team has {agents} UAVs")]
    AgentOutOfRange {
        /// Given index.
        agent: usize,
        /// Team size.
        agents: usize,
    },
}

/// `Ok` if `ok`, else the error of `key` with `why`.
pub(crate) fn check(ok: bool, key: &str, why: impl Into<String>) -> Result<(), ConfigError> {
    if ok { Ok(()) } else { Err(ConfigError::Invalid { key: key.to_string(), why: why.into() }) }
}

/// A probability: in [0, 1] (`closed`) or [0, 1).
pub(crate) fn prob(v: f64, key: &str, closed: bool) -> Result<(), ConfigError> {
    let ok = v >= 0.0 && if closed { v <= 1.0 } else { v < 1.0 };
    check(ok, key, format!("must be a probability in [0, 1{}, got {v}", if closed { "]" } else { ")" }))
}

/// A finite number above 0.
pub(crate) fn finite_pos(v: f64, key: &str) -> Result<(), ConfigError> {
    check(v.is_finite() && v > 0.0, key, format!("must be a finite number > 0, got {v}"))
}

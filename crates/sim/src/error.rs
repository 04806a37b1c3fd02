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

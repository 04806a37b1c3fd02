//! Error type of the learner: bad configurations, unreadable or corrupt
//! checkpoints and model files, and failures of libtorch or the simulator, each said plainly.

use std::path::PathBuf;

use thiserror::Error;

/// Anything the learner library can fail with.
#[derive(Debug, Error)]
pub enum LearnError {
    /// A configuration value is out of range or inconsistent; `key` is its dotted TOML path.
    #[error("invalid config value `{key}`: {why}")]
    Config {
        /// Dotted path of the key, e.g. `dqn.gamma`.
        key: String,
        /// What is wrong and what is allowed.
        why: String,
    },
    /// A config file could not be parsed (syntax, unknown key, wrong type).
    #[error("cannot parse config {path}: {why}")]
    ConfigParse {
        /// The file.
        path: PathBuf,
        /// The parser's message, which names the key.
        why: String,
    },
    /// A checkpoint or model file is missing, truncated or corrupt.
    #[error("corrupt or incomplete checkpoint/model at {path}: {why}")]
    Corrupt {
        /// The offending file or directory.
        path: PathBuf,
        /// What check failed.
        why: String,
    },
    /// Reading or writing a file failed.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// libtorch reported an error.
    #[cfg(feature = "torch")]
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// The simulator rejected a call or config.
    #[error(transparent)]
    Env(#[from] firefront_sim::EnvError),
    /// The requested device is not available.
    #[error("device `{0}` is not available: libtorch sees no CUDA GPU (use --device cpu)")]
    NoDevice(String),
    /// Another process holds the run directory's lock ([`crate::train::lock`]).
    #[error(
        "{path} is locked by another `firefront train` writing to this directory ({holder}): wait for it to finish or stop it, or choose another --out"
    )]
    Locked {
        /// The lock file.
        path: PathBuf,
        /// Who holds it, as it wrote into the lock file (PID, host, start time).
        holder: String,
    },
}

impl LearnError {
    /// A [`LearnError::Config`] for `key`.
    pub fn config(key: impl Into<String>, why: impl Into<String>) -> Self {
        LearnError::Config { key: key.into(), why: why.into() }
    }

    /// The simulator's config error as a [`LearnError::Config`] (keys as the simulator names
    /// them).
    pub fn from_env(e: firefront_sim::ConfigError) -> Self {
        match e {
            firefront_sim::ConfigError::Invalid { key, why } => LearnError::config(key, why),
            firefront_sim::ConfigError::Scenario { file, why } => {
                LearnError::config("scenario", format!("{file}: {why}"))
            }
        }
    }

    /// A [`LearnError::Corrupt`] for `path`.
    pub fn corrupt(path: impl Into<PathBuf>, why: impl Into<String>) -> Self {
        LearnError::Corrupt { path: path.into(), why: why.into() }
    }

    /// A closure turning an [`std::io::Error`] on `path` into a [`LearnError::Io`].
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| LearnError::Io { path, source }
    }
}

/// Result with a [`LearnError`].
pub type Result<T, E = LearnError> = std::result::Result<T, E>;

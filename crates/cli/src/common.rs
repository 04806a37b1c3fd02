//! Arguments and helpers shared by the subcommands: the scenario (UAV type, team size, config
//! file) and the policy to run (a built-in name or a trained model).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use firefront_sim::policy::{self, Policy};
use firefront_sim::{EnvConfig, UavKind};

/// The monitoring scenario: the paper preset unless a config file says otherwise.
#[derive(Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// UAV model: `fixed-wing` or `multi-copter` [default: fixed-wing, or the config file's].
    #[arg(long, value_parser = parse_kind)]
    pub uav: Option<UavKind>,
    /// Number of UAVs in the team [default: 3, or the config file's].
    #[arg(long)]
    pub agents: Option<usize>,
    /// TOML file with an environment config (sections `fire`, `uav`, `sensor`, `episode`,
    /// `observation`; see docs/model.md); missing keys take the paper preset.
    #[arg(long, value_name = "FILE")]
    pub env_config: Option<PathBuf>,
}

fn parse_kind(s: &str) -> Result<UavKind, String> {
    s.parse()
}

impl ScenarioArgs {
    /// The environment config these arguments describe, validated.
    pub fn config(&self) -> Result<EnvConfig> {
        let mut cfg = match &self.env_config {
            Some(path) => {
                let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
                toml::from_str::<EnvConfig>(&text).with_context(|| format!("invalid environment config {}", path.display()))?
            }
            None => EnvConfig::default(),
        };
        if let Some(kind) = self.uav {
            cfg.uav.kind = kind;
        }
        if let Some(n) = self.agents {
            cfg.uav.agents = n;
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Builds policies for worker threads: one call per thread.
pub type PolicyFactory = Box<dyn Fn() -> Box<dyn Policy> + Sync>;

/// Resolves `--policy`: a built-in name (`still`, `random`, `heuristic`).
pub fn policy_factory(name: &str, _cfg: &EnvConfig) -> Result<PolicyFactory> {
    if policy::builtin(name).is_some() {
        let name = name.to_string();
        return Ok(Box::new(move || policy::builtin(&name).expect("checked to be a built-in")));
    }
    if std::path::Path::new(name).exists() {
        bail!("`{name}` is a path, but this build has no learner to load trained models");
    }
    bail!("unknown policy `{name}`: expected one of {} or the path of a trained model", policy::BUILTIN.join(", "))
}

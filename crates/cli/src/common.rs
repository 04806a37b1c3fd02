//! Arguments and helpers shared by the subcommands: the scenario (UAV type, team size, config
//! file, communication) and the policy to run (a built-in name or a trained model).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use firefront_sim::belief::BeliefRule;
use firefront_sim::config::CommOverride;
use firefront_sim::policy::{self, Policy};
use firefront_sim::{EnvConfig, UavKind};

/// Restricted communication (SPEC §8) on the command line, over the config's `comm` section.
#[derive(Args, Debug, Clone, Default)]
pub struct CommArgs {
    /// Link range in cells between UAVs (`inf`: no limit) [default: inf, or the config file's].
    #[arg(long, value_name = "R")]
    pub comm_range: Option<f64>,
    /// Probability in [0, 1) that a link in range is down during a step [default: 0, or the
    /// config file's].
    #[arg(long, value_name = "P")]
    pub comm_loss: Option<f64>,
    /// Exchange maps with direct neighbours only (one hop per step), not along chains of links.
    #[arg(long)]
    pub no_relay: bool,
}

impl CommArgs {
    /// The keys of `comm` these arguments replace.
    pub fn overrides(&self) -> CommOverride {
        CommOverride { range: self.comm_range, loss: self.comm_loss, relay: self.no_relay.then_some(false) }
    }
}

/// How a trained model's team acts, over its config's `[act]` table: a deployment choice that
/// leaves the network as trained.
#[derive(Args, Debug, Clone, Default)]
pub struct ActArgs {
    /// Deploy a trained model with spreading at separation R cells (the config key `act.spread`)
    /// instead of its config's rule [default: the model's].
    #[arg(long, value_name = "R")]
    pub spread: Option<u32>,
    /// Deploy a trained model with each UAV's argmax (the paper's rule), without spreading.
    #[arg(long, conflicts_with = "spread")]
    pub no_spread: bool,
    /// Deploy a trained model with this belief rule, `last` or `bayes` (the config key
    /// `act.belief`, SPEC §10) instead of its config's [default: the model's, else the world's
    /// `sensor.belief`].
    #[arg(long, value_name = "RULE", value_parser = str::parse::<BeliefRule>)]
    pub belief: Option<BeliefRule>,
}

impl ActArgs {
    /// The rule to deploy instead of the model's: `Some(None)` for argmax, `None` to keep it.
    pub fn spread_override(&self) -> Option<Option<u32>> {
        if self.no_spread { Some(None) } else { self.spread.map(Some) }
    }
}

/// The monitoring scenario: the paper preset unless a config file or a scenario file says
/// otherwise.
#[derive(Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// UAV model: `fixed-wing` or `multi-copter` [default: fixed-wing, or the config file's].
    #[arg(long, value_parser = parse_kind)]
    pub uav: Option<UavKind>,
    /// Number of UAVs in the team [default: 3, or the config file's].
    #[arg(long)]
    pub agents: Option<usize>,
    /// TOML file with an environment config (sections `fire`, `uav`, `sensor`, `episode`,
    /// `observation`, `comm`; see docs/model.md); missing keys take the paper preset.
    #[arg(long, value_name = "FILE")]
    pub env_config: Option<PathBuf>,
    /// Scenario file (SPEC §10; the public suite is in scenarios/): `[env]` overrides applied
    /// over the config above, numeric keys as `[lo, hi]` ranges drawn per episode from its
    /// seed. `--comm-*` still apply on top.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    #[command(flatten)]
    pub comm: CommArgs,
}

/// Parses a UAV type (`fixed-wing`, `multi-copter`) as clap's `value_parser` wants it.
pub fn parse_kind(s: &str) -> Result<UavKind, String> {
    s.parse()
}

impl ScenarioArgs {
    /// The environment config these arguments describe, validated.
    pub fn config(&self) -> Result<EnvConfig> {
        let mut cfg = match &self.env_config {
            Some(path) => {
                let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
                toml::from_str::<EnvConfig>(&text)
                    .with_context(|| format!("invalid environment config {}", path.display()))?
            }
            None => EnvConfig::default(),
        };
        if let Some(kind) = self.uav {
            cfg.uav.kind = kind;
        }
        if let Some(n) = self.agents {
            cfg.uav.agents = n;
        }
        if let Some(path) = &self.scenario {
            cfg = firefront_sim::scenario::Scenario::load(path)?.apply(&cfg)?;
        }
        self.comm.overrides().apply(&mut cfg.comm);
        cfg.validate()?;
        Ok(cfg)
    }
}

/// Builds policies for worker threads: one call per thread.
pub type PolicyFactory = Box<dyn Fn() -> Box<dyn Policy> + Sync>;

/// What `--policy` names, with the environment config to run it in.
pub struct Resolved {
    /// The scenario, with a trained model's observation preset and UAV type.
    pub config: EnvConfig,
    /// A trained model's spreading separation as deployed (`act.spread` or `--spread`); `None`
    /// for argmax and for the built-in policies.
    pub spread: Option<u32>,
    /// Makes one policy per worker thread.
    pub factory: PolicyFactory,
}

/// Resolves `--policy`: a built-in name (`still`, `random`, `heuristic`) or the path of a trained
/// model (a model directory, or the `model.safetensors` in one), run on the native network. A
/// model brings its observation preset and UAV type; the scenario (team size, fire, …) comes
/// from the command line, and `act` may replace its spreading rule.
pub fn resolve_policy(name: &str, scenario: &ScenarioArgs, act: &ActArgs) -> Result<Resolved> {
    if policy::builtin(name).is_some() {
        if act.spread_override().is_some() {
            bail!("--spread and --no-spread apply to a trained model, not the built-in policy `{name}`");
        }
        if act.belief.is_some() {
            bail!(
                "--belief applies to a trained model; the built-in policy `{name}` plays the world's rule (`sensor.belief` in --scenario or --env-config)"
            );
        }
        let name = name.to_string();
        let factory: PolicyFactory = Box::new(move || policy::builtin(&name).expect("checked to be a built-in"));
        return Ok(Resolved { config: scenario.config()?, spread: None, factory });
    }
    let path = PathBuf::from(name);
    if !path.exists() {
        bail!("unknown policy `{name}`: expected one of {} or the path of a trained model", policy::BUILTIN.join(", "));
    }
    // The native network, as the Python package's `load_policy`: one implementation of a
    // deployed team, so that `firefront eval` and `firefront.evaluate` give the same numbers.
    let mut model = firefront_learn::NativeModel::load(&path)
        .with_context(|| format!("cannot load the model {}", path.display()))?;
    if let Some(spread) = act.spread_override() {
        model = model.with_spread(spread).context("--spread")?;
    }
    if let Some(rule) = act.belief {
        model = model.with_belief(Some(rule));
    }
    let spread = model.config().act.spread;
    let model = std::sync::Arc::new(model);
    let config = firefront_learn::model::deployment_env(
        model.config(),
        scenario.config()?,
        scenario.uav.is_some(),
        scenario.agents.is_some(),
    )
    .with_context(|| format!("--policy {}", path.display()))?;
    let factory: PolicyFactory =
        Box::new(move || Box::new(firefront_learn::NativePolicy::new(model.clone())) as Box<dyn Policy>);
    Ok(Resolved { config, spread, factory })
}

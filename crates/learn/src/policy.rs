//! Trained Q-networks on libtorch as [`Policy`]s, and writing model directories.
//!
//! A **model directory** ([`crate::model`]) holds `model.safetensors` and `config.toml` (the
//! whole [`TrainConfig`] it was trained with). Training writes one as `OUT/model/` at every
//! checkpoint and `OUT/best-model/` whenever the validation score improves; `models/` ships
//! some. Deployment (`firefront eval`, the Python package) runs them on the native network
//! ([`crate::native_policy`]); libtorch's loader here serves the curriculum's warm start onto
//! the learner's device and the tests.
//!
//! [`load_policy`] loads one on libtorch. MSTA, VDN and QMIX models are one network shared
//! by every UAV, evaluated in one batched forward pass over the team's observations, and serve
//! any team size; INDI (one network per UAV) and JOINT (one output per joint action) serve only
//! the team they were trained with ([`crate::method::Method::check_serves`]). Each UAV sees its
//! own image (rendered from the team's shared belief, or under restricted communication, SPEC
//! §8, from its own map) and the vector input of [`crate::net::features`] (without the
//! teammates it does not reach). QMIX's mixer is needed only for training and is not part of a model.

use std::path::Path;

use firefront_sim::policy::Policy;
use firefront_sim::{Env, EnvConfig, EnvError, Observations, UavKind};
use tch::Device;

use crate::backend::Buffer;
use crate::config::TrainConfig;
use crate::error::{LearnError, Result};
use crate::method::Method;
use crate::method::controller::greedy_team;
use crate::net::features::VectorInput;
use crate::net::torch::QNetwork;

pub use crate::model::{CONFIG_FILE, MODEL_FILE, model_serves};

/// Greedy actions of every UAV of `env` from one shared network (MSTA, VDN, QMIX): one batched
/// forward pass over the team, batch norms in inference mode; `input` builds each UAV's vector.
pub fn greedy_actions(net: &QNetwork, input: &VectorInput, env: &Env, obs: &Observations, out: &mut [usize]) {
    greedy_team(Method::Msta, None, input, env, obs, out, |_, images, vectors, rows| {
        net.q_values(images, vectors, rows)
    });
}

/// A trained team: the network(s) of a model directory deployed on every UAV.
#[derive(Debug)]
pub struct QPolicy {
    name: String,
    method: Method,
    /// `act.spread` of the model's config.
    spread: Option<u32>,
    nets: Vec<QNetwork>,
    input: VectorInput,
    kind: UavKind,
    trained_agents: usize,
    observation: firefront_sim::ObservationConfig,
}

impl QPolicy {
    /// Wraps the network(s) trained for `cfg`.
    pub fn new(name: String, nets: Vec<QNetwork>, cfg: &TrainConfig) -> Self {
        Self {
            name,
            method: cfg.method,
            spread: cfg.act.spread,
            nets,
            input: VectorInput::new(cfg),
            kind: cfg.env.uav.kind,
            trained_agents: cfg.env.uav.agents,
            observation: cfg.env.observation.clone(),
        }
    }
}

impl Policy for QPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn needs_observations(&self) -> bool {
        true
    }

    fn reset(&mut self, env: &Env) -> std::result::Result<(), EnvError> {
        let mismatch = |why: String| EnvError::PolicyMismatch { policy: self.name.clone(), why };
        if env.kind() != self.kind || env.config().observation != self.observation {
            return Err(mismatch(format!(
                "trained for {} UAVs with observation {:?}, but the environment has {} UAVs with {:?}: build the \
                 environment from the EnvConfig that load_policy returns",
                self.kind,
                self.observation,
                env.kind(),
                env.config().observation
            )));
        }
        self.method.check_serves(self.trained_agents, env.agents()).map_err(|e| mismatch(e.to_string()))
    }

    fn act(&mut self, env: &Env, obs: Option<&Observations>, actions: &mut [usize]) {
        let obs = obs.expect("QPolicy::needs_observations is true: the caller renders observations");
        let nets = &self.nets;
        greedy_team(self.method, self.spread, &self.input, env, obs, actions, |k, images, vectors, rows| {
            nets[k].q_values(images, vectors, rows)
        });
    }
}

/// Loads a model directory's config and network(s) (one, or one per UAV for INDI).
pub fn load_model(path: &Path, device: Device) -> Result<(TrainConfig, Vec<QNetwork>)> {
    let (cfg, weights) = crate::model::open(path)?;
    let arch = cfg.arch()?;
    let n = cfg.method.networks(cfg.env.uav.agents);
    let vars = crate::train::checkpoint::read_buffers(&weights)?;
    let members = crate::model::members(&vars).map_err(|e| LearnError::corrupt(&weights, e))?;
    if members > 1 {
        return Err(LearnError::config(
            "model",
            format!(
                "{} is an ensemble of {members} models, which runs on the native network only (firefront eval, \
                 firefront.load_policy); load or fine-tune one of its members instead",
                path.display()
            ),
        ));
    }
    let nets = (0..n)
        .map(|k| {
            let net = QNetwork::of(&arch, device);
            crate::backend::torch::load_network(&net, &crate::model::network_vars(&vars, 0, 1, k, n))
                .map_err(|e| LearnError::corrupt(&weights, format!("{e}: the network config differs")))?;
            Ok(net)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((cfg, nets))
}

/// Writes a model directory: the variables of the network(s) (INDI's prefixed `agent<i>.`, as
/// [`crate::dqn::Learner::model_variables`] names them) and the config they were trained with.
/// Each file is written to a temporary name and renamed into place.
pub fn save_model(dir: &Path, cfg: &TrainConfig, vars: &[Buffer]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(LearnError::io(dir))?;
    crate::train::checkpoint::save_buffers(vars, &dir.join(MODEL_FILE))?;
    crate::train::checkpoint::write_atomic(&dir.join(CONFIG_FILE), cfg.to_toml().as_bytes())
}

/// Loads a trained model for deployment, e.g. by `firefront eval --policy PATH --agents N`.
///
/// `path` is a model directory (`model.safetensors` + `config.toml`, e.g. `models/msta-fixed-wing-cpu`
/// or a training run's `OUT/model`) or the `model.safetensors` file in one. Returns the policy
/// and the environment config it was trained in (`uav.agents` is the trained team: 1 for MSTA).
/// The caller must build its environment from that config — its observation preset and UAV
/// kind must match the network — and may change the scenario (fire, wind, …) at will, and
/// `uav.agents` where [`model_serves`] allows it (MSTA, VDN, QMIX: any team size).
pub fn load_policy(path: &Path, device: Device) -> Result<(Box<dyn Policy>, EnvConfig)> {
    let (cfg, net) = load_model(path, device)?;
    let name = crate::model::model_name(&cfg, path);
    let env = cfg.env.clone();
    Ok((Box::new(QPolicy::new(name, net, &cfg)), env))
}

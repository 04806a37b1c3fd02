//! A model directory on libtorch, for the tests that hold the native network to libtorch's
//! (parity) or a checkpoint's networks to a model file's. Deployment has one path, the native
//! network ([`firefront_learn::NativeModel`]); this helper is the libtorch side of the
//! comparisons: it reads a model with the crate's own safetensors reader (as the native model
//! does), loads it into libtorch networks and acts through the same agent controller.

use std::path::Path;

use firefront_learn::config::TrainConfig;
use firefront_learn::error::{LearnError, Result};
use firefront_learn::method::Method;
use firefront_learn::method::controller::greedy_team;
use firefront_learn::model;
use firefront_learn::net::features::VectorInput;
use firefront_learn::net::torch::QNetwork;
use firefront_sim::policy::Policy;
use firefront_sim::{Env, EnvConfig, EnvError, Observations, UavKind};
use tch::Device;

/// Greedy actions of every UAV of `env` from one shared network (MSTA, VDN, QMIX): one batched
/// forward pass over the team, batch norms in inference mode; `input` builds each UAV's vector.
pub fn greedy_actions(net: &QNetwork, input: &VectorInput, env: &Env, obs: &Observations, out: &mut [usize]) {
    greedy_team(Method::Msta, None, input, env, obs, out, |_, images, vectors, rows| {
        net.q_values(images, vectors, rows)
    });
}

/// A trained team on libtorch: the network(s) of a model directory deployed on every UAV.
#[derive(Debug)]
pub struct QPolicy {
    name: String,
    method: Method,
    spread: Option<u32>,
    nets: Vec<QNetwork>,
    input: VectorInput,
    kind: UavKind,
    trained_agents: usize,
    observation: firefront_sim::ObservationConfig,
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
            return Err(mismatch(format!("trained for {} UAVs with another observation", self.kind)));
        }
        self.method.check_serves(self.trained_agents, env.agents()).map_err(|e| mismatch(e.to_string()))
    }

    fn act(&mut self, env: &Env, obs: Option<&Observations>, actions: &mut [usize]) {
        let obs = obs.expect("QPolicy needs observations");
        let nets = &self.nets;
        greedy_team(self.method, self.spread, &self.input, env, obs, actions, |k, images, vectors, rows| {
            nets[k].q_values(images, vectors, rows)
        });
    }
}

/// A model directory's config and network(s) (one, or one per UAV for INDI) on libtorch; `Err`
/// for an ensemble, as for everything the native loader refuses.
pub fn load_model(path: &Path, device: Device) -> Result<(TrainConfig, Vec<QNetwork>)> {
    let (cfg, weights) = model::open(path)?;
    let arch = cfg.arch()?;
    let n = cfg.method.networks(cfg.env.uav.agents);
    let vars = firefront_learn::safetensors::read(&weights)?;
    let members = model::members(&vars).map_err(|e| LearnError::corrupt(&weights, e))?;
    if members > 1 {
        return Err(LearnError::config(
            "model",
            format!("{} is an ensemble of {members} models, which runs on the native network only", path.display()),
        ));
    }
    let nets = (0..n)
        .map(|k| {
            let net = QNetwork::of(&arch, device);
            firefront_learn::backend::torch::load_network(&net, &model::network_vars(&vars, 0, 1, k, n))
                .map_err(|e| LearnError::corrupt(&weights, format!("{e}: the network config differs")))?;
            Ok(net)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((cfg, nets))
}

/// A model directory as a libtorch [`Policy`] and the environment config it was trained in.
pub fn load_policy(path: &Path, device: Device) -> Result<(Box<dyn Policy>, EnvConfig)> {
    let (cfg, nets) = load_model(path, device)?;
    let policy = QPolicy {
        name: model::model_name(&cfg, path),
        method: cfg.method,
        spread: cfg.act.spread,
        nets,
        input: VectorInput::new(&cfg),
        kind: cfg.env.uav.kind,
        trained_agents: cfg.env.uav.agents,
        observation: cfg.env.observation.clone(),
    };
    Ok((Box::new(policy), cfg.env))
}

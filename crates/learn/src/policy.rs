//! Trained Q-networks as [`Policy`]s, and model directories.
//!
//! A **model directory** holds `model.safetensors` (the online network's variables) and
//! `config.toml` (the whole [`TrainConfig`] it was trained with: the network, and the
//! environment whose observation preset and UAV kind the network expects). Training writes one
//! as `OUT/model/` at every checkpoint and `OUT/best-model/` whenever the validation score
//! improves; `models/` ships some.
//!
//! [`load_policy`] loads one for deployment: an MSTA network is deployed as N copies, one per
//! UAV, evaluated in one batched forward pass over the N UAVs' observations. Each copy sees its
//! own image (rendered from the team's shared belief) and the *own* part of its vector
//! observation (what it saw when trained alone).

use std::path::{Path, PathBuf};

use firefront_sim::policy::Policy;
use firefront_sim::{Env, EnvConfig, Observations, UavKind};
use tch::{Device, Tensor};

use crate::config::TrainConfig;
use crate::error::{LearnError, Result};
use crate::features::VectorInput;
use crate::network::{NetShape, QNetwork};

/// File of the network variables in a model directory.
pub const MODEL_FILE: &str = "model.safetensors";
/// File of the training config in a model directory.
pub const CONFIG_FILE: &str = "config.toml";

/// Greedy actions of every UAV of `env` from their rendered observations `obs`: one batched
/// forward pass over the team, batch norms in inference mode; `input` builds each UAV's vector.
pub fn greedy_actions(net: &QNetwork, input: &VectorInput, env: &Env, obs: &Observations, out: &mut [usize]) {
    let ns = net.shape();
    let agents = env.agents();
    let env_shape = env.observation_shape();
    let (il, vl) = (env_shape.image_len(), env_shape.vector_len);
    let images = Tensor::from_slice(&obs.images[..agents * il])
        .view([agents as i64, ns.channels as i64, ns.size as i64, ns.size as i64])
        .to_device(net.device());
    let mut v = Vec::with_capacity(agents * input.len());
    input.fill(&obs.vectors[..agents * vl], vl, env.poses(), &mut v);
    let vectors = Tensor::from_slice(&v).view([agents as i64, ns.vector_len as i64]).to_device(net.device());
    let q = tch::no_grad(|| net.forward(&images, &vectors, false));
    let best: Vec<i64> = Vec::try_from(q.argmax(1, false).to_device(Device::Cpu)).expect("argmax is a 1-d int64 tensor");
    for (o, b) in out.iter_mut().zip(best) {
        *o = b as usize;
    }
}

/// A trained MSTA Q-network deployed on every UAV of a team.
#[derive(Debug)]
pub struct QPolicy {
    name: String,
    net: QNetwork,
    input: VectorInput,
    kind: UavKind,
    observation: firefront_sim::ObservationConfig,
}

impl QPolicy {
    /// Wraps a network trained for `cfg`.
    pub fn new(name: String, net: QNetwork, cfg: &TrainConfig) -> Self {
        Self { name, net, input: VectorInput::new(cfg), kind: cfg.env.uav.kind, observation: cfg.env.observation.clone() }
    }

    /// The network.
    pub fn network(&self) -> &QNetwork {
        &self.net
    }
}

impl Policy for QPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn needs_observations(&self) -> bool {
        true
    }

    fn reset(&mut self, env: &Env) {
        assert!(
            env.kind() == self.kind && env.config().observation == self.observation,
            "policy `{}` was trained for {} UAVs with observation {:?}, but the environment has {} UAVs with {:?}: \
             build the environment from the EnvConfig that load_policy returns",
            self.name,
            self.kind,
            self.observation,
            env.kind(),
            env.config().observation
        );
    }

    fn act(&mut self, env: &Env, obs: Option<&Observations>, actions: &mut [usize]) {
        let obs = obs.expect("QPolicy::needs_observations is true: the caller renders observations");
        greedy_actions(&self.net, &self.input, env, obs, actions);
    }
}

/// The model directory a path names: the directory itself, or the directory of a
/// `model.safetensors` file.
fn model_dir(path: &Path) -> PathBuf {
    if path.is_file() { path.parent().map(Path::to_path_buf).unwrap_or_default() } else { path.to_path_buf() }
}

/// Loads a model directory's config and network.
pub fn load_model(path: &Path, device: Device) -> Result<(TrainConfig, QNetwork)> {
    let dir = model_dir(path);
    let cfg_path = dir.join(CONFIG_FILE);
    let weights = dir.join(MODEL_FILE);
    if !cfg_path.is_file() || !weights.is_file() {
        return Err(LearnError::corrupt(
            &dir,
            format!("a model directory needs `{CONFIG_FILE}` and `{MODEL_FILE}` (as written by `firefront train` in OUT/model/)"),
        ));
    }
    let cfg = TrainConfig::load(&cfg_path)?;
    let env = &cfg.env;
    let shape = NetShape::new(&env.observation, VectorInput::new(&cfg).len(), env.uav.kind);
    let mut net = QNetwork::new(&cfg.network, shape, device);
    crate::checkpoint::load_weights(&mut net, &weights)?;
    Ok((cfg, net))
}

/// Writes a model directory: the network's variables and the config it was trained with.
/// Each file is written to a temporary name and renamed into place.
pub fn save_model(dir: &Path, cfg: &TrainConfig, net: &QNetwork) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(LearnError::io(dir))?;
    crate::checkpoint::save_weights(net, &dir.join(MODEL_FILE))?;
    crate::checkpoint::write_atomic(&dir.join(CONFIG_FILE), cfg.to_toml().as_bytes())
}

/// Loads a trained model for deployment, e.g. by `firefront eval --policy PATH --agents N`.
///
/// `path` is a model directory (`model.safetensors` + `config.toml`, e.g. `models/msta-fixed-wing-cpu`
/// or a training run's `OUT/model`) or the `model.safetensors` file in one. Returns the policy
/// and the environment config it was trained in. The caller must build its environment from that
/// config — its observation preset and UAV kind must match the network — and may change
/// `uav.agents` to deploy N copies (MSTA), and the scenario (fire, wind, …) at will.
pub fn load_policy(path: &Path, device: Device) -> Result<(Box<dyn Policy>, EnvConfig)> {
    let (cfg, net) = load_model(path, device)?;
    let dir = model_dir(path);
    let name = format!(
        "{}:{}",
        cfg.method.name(),
        dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| dir.display().to_string())
    );
    let env = cfg.env.clone();
    Ok((Box::new(QPolicy::new(name, net, &cfg)), env))
}

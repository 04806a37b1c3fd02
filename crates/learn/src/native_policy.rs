//! A trained team on the native network ([`crate::net::native`]), without libtorch: what the
//! Python package (`firefront.load_policy`) and the ONNX export ([`crate::onnx`]) deploy.
//!
//! [`NativeModel`] is a model directory ([`crate::model`]) read into the native network's flat
//! buffers: its config, its [`Arch`] and one [`Weights`] per agent network (INDI: one per UAV).
//! [`NativePolicy`] acts with it as a [`Policy`] through the same agent controller as
//! training's validation ([`greedy_team`]): one batched forward pass per
//! shared network, batch norms in inference mode, the first maximum as the greedy action. Its
//! [`NativePolicy::act_recording`] also hands out each forward pass's inputs and Q-values, for
//! `policy.q_values` and for checking an exported ONNX file.
//!
//! An ensemble ([`crate::model`]: the training seeds of one config in one directory) holds one
//! set of networks per member; each forward pass runs every member's and hands on their mean.

use std::path::Path;
use std::sync::Arc;

use firefront_sim::policy::Policy;
use firefront_sim::{Env, EnvConfig, EnvError, Observations};

use crate::config::TrainConfig;
use crate::error::{LearnError, Result};
use crate::method::controller::greedy_team;
use crate::model;
use crate::net::arch::Arch;
use crate::net::features::VectorInput;
use crate::net::native::{Cache, Mode, Weights};

/// A model directory on the native network.
#[derive(Debug)]
pub struct NativeModel {
    name: String,
    cfg: TrainConfig,
    arch: Arch,
    /// Per ensemble member (one for a single model), its agent network(s).
    nets: Vec<Vec<Weights>>,
    input: VectorInput,
}

impl NativeModel {
    /// Reads the model directory at `path` (or the `model.safetensors` in one); `Err` says
    /// what is missing, invalid, or not runnable natively.
    pub fn load(path: &Path) -> Result<Self> {
        let (cfg, weights) = model::open(path)?;
        let arch = cfg.arch()?;
        let n = cfg.method.networks(cfg.env.uav.agents);
        let vars = crate::safetensors::read(&weights)?;
        let members = model::members(&vars).map_err(|e| LearnError::corrupt(&weights, e))?;
        let nets = (0..members)
            .map(|m| {
                (0..n)
                    .map(|k| {
                        Weights::from_buffers(&arch, &model::network_vars(&vars, m, members, k, n))
                            .map_err(|e| LearnError::corrupt(&weights, format!("{e}: the network config differs")))
                    })
                    .collect::<Result<Vec<_>>>()
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { name: model::model_name(&cfg, path), input: VectorInput::new(&cfg), cfg, arch, nets })
    }

    /// A single model of `cfg` with one set of networks `nets` (one per agent network, as
    /// [`crate::dqn::Learner`]'s units hold them): a learner's networks, deployed.
    pub fn of_networks(cfg: &TrainConfig, nets: Vec<Weights>) -> Result<Self> {
        let name = format!("{}:training", cfg.method.name());
        Ok(Self { name, input: VectorInput::new(cfg), arch: cfg.arch()?, cfg: cfg.clone(), nets: vec![nets] })
    }

    /// Pass buffers for [`Self::q_values`]: one per member and agent network.
    pub fn caches(&self) -> Vec<Vec<Cache>> {
        self.nets.iter().map(|nets| nets.iter().map(|_| Cache::reusing_weights()).collect()).collect()
    }

    /// Agent network `k`'s Q-values `[rows, outputs]` on the input rows (images `[rows, C, S, S]`,
    /// vectors `[rows, V]`), batch norms in inference mode: the mean of the members' Q-values,
    /// summed in member order (one member: its network's, exactly). `caches` from
    /// [`Self::caches`].
    ///
    /// # Panics
    /// Where the inputs are not of the model's shapes (its users check the environment or the
    /// run against the model first).
    pub fn q_values(
        &self,
        k: usize,
        images: &[f32],
        vectors: &[f32],
        rows: usize,
        caches: &mut [Vec<Cache>],
    ) -> Vec<f32> {
        let mut member_q = self.nets.iter().zip(caches.iter_mut()).map(|(nets, caches)| {
            let w = &nets[k];
            let q = self.arch.forward(&w.params, Mode::Running(&w.stats), images, vectors, rows, &mut caches[k]);
            q.expect("inputs of the model's shapes, checked when its environment or run started")
        });
        let mut q = member_q.next().expect("a model has one member or more").to_vec();
        for qm in member_q {
            q.iter_mut().zip(qm).for_each(|(a, b)| *a += b);
        }
        // The mean; x / 1 is x exactly, so a single model's Q-values are its network's.
        let members = self.nets.len() as f32;
        q.iter_mut().for_each(|a| *a /= members);
        q
    }

    /// Ensemble members (1 for a single model; [`crate::model`]): the team acts on the mean of
    /// their Q-values.
    pub fn members(&self) -> usize {
        self.nets.len()
    }

    /// Deploys the model with the spreading rule `spread` instead of its config's `act.spread`
    /// (`None`: each UAV's argmax): a deployment choice, the network unchanged. `Err` where the
    /// method has no such rule (JOINT) or `spread` is out of range, naming `act.spread`.
    pub fn with_spread(mut self, spread: Option<u32>) -> Result<Self> {
        let mut cfg = self.cfg.clone();
        cfg.act.spread = spread;
        cfg.validate()?;
        self.cfg = cfg;
        Ok(self)
    }

    /// Deploys the model with the belief rule `rule` instead of its config's `act.belief`
    /// (`None`: the world's `sensor.belief`).
    pub fn with_belief(mut self, rule: Option<firefront_sim::belief::BeliefRule>) -> Self {
        self.cfg.act.belief = rule;
        self
    }

    /// The report name, `method:directory`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The config it was trained with (`env.uav.agents`: the trained team, 1 for MSTA).
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }

    /// The agent network's architecture.
    pub fn arch(&self) -> &Arch {
        &self.arch
    }

    /// The agent networks' weights: one, or one per UAV (INDI); of the first member of an
    /// ensemble ([`Self::members`]).
    pub fn weights(&self) -> &[Weights] {
        &self.nets[0]
    }

    /// The layout of each UAV's vector input.
    pub fn input(&self) -> &VectorInput {
        &self.input
    }

    /// Whether an environment of `env` fits the model: its UAV type and observation config
    /// those it was trained with, a team size it serves; `Err` names the mismatch.
    pub fn check_env(&self, env: &EnvConfig) -> Result<()> {
        let trained = &self.cfg.env;
        if env.uav.kind != trained.uav.kind {
            return Err(LearnError::config(
                "uav.kind",
                format!("the model `{}` was trained for {} UAVs, not {}", self.name, trained.uav.kind, env.uav.kind),
            ));
        }
        if env.observation != trained.observation {
            return Err(LearnError::config(
                "observation",
                format!(
                    "the model `{}` was trained on observations {:?}, the environment renders {:?}: build the \
                     environment from the model's config (observation size and scales)",
                    self.name, trained.observation, env.observation
                ),
            ));
        }
        crate::model::check_grid(&self.cfg, env, &format!("the model `{}`", self.name))?;
        if self.cfg.method == crate::method::Method::Joint {
            crate::method::joint::check_fixed_team(env)?;
        }
        self.cfg.method.check_serves(trained.uav.agents, env.uav.agents)
    }
}

/// A [`NativeModel`] deployed on every UAV of a team.
#[derive(Debug)]
pub struct NativePolicy {
    model: Arc<NativeModel>,
    caches: Vec<Vec<Cache>>,
}

/// One forward pass of [`NativePolicy::act_recording`]: agent network `net`'s input rows and
/// their Q-values.
#[derive(Debug, Clone, PartialEq)]
pub struct Pass {
    /// The agent network (0, or the UAV for INDI).
    pub net: usize,
    /// Input rows.
    pub rows: usize,
    /// Images `[rows, C, S, S]`.
    pub images: Vec<f32>,
    /// Vector inputs `[rows, V]` ([`crate::net::features`]).
    pub vectors: Vec<f32>,
    /// Q-values `[rows, outputs]`.
    pub q: Vec<f32>,
}

impl NativePolicy {
    /// Deploys `model` (shared between the policies of worker threads).
    pub fn new(model: Arc<NativeModel>) -> Self {
        let caches = model.caches();
        Self { model, caches }
    }

    /// The deployed model.
    pub fn model(&self) -> &NativeModel {
        &self.model
    }

    /// The greedy actions of every UAV of `env` from their observations `obs` into `actions`,
    /// and, with `record`, each forward pass ([`Pass`]) in the controller's order: one pass
    /// over every UAV for a shared network, one per UAV for INDI, one joint row for JOINT.
    pub fn act_recording(
        &mut self,
        env: &Env,
        obs: &Observations,
        actions: &mut [usize],
        mut record: Option<&mut Vec<Pass>>,
    ) {
        let (model, caches) = (&*self.model, &mut self.caches);
        let cfg = &model.cfg;
        greedy_team(cfg.method, cfg.act.spread, &model.input, env, obs, actions, |k, images, vectors, rows| {
            let q = model.q_values(k, images, vectors, rows, caches);
            if let Some(passes) = record.as_deref_mut() {
                passes.push(Pass { net: k, rows, images: images.to_vec(), vectors: vectors.to_vec(), q: q.clone() });
            }
            q
        });
    }
}

impl Policy for NativePolicy {
    fn name(&self) -> String {
        self.model.name.clone()
    }

    fn needs_observations(&self) -> bool {
        true
    }

    fn reset(&mut self, env: &Env) -> std::result::Result<(), EnvError> {
        (self.model.check_env(env.config()))
            .map_err(|e| EnvError::PolicyMismatch { policy: self.model.name.clone(), why: e.to_string() })
    }

    fn act(&mut self, env: &Env, obs: Option<&Observations>, actions: &mut [usize]) {
        let obs = obs.expect("NativePolicy::needs_observations is true: the caller renders observations");
        self.act_recording(env, obs, actions, None);
    }
}

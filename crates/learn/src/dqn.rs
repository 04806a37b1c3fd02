//! Double deep Q-learning (SPEC §6, paper §IV), top to bottom.
//!
//! ```text
//! online Q, target Q ← same random init;  replay ← empty;  frames ← 0
//! for each training episode (seed from the training range):
//!     s ← env.reset(seed)
//!     for t = 0 … 319:
//!         ε ← schedule(frames)
//!         a ← random action with probability ε (episode's exploration stream), else argmax_a Q(s, a)
//!         s', r ← env.step(a);  replay ← (s, a, r, s');  frames += 1
//!         every 1 / replay_ratio frames once frames ≥ learning_starts:      (gradient step)
//!             for each learner (INDI: one per UAV; the other methods: one):
//!                 sample B transitions (n-step: s → s' k ≤ n steps later, r = Σ γ^j r_j)
//!                 a*_i ← argmax_a Q_online(o'_i, a) for each UAV i                (double Q-learning)
//!                 y ← r + γ^k · (1 − terminal) · mix_target(Q_target(o'_i, a*_i) over i; state s')
//!                                                     (truncation at 320 is not terminal: y bootstraps)
//!                 minimise Huber(mix(Q_online(o_i, a_i) over i; state s) − y) with Adam
//!                 every target_update_every gradient steps: Q_target ← Q_online, mix_target ← mix
//! ```
//!
//! What differs between the methods of paper Table 3 is delegated to their pieces
//! ([`crate::method`]): whose observations a network sees and how (the agent controller,
//! [`crate::controller`]: per UAV, or the joint observation with joint actions), how the UAVs'
//! values are mixed ([`crate::mixer`]: none, sum, QMIX), and how many learners and replay
//! memories there are (INDI: one per UAV).

use firefront_sim::seeds::{self, EXPLORATION_STREAM};
use firefront_sim::{Env, Observations};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Reduction, Tensor};

use crate::adam::Adam;
use crate::config::{Backend, TrainConfig};
use crate::controller::{NetInputs, action_indices, greedy_team};
use crate::error::{LearnError, Result};
use crate::features::VectorInput;
use crate::method::{Agents, Replays};
use crate::mixer::TeamMixer;
use crate::native::{NativeLearner, StepBatch, StepConfig, adam::Hyper};
use crate::network::{NetShape, QNetwork};
use crate::replay::{Batch, ReplayMemory};
use crate::schedule;
use crate::state::StateShape;

/// Stream of the replay sampler's generator (seeded by the run seed); learner `u` of INDI
/// uses `REPLAY_STREAM + u`.
const REPLAY_STREAM: u64 = 11;

/// What one training episode produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStats {
    /// The episode's score (eq. 5, lower is better).
    pub score: f64,
    /// Sum of the (unscaled) team rewards.
    pub team_return: f64,
    /// Mean Huber loss over the episode's gradient steps (NaN if none).
    pub loss: f64,
    /// Mean Q(s, a) of the sampled transitions over the episode's gradient steps (NaN if none).
    pub q_mean: f64,
    /// Gradient steps taken during the episode.
    pub grad_steps: u64,
    /// ε at the end of the episode.
    pub epsilon: f64,
}

/// Double-DQN targets `y = r + γ^k (1 − terminal) · mix(Q_target(s'_i, argmax_a Q_online(s'_i, a)))`
/// for `B` transitions of `n` Q-values each (UAVs, or 1 for one UAV or a joint action): the Q
/// tables are `[B · n, A]` (UAV-minor), rewards, discounts `γ^k` (`k` steps to `s'`: 1 in the
/// paper, see `n_step`) and terminal flags `[B]`, the result `[B]`. Each UAV's next action is
/// its own argmax under the online network (double Q-learning); `mixer` (the target copy)
/// combines the UAVs' values, with the next global state for QMIX.
#[allow(clippy::too_many_arguments)]
pub fn double_dqn_targets(
    mixer: &TeamMixer,
    q_next_online: &Tensor,
    q_next_target: &Tensor,
    next_state: Option<&Tensor>,
    rewards: &Tensor,
    terminal: &Tensor,
    discounts: &Tensor,
    n: i64,
) -> Tensor {
    let a_star = q_next_online.argmax(1, true);
    let q_next = mixer.mix(&q_next_target.gather(1, &a_star, false).view([-1, n]), next_state);
    rewards + (1.0 - terminal) * q_next * discounts
}

/// One learner: a network with its target, optimiser, replay memory and sampler. INDI has one
/// per UAV; the other methods one (whose optimiser also trains QMIX's mixer).
#[derive(Debug)]
pub struct Unit {
    /// Prefix of this learner's variables in files: `""`, or `agent{i}.` for INDI.
    pub prefix: String,
    /// The online network (the one acting and being trained).
    pub online: QNetwork,
    /// The target network.
    pub target: QNetwork,
    /// Adam state.
    pub adam: Adam,
    params: Vec<(String, Tensor)>,
    /// The replay memory.
    pub replay: ReplayMemory,
    /// Generator of replay sampling.
    pub rng: ChaCha8Rng,
    batch: Batch,
    /// With `dqn.backend = "native"`: the native copy of the networks and of Adam's moments,
    /// which the gradient steps run on.
    native: Option<Box<NativeUnit>>,
}

/// A unit's native learner and the buffers of its vector inputs.
#[derive(Debug)]
struct NativeUnit {
    net: NativeLearner,
    vectors: Vec<f32>,
    next_vectors: Vec<f32>,
}

impl Unit {
    /// Adam's moments as checkpoint tensors (`m.<param>`, `v.<param>`), from whichever backend
    /// holds them.
    pub fn adam_state(&self) -> Vec<(String, Tensor)> {
        match &self.native {
            Some(n) => n.net.moments(&self.prefix),
            None => self.adam.state(),
        }
    }

    /// Reloads the native learner (if any) from the libtorch networks and Adam.
    fn reload_native(&mut self) -> Result<()> {
        if let Some(n) = &mut self.native {
            n.net
                .reload(&self.online, &self.target, &self.adam.state(), &self.prefix)
                .map_err(|e| LearnError::config("dqn.backend", e.to_string()))?;
        }
        Ok(())
    }
}

/// The learner: its unit(s), the mixer, counters.
#[derive(Debug)]
pub struct Learner {
    /// The run's config.
    pub cfg: TrainConfig,
    device: Device,
    /// Layout of the network's vector input (per UAV).
    pub input: VectorInput,
    /// The learners: one, or one per UAV (INDI).
    pub units: Vec<Unit>,
    /// The online mixer (QMIX's network, VDN's sum, or none).
    pub mixer: TeamMixer,
    /// The target mixer.
    pub target_mixer: TeamMixer,
    /// Frames (environment steps) played.
    pub frames: u64,
    /// Gradient steps taken (per learner: INDI's learners step together).
    pub grad_steps: u64,
    /// Fractional gradient steps owed (replay ratio accumulator).
    pub credit: f64,
}

impl Learner {
    /// A fresh learner for a validated `cfg`. Seeds libtorch with the run seed.
    pub fn new(cfg: &TrainConfig, device: Device) -> Result<Self> {
        if cfg.dqn.backend == Backend::Native && device != Device::Cpu {
            return Err(LearnError::config(
                "dqn.backend",
                format!(
                    "\"native\" computes on the CPU; training on {device:?} needs backend = \"tch\" (or --device cpu)"
                ),
            ));
        }
        tch::manual_seed(cfg.seed as i64);
        let env = &cfg.env;
        let parts = cfg.method.parts();
        let agents = env.uav.agents;
        let input = VectorInput::new(cfg);
        let shape = NetShape::of_run(cfg, &input);
        let state = StateShape {
            height: env.fire.height,
            width: env.fire.width,
            pool: cfg.mixer.state_pool,
            agents,
            kind: env.uav.kind,
        };
        let mixer = TeamMixer::new(parts.mixer, &cfg.mixer, agents, state.len(), device);
        let mut target_mixer = TeamMixer::new(parts.mixer, &cfg.mixer, agents, state.len(), device);
        target_mixer.copy_from(&mixer)?;
        let n_units = if parts.agents == Agents::PerUav { agents } else { 1 };
        let d = &cfg.dqn;
        let mut units = Vec::with_capacity(n_units);
        for u in 0..n_units {
            let online = QNetwork::new(&cfg.network, shape, device);
            let mut target = QNetwork::new(&cfg.network, shape, device);
            target.copy_from(&online)?;
            let prefix = if n_units > 1 { format!("agent{u}.") } else { String::new() };
            let mut params: Vec<(String, Tensor)> =
                online.named_parameters().into_iter().map(|(n, t)| (format!("{prefix}{n}"), t)).collect();
            if u == 0 {
                params.extend(mixer.named_variables().into_iter().filter(|(_, t)| t.requires_grad()));
            }
            let mut adam = Adam::new(&params, d.learning_rate, d.adam_beta1, d.adam_beta2, d.adam_eps);
            adam.delay(|n| !n.starts_with("mixer."), cfg.train.mixer_warmup_steps as i64);
            let mut replay = ReplayMemory::new(env, cfg.replay.capacity, cfg.replay.keyframe_every);
            replay = match parts.replays {
                Replays::Team => replay,
                Replays::PerUav => replay.with_view(u),
                Replays::TeamWithState => replay.with_state(state),
            }
            .with_cache(cfg.replay.cache_mib.saturating_mul(1 << 20));
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
            rng.set_stream(REPLAY_STREAM + u as u64);
            units.push(Unit {
                prefix,
                online,
                target,
                adam,
                params,
                replay,
                rng,
                batch: Batch::default(),
                native: None,
            });
        }
        if d.backend == Backend::Native {
            let arch = cfg.native_arch()?;
            for u in &mut units {
                let net = NativeLearner::new(arch.clone());
                u.native = Some(Box::new(NativeUnit { net, vectors: Vec::new(), next_vectors: Vec::new() }));
                u.reload_native()?;
            }
        }
        Ok(Self { cfg: cfg.clone(), device, input, units, mixer, target_mixer, frames: 0, grad_steps: 0, credit: 0.0 })
    }

    /// The device of the networks.
    pub fn device(&self) -> Device {
        self.device
    }

    /// ε now.
    pub fn epsilon(&self) -> f64 {
        schedule::epsilon(&self.cfg.exploration, self.frames)
    }

    /// The online agent network(s), as a deployed team uses them.
    pub fn nets(&self) -> Vec<&QNetwork> {
        self.units.iter().map(|u| &u.online).collect()
    }

    /// Trainable scalars of the networks and the mixer.
    pub fn parameter_count(&self) -> i64 {
        self.units.iter().map(|u| u.params.iter().map(|(_, t)| t.numel() as i64).sum::<i64>()).sum()
    }

    /// Bytes of all replay memories per stored team step.
    pub fn replay_bytes_per_transition(&self) -> f64 {
        self.units.iter().map(|u| u.replay.bytes_per_transition()).sum()
    }

    /// Bytes of all replay memories when full.
    pub fn replay_bytes(&self) -> usize {
        self.units.iter().map(|u| u.replay.bytes()).sum()
    }

    /// Bytes of all replay memories' render caches when full (0 without one).
    pub fn replay_cache_bytes(&self) -> usize {
        self.units.iter().map(|u| u.replay.cache_bytes()).sum()
    }

    /// Plays one training episode of `seed` in `env` (the training environment), storing every
    /// transition and taking the gradient steps the replay ratio calls for.
    pub fn play_episode(&mut self, env: &mut Env, seed: u64, obs: &mut Observations) -> Result<EpisodeStats> {
        let mut explore = seeds::stream(seed, EXPLORATION_STREAM);
        let n_actions = env.n_actions();
        let agents = env.agents();
        let mut actions = vec![0usize; agents];
        env.reset(seed);
        for u in &mut self.units {
            u.replay.push_reset(env);
        }
        let (mut team_return, mut loss_sum, mut q_sum, mut steps) = (0.0, 0.0, 0.0, 0u64);
        while !env.is_over() {
            // ε-greedy: the greedy forward pass (and the render) only when not exploring.
            let eps = self.epsilon();
            if explore.random::<f64>() < eps {
                for a in actions.iter_mut() {
                    *a = explore.random_range(0..n_actions);
                }
            } else {
                env.observe(obs)?;
                self.greedy(env, obs, &mut actions);
            }
            let info = env.step(&actions)?;
            team_return += info.reward as f64;
            let reward = (info.reward as f64 * self.cfg.dqn.reward_scale) as f32;
            for u in &mut self.units {
                u.replay.push_step(env, &actions, reward);
            }
            self.frames += 1;
            if self.frames >= self.cfg.dqn.learning_starts {
                self.credit += self.cfg.dqn.replay_ratio;
                while self.credit >= 1.0 {
                    self.credit -= 1.0;
                    if let Some((loss, q)) = self.train_step() {
                        loss_sum += loss;
                        q_sum += q;
                        steps += 1;
                    }
                }
            }
        }
        let mean = |s: f64| if steps > 0 { s / steps as f64 } else { f64::NAN };
        Ok(EpisodeStats {
            score: env.score(),
            team_return,
            loss: mean(loss_sum),
            q_mean: mean(q_sum),
            grad_steps: steps,
            epsilon: self.epsilon(),
        })
    }

    /// The greedy actions of every UAV of `env` from their observations `obs` under the online
    /// network(s), as [`greedy_team`] computes them; with the native backend on the native
    /// copies of those networks (the same weights, the same maths to fp32 rounding).
    pub fn greedy(&mut self, env: &Env, obs: &Observations, out: &mut [usize]) {
        if self.units[0].native.is_none() {
            return greedy_team(self.cfg.method, &self.nets(), &self.input, env, obs, out);
        }
        let shape = env.observation_shape();
        let (il, vl, agents) = (shape.image_len(), shape.vector_len, env.agents());
        // One batch of all UAVs on the shared network, or UAV i on learner i (INDI).
        let per_unit = if self.cfg.method.parts().agents == Agents::PerUav { 1 } else { agents };
        for u in 0..agents / per_unit {
            let uavs = u * per_unit..(u + 1) * per_unit;
            let native = self.units[u].native.as_mut().expect("every unit is native or none");
            native.vectors.clear();
            self.input.fill(
                &obs.vectors[uavs.start * vl..uavs.end * vl],
                vl,
                &env.poses()[uavs.clone()],
                &mut native.vectors,
            );
            let images = &obs.images[uavs.start * il..uavs.end * il];
            native
                .net
                .greedy(images, &native.vectors, uavs.len(), &mut out[uavs])
                .expect("observations fit the network of their own config");
        }
    }

    /// One gradient step of every learner on a sampled batch each; returns the (Huber loss,
    /// mean mixed Q(s, a)) averaged over the learners, or `None` while the memories hold fewer
    /// than a batch of transitions.
    pub fn train_step(&mut self) -> Option<(f64, f64)> {
        let (bsz, n_step, gamma) = (self.cfg.dqn.batch_size, self.cfg.dqn.n_step, self.cfg.dqn.gamma);
        for u in &mut self.units {
            if u.replay.len() < bsz + 1 || !u.replay.sample(bsz, n_step, gamma, &mut u.rng, &mut u.batch) {
                return None;
            }
        }
        let (mut loss_sum, mut q_sum) = (0.0, 0.0);
        for k in 0..self.units.len() {
            let (loss, q_mean) = if self.units[k].native.is_some() { self.native_step(k) } else { self.tch_step(k) };
            loss_sum += loss;
            q_sum += q_mean;
        }
        self.grad_steps += 1;
        if self.grad_steps.is_multiple_of(self.cfg.dqn.target_update_every) {
            for u in &mut self.units {
                u.target.copy_from(&u.online).expect("online and target share one config");
                if let Some(n) = &mut u.native {
                    n.net.update_target();
                }
            }
            self.target_mixer.copy_from(&self.mixer).expect("online and target mixers share one config");
        }
        let n = self.units.len() as f64;
        Some((loss_sum / n, q_sum / n))
    }

    /// Learner `k`'s gradient step on libtorch; returns the Huber loss and the mean mixed Q(s, a).
    fn tch_step(&mut self, k: usize) -> (f64, f64) {
        let (loss, q_mean) = self.loss_on_batch(k);
        let unit = &mut self.units[k];
        Adam::zero_grad(&mut unit.params);
        loss.backward();
        if self.grad_steps < self.cfg.train.mixer_warmup_steps {
            // Mixer warm-up: Adam leaves the agent network alone (`Adam::delay`); without its
            // gradients the clipping norm is the mixer's.
            for (name, p) in &unit.params {
                if !name.starts_with("mixer.") {
                    let _ = p.grad().zero_();
                }
            }
        }
        let clip = self.cfg.dqn.grad_clip_norm;
        let scale = if clip > 0.0 {
            let norm = Adam::grad_norm(&unit.params);
            if norm > clip { clip / norm } else { 1.0 }
        } else {
            1.0
        };
        unit.adam.update(&unit.params, scale);
        (loss.double_value(&[]), q_mean)
    }

    /// Learner `k`'s gradient step on the native network ([`crate::native::step`]), the online
    /// weights then written into its `QNetwork`; returns what [`Self::tch_step`] does.
    fn native_step(&mut self, k: usize) -> (f64, f64) {
        let d = &self.cfg.dqn;
        let cfg = StepConfig {
            adam: Hyper { lr: self.units[k].adam.lr, beta1: d.adam_beta1, beta2: d.adam_beta2, eps: d.adam_eps },
            huber_delta: d.huber_delta,
            grad_clip_norm: d.grad_clip_norm,
        };
        let unit = &mut self.units[k];
        let b = &unit.batch;
        let (bs, n) = (b.size, b.agents);
        let rows = bs * n;
        let vl = unit.replay.observation_shape().vector_len;
        let il = unit.online.shape().channels * unit.online.shape().size * unit.online.shape().size;
        let native = unit.native.as_mut().expect("native_step runs on native units");
        native.vectors.clear();
        self.input.fill(&b.vectors[..rows * vl], vl, &b.poses[..rows], &mut native.vectors);
        native.next_vectors.clear();
        self.input.fill(&b.next_vectors[..rows * vl], vl, &b.next_poses[..rows], &mut native.next_vectors);
        let batch = StepBatch {
            per_transition: n,
            images: &b.images[..rows * il],
            vectors: &native.vectors,
            next_images: &b.next_images[..rows * il],
            next_vectors: &native.next_vectors,
            actions: &b.actions[..rows],
            rewards: &b.rewards[..bs],
            terminal: &b.terminal[..bs],
            discounts: &b.discounts[..bs],
        };
        unit.adam.step += 1;
        // The batch comes from the learner's own replay and the network from its own config.
        let out = native.net.step(&batch, &cfg, unit.adam.step).expect("the sampled batch fits the network");
        native
            .net
            .online
            .store(&native.net.arch, &unit.online)
            .expect("the native and libtorch networks share one config");
        out
    }

    /// The Huber loss of learner `k`'s current batch (with the graph for backpropagation) and
    /// the mean mixed Q(s, a).
    fn loss_on_batch(&self, k: usize) -> (Tensor, f64) {
        let unit = &self.units[k];
        let b = &unit.batch;
        let joint = self.cfg.method.parts().agents == Agents::Joint;
        let vl = unit.replay.observation_shape().vector_len;
        let (bs, n) = (b.size, b.agents);
        // Q-values per transition: one per UAV, or one for the joint action.
        let nq = if joint { 1 } else { n as i64 };
        let to = |v: &[f32], dims: &[i64]| Tensor::from_slice(v).view(dims).to_device(self.device);
        let x = NetInputs::new(&self.input, joint, bs, n, &b.images, &b.vectors, vl, &b.poses, &unit.online);
        let x_next =
            NetInputs::new(&self.input, joint, bs, n, &b.next_images, &b.next_vectors, vl, &b.next_poses, &unit.online);
        let actions = action_indices(joint, &b.actions, bs, n, self.cfg.env.uav.kind.n_actions(), self.device);
        let rewards = to(&b.rewards, &[bs as i64]);
        let terminal = to(&b.terminal, &[bs as i64]);
        let discounts = to(&b.discounts, &[bs as i64]);
        let sl = unit.replay.state_len() as i64;
        let (state, next_state) = if sl > 0 {
            (Some(to(&b.states, &[bs as i64, sl])), Some(to(&b.next_states, &[bs as i64, sl])))
        } else {
            (None, None)
        };

        // Q(s, a) of each UAV's own action (or of the joint action), mixed into the value being
        // learnt: [B].
        // Batch norm in training mode (batch statistics, running ones updated) unless frozen,
        // as during QMIX's mixer warm-up, when the agent network must not change at all.
        let warming_up = self.grad_steps < self.cfg.train.mixer_warmup_steps;
        let q = unit.online.forward(&x.images, &x.vectors, !(self.cfg.train.freeze_batch_norm || warming_up));
        let q_chosen = q.gather(1, &actions, false).view([bs as i64, nq]);
        let q_sa = self.mixer.mix(&q_chosen, state.as_ref());
        // Targets, without gradient. Each UAV's next action is its own argmax (double Q).
        let y = tch::no_grad(|| {
            let q_next_online = unit.online.forward(&x_next.images, &x_next.vectors, false);
            let q_next_target = unit.target.forward(&x_next.images, &x_next.vectors, false);
            double_dqn_targets(
                &self.target_mixer,
                &q_next_online,
                &q_next_target,
                next_state.as_ref(),
                &rewards,
                &terminal,
                &discounts,
                nq,
            )
        });
        let loss = q_sa.huber_loss(&y, Reduction::Mean, self.cfg.dqn.huber_delta);
        let q_mean = q_sa.detach().mean(Kind::Float).double_value(&[]);
        (loss, q_mean)
    }

    /// Every online variable of the learner under its file name (INDI's networks prefixed
    /// `agent{i}.`, QMIX's mixer `mixer.`).
    pub fn online_variables(&self) -> Vec<(String, Tensor)> {
        let mut v = crate::checkpoint::prefixed_variables(&self.nets());
        v.extend(self.mixer.named_variables());
        v
    }

    /// Every target variable, named like [`Self::online_variables`].
    pub fn target_variables(&self) -> Vec<(String, Tensor)> {
        let nets: Vec<&QNetwork> = self.units.iter().map(|u| &u.target).collect();
        let mut v = crate::checkpoint::prefixed_variables(&nets);
        v.extend(self.target_mixer.named_variables());
        v
    }

    /// Re-collects the parameter handles and reloads the native learners (after the online
    /// weights, the targets or Adam's moments were replaced in place).
    pub fn refresh_params(&mut self) -> Result<()> {
        for (k, u) in self.units.iter_mut().enumerate() {
            let mut params: Vec<(String, Tensor)> =
                u.online.named_parameters().into_iter().map(|(n, t)| (format!("{}{n}", u.prefix), t)).collect();
            if k == 0 {
                params.extend(self.mixer.named_variables().into_iter().filter(|(_, t)| t.requires_grad()));
            }
            u.params = params;
            u.reload_native()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_dqn_target_by_hand() {
        // Two transitions, three actions.
        let q_online = Tensor::from_slice(&[1.0f32, 5.0, 2.0, 0.5, 0.1, 0.9]).view([2, 3]);
        let q_target = Tensor::from_slice(&[10.0f32, 20.0, 30.0, 40.0, 50.0, 60.0]).view([2, 3]);
        let rewards = Tensor::from_slice(&[1.0f32, 2.0]);
        let terminal = Tensor::from_slice(&[0.0f32, 1.0]);
        let discounts = Tensor::from_slice(&[0.9f32, 0.9]);
        let y = double_dqn_targets(&TeamMixer::None, &q_online, &q_target, None, &rewards, &terminal, &discounts, 1);
        let y: Vec<f32> = Vec::try_from(y).unwrap();
        // Row 0: online argmax = action 1 → target 20 → 1 + 0.9 · 20 = 19.
        // Row 1: terminal → 2. (A truncated step has terminal = 0 and bootstraps like row 0.)
        assert!((y[0] - 19.0).abs() < 1e-5, "{y:?}");
        assert!((y[1] - 2.0).abs() < 1e-6, "{y:?}");
        // Not the vanilla max over the target (which would be 30 → 28).
        assert!((y[0] - 28.0).abs() > 1.0);
    }

    #[test]
    fn vdn_target_is_the_sum_of_per_uav_double_q_targets() {
        // Two transitions of three UAVs, two actions; rows are UAV-minor.
        #[rustfmt::skip]
        let online = [1.0f32, 2.0,   3.0, 0.0,   0.5, 0.6,     // transition 0: argmax 1, 0, 1
                      9.0, 1.0,   0.0, 4.0,   2.0, 2.5]; // transition 1: argmax 0, 1, 1
        #[rustfmt::skip]
        let target = [10.0f32, 20.0,   30.0, 40.0,   50.0, 60.0,
                      1.0, 2.0,   3.0, 4.0,   5.0, 6.0];
        let q_online = Tensor::from_slice(&online).view([6, 2]);
        let q_target = Tensor::from_slice(&target).view([6, 2]);
        let rewards = Tensor::from_slice(&[1.0f32, -1.0]);
        let terminal = Tensor::from_slice(&[0.0f32, 0.0]);
        let discounts = Tensor::from_slice(&[0.5f32, 0.25]);
        let y = double_dqn_targets(&TeamMixer::Sum, &q_online, &q_target, None, &rewards, &terminal, &discounts, 3);
        let y: Vec<f32> = Vec::try_from(y).unwrap();
        // Per UAV: online argmax, its target value; summed over the UAVs, then discounted.
        let want0 = 1.0 + 0.5 * (20.0 + 30.0 + 60.0);
        let want1 = -1.0 + 0.25 * (1.0 + 4.0 + 6.0);
        assert!((y[0] - want0).abs() < 1e-4 && (y[1] - want1).abs() < 1e-4, "{y:?}");
        // Not the sum of per-UAV maxima of the target (vanilla DQN): 20 + 40 + 60.
        assert!((y[0] - (1.0 + 0.5 * 120.0)).abs() > 1.0);
    }
}

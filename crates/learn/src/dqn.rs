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
//!             sample B transitions
//!             a* ← argmax_a Q_online(s', a)                                  (double Q-learning)
//!             y ← r + γ · (1 − terminal) · Q_target(s', a*)                  (truncation at 320 is
//!                                                                             not terminal: y bootstraps)
//!             minimise Huber(Q_online(s, a) − y) with Adam
//!             every target_update_every gradient steps: Q_target ← Q_online
//! ```
//!
//! What differs between the methods of paper Table 3 is delegated to [`Method`]: how the
//! chosen Q-values are mixed ([`Method::mix`]) and what the network's vector input holds.

use firefront_sim::seeds::{self, EXPLORATION_STREAM};
use firefront_sim::{Env, Observations};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::{Device, Kind, Reduction, Tensor};

use crate::adam::Adam;
use crate::config::TrainConfig;
use crate::error::Result;
use crate::features::VectorInput;
use crate::method::Method;
use crate::network::{NetShape, QNetwork};
use crate::policy::greedy_actions;
use crate::replay::{Batch, ReplayMemory};
use crate::schedule;

/// Stream of the replay sampler's generator (seeded by the run seed).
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

/// Double-DQN targets `y = r + γ^k (1 − terminal) · mix_i Q_target(s'_i, argmax_a Q_online(s'_i, a))`
/// for `B` transitions of `agents` UAVs each: the Q tables are `[B · agents, A]` (UAV-minor),
/// rewards, discounts `γ^k` (`k` steps to `s'`: 1 in the paper, see `n_step`) and terminal
/// flags `[B]`, the result `[B]`. Each UAV's next action is its own
/// argmax under the online network (double Q-learning); `method` mixes the UAVs' values.
pub fn double_dqn_targets(
    method: Method,
    q_next_online: &Tensor,
    q_next_target: &Tensor,
    rewards: &Tensor,
    terminal: &Tensor,
    discounts: &Tensor,
    agents: i64,
) -> Tensor {
    let a_star = q_next_online.argmax(1, true);
    let q_next = method.mix(&q_next_target.gather(1, &a_star, false).view([-1, agents]));
    rewards + (1.0 - terminal) * q_next * discounts
}

/// The learner: networks, optimiser, replay memory and counters.
#[derive(Debug)]
pub struct Learner {
    /// The run's config.
    pub cfg: TrainConfig,
    device: Device,
    /// Layout of the network's vector input.
    pub input: VectorInput,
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
    /// Frames (environment steps) played.
    pub frames: u64,
    /// Gradient steps taken.
    pub grad_steps: u64,
    /// Fractional gradient steps owed (replay ratio accumulator).
    pub credit: f64,
}

impl Learner {
    /// A fresh learner for a validated `cfg`. Seeds libtorch with the run seed.
    pub fn new(cfg: &TrainConfig, device: Device) -> Result<Self> {
        cfg.method.check_implemented()?;
        tch::manual_seed(cfg.seed as i64);
        let env = &cfg.env;
        let input = VectorInput::new(cfg);
        let shape = NetShape::new(&env.observation, input.len(), env.uav.kind);
        let online = QNetwork::new(&cfg.network, shape, device);
        let mut target = QNetwork::new(&cfg.network, shape, device);
        target.copy_from(&online)?;
        let params = online.named_parameters();
        let d = &cfg.dqn;
        let adam = Adam::new(&params, d.learning_rate, d.adam_beta1, d.adam_beta2, d.adam_eps);
        let replay = ReplayMemory::new(env, cfg.replay.capacity, cfg.replay.keyframe_every);
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        rng.set_stream(REPLAY_STREAM);
        Ok(Self {
            cfg: cfg.clone(),
            device,
            input,
            online,
            target,
            adam,
            params,
            replay,
            rng,
            batch: Batch::default(),
            frames: 0,
            grad_steps: 0,
            credit: 0.0,
        })
    }

    /// The device of the networks.
    pub fn device(&self) -> Device {
        self.device
    }

    /// ε now.
    pub fn epsilon(&self) -> f64 {
        schedule::epsilon(&self.cfg.exploration, self.frames)
    }

    /// Plays one training episode of `seed` in `env` (the training environment), storing every
    /// transition and taking the gradient steps the replay ratio calls for.
    pub fn play_episode(&mut self, env: &mut Env, seed: u64, obs: &mut Observations) -> Result<EpisodeStats> {
        let mut explore = seeds::stream(seed, EXPLORATION_STREAM);
        let n_actions = env.n_actions();
        let agents = env.agents();
        let mut actions = vec![0usize; agents];
        env.reset(seed);
        self.replay.push_reset(env);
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
                greedy_actions(&self.online, &self.input, env, obs, &mut actions);
            }
            let info = env.step(&actions)?;
            team_return += info.reward as f64;
            self.replay.push_step(env, &actions, (info.reward as f64 * self.cfg.dqn.reward_scale) as f32);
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

    /// One gradient step on a sampled batch; returns (Huber loss, mean Q(s, a)), or `None`
    /// while the memory holds fewer than a batch of transitions.
    pub fn train_step(&mut self) -> Option<(f64, f64)> {
        let bsz = self.cfg.dqn.batch_size;
        if self.replay.len() < bsz + 1 || !self.replay.sample(bsz, self.cfg.dqn.n_step, self.cfg.dqn.gamma, &mut self.rng, &mut self.batch) {
            return None;
        }
        let (loss, q_mean) = self.loss_on_batch();
        Adam::zero_grad(&mut self.params);
        loss.backward();
        let clip = self.cfg.dqn.grad_clip_norm;
        let scale = if clip > 0.0 {
            let norm = Adam::grad_norm(&self.params);
            if norm > clip { clip / norm } else { 1.0 }
        } else {
            1.0
        };
        self.adam.update(&self.params, scale);
        self.grad_steps += 1;
        if self.grad_steps.is_multiple_of(self.cfg.dqn.target_update_every) {
            self.target.copy_from(&self.online).expect("online and target share one config");
        }
        Some((loss.double_value(&[]), q_mean))
    }

    /// The Huber loss of the current batch (with the graph for backpropagation) and the mean
    /// Q(s, a).
    fn loss_on_batch(&self) -> (Tensor, f64) {
        let b = &self.batch;
        let shape = self.replay.observation_shape();
        let n = b.agents as i64;
        let (rows, c, s) = (b.size as i64 * n, shape.channels as i64, shape.size as i64);
        let to = |v: &[f32], dims: &[i64]| Tensor::from_slice(v).view(dims).to_device(self.device);
        let net_vlen = self.input.len() as i64;
        let input = |v: &[f32], poses: &[firefront_sim::Pose]| {
            let mut out = Vec::with_capacity(rows as usize * net_vlen as usize);
            self.input.fill(v, shape.vector_len, poses, &mut out);
            out
        };
        let images = to(&b.images, &[rows, c, s, s]);
        let next_images = to(&b.next_images, &[rows, c, s, s]);
        let vectors = to(&input(&b.vectors, &b.poses), &[rows, net_vlen]);
        let next_vectors = to(&input(&b.next_vectors, &b.next_poses), &[rows, net_vlen]);
        let actions = Tensor::from_slice(&b.actions).view([rows, 1]).to_device(self.device);
        let rewards = to(&b.rewards, &[b.size as i64]);
        let terminal = to(&b.terminal, &[b.size as i64]);
        let discounts = to(&b.discounts, &[b.size as i64]);
        let method: Method = self.cfg.method;

        // Q(s, a) of each UAV's own action, mixed into the value being learnt: [B].
        let q = self.online.forward(&images, &vectors, true);
        let q_chosen = q.gather(1, &actions, false).view([b.size as i64, n]);
        let q_sa = method.mix(&q_chosen);
        // Targets, without gradient. Each UAV's next action is its own argmax (double Q).
        let y = tch::no_grad(|| {
            let q_next_online = self.online.forward(&next_images, &next_vectors, false);
            let q_next_target = self.target.forward(&next_images, &next_vectors, false);
            double_dqn_targets(method, &q_next_online, &q_next_target, &rewards, &terminal, &discounts, n)
        });
        let loss = q_sa.huber_loss(&y, Reduction::Mean, self.cfg.dqn.huber_delta);
        let q_mean = q_sa.detach().mean(Kind::Float).double_value(&[]);
        (loss, q_mean)
    }

    /// Re-collects the parameter handles (after the online weights were replaced in place).
    pub fn refresh_params(&mut self) {
        self.params = self.online.named_parameters();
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
        let y = double_dqn_targets(Method::Msta, &q_online, &q_target, &rewards, &terminal, &discounts, 1);
        let y: Vec<f32> = Vec::try_from(y).unwrap();
        // Row 0: online argmax = action 1 → target 20 → 1 + 0.9 · 20 = 19.
        // Row 1: terminal → 2. (A truncated step has terminal = 0 and bootstraps like row 0.)
        assert!((y[0] - 19.0).abs() < 1e-5, "{y:?}");
        assert!((y[1] - 2.0).abs() < 1e-6, "{y:?}");
        // Not the vanilla max over the target (which would be 30 → 28).
        assert!((y[0] - 28.0).abs() > 1.0);
    }
}

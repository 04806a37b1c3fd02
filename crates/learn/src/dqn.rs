//! Double deep Q-learning (SPEC §6, paper §IV), top to bottom.
//!
//! ```text
//! online Q, target Q ← same random init;  replay ← empty;  frames ← 0
//! for each training episode (seed from the training range):
//!     s ← env.reset(seed)
//!     demo ← with probability demo.share (the episode seed's stream, sizes demo.sizes)
//!     for t = 0 … 319:
//!         ε ← schedule(frames)
//!         a ← if demo, the heuristic's team action; else with probability ε (episode's exploration
//!             stream) an exploring action, else argmax_a Q(s, a)
//!             (per UAV; with act.spread in index order, keeping the UAVs apart)
//!             (exploring: the heuristic's team action with probability exploration.heuristic, else random)
//!         s', r ← env.step(a);  replay ← (s, a, r, s', demo);  frames += 1
//!         every 1 / replay_ratio frames once frames ≥ learning_starts:      (gradient step)
//!             for each learner (INDI: one per UAV; the other methods: one):
//!                 sample B transitions (n-step: s → s' k ≤ n steps later, r = Σ γ^j r_j)
//!                 a*_i ← argmax_a Q_online(o'_i, a) for each UAV i                (double Q-learning)
//!                 y ← r + γ^k · (1 − terminal) · mix_target(Q_target(o'_i, a*_i) over i; state s')
//!                                                     (truncation at 320 is not terminal: y bootstraps)
//!                 minimise Huber(mix(Q_online(o_i, a_i) over i; state s) − y) with Adam
//!                     (learning rate × min(1, step / warmup_steps) with dqn.warmup_steps)
//!                     + λ · mean_i demo · (max_a [Q_online(o_i, a) + l · (a ≠ a_i)] − Q_online(o_i, a_i))
//!                                                     (DQfD's margin: demonstrations only)
//!                     + λ_d(step) · mean over present i and all a of
//!                         Huber(Q_online(o_i, a) − Q_teacher(o_i, a))     (distillation: [distill] only)
//!                 every target_update_every gradient steps: Q_target ← Q_online, mix_target ← mix
//! ```
//!
//! What differs between the methods of paper Table 3 is delegated to their pieces
//! ([`crate::method`]): whose observations a network sees and how (the agent controller,
//! [`crate::method::controller`]: per UAV, or the joint observation with joint actions), how the UAVs'
//! values are mixed ([`crate::net::torch::mixer`]: none, sum, QMIX), and how many learners and replay
//! memories there are (INDI: one per UAV). The networks, the mixer and the optimiser of each
//! learner are a [`QLearner`] ([`crate::backend`]: libtorch or native, chosen once here), which
//! takes the gradient step on the batch this file prepares.

use firefront_sim::policy::{Heuristic, Policy};
use firefront_sim::seeds::{self, EXPLORATION_STREAM};
use firefront_sim::{Env, Observations};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tch::Device;

use crate::backend::{self, Buffer, QLearner, StepBatch, StepConfig, UnitState};
use crate::config::TrainConfig;
use crate::distill::Teacher;
use crate::error::Result;
use crate::method::controller::{greedy_team, output_actions};
use crate::method::state::StateShape;
use crate::method::{Agents, Replays};
use crate::native_policy::NativeModel;
use crate::net::features::VectorInput;
use crate::replay::{Batch, ReplayMemory};
use crate::train::schedule;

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
    /// Whether the heuristic played it (a demonstration, `demo.share`).
    pub demonstration: bool,
}

/// One learner: its networks, mixer and optimiser ([`QLearner`]), replay memory and sampler.
/// INDI has one per UAV; the other methods one.
#[derive(Debug)]
pub struct Unit {
    /// Prefix of this learner's variables in files: `""`, or `agent{i}.` for INDI.
    pub prefix: String,
    /// The networks, mixer and optimiser.
    pub q: Box<dyn QLearner>,
    /// The replay memories: one per team size of the run ([`TrainConfig::team_sizes`], in its
    /// order; one without a team-size curriculum).
    pub replays: Vec<ReplayMemory>,
    /// Generator of replay sampling.
    pub rng: ChaCha8Rng,
    batch: Batch,
    /// The sampled batch's network inputs: vectors, next vectors, output indices of the actions.
    vectors: Vec<f32>,
    next_vectors: Vec<f32>,
    actions: Vec<i64>,
    /// The rows the teacher teaches (`distill.linked_only`); empty: every present row.
    taught: Vec<f32>,
}

impl Unit {
    /// The batch of its last gradient step (empty before the first).
    pub fn last_batch(&self) -> &Batch {
        &self.batch
    }

    /// The unit's state under its file names (`prefix` applied; moments `m.<prefix><name>`).
    pub fn state(&self) -> UnitState {
        let mut s = self.q.export();
        for b in s.online.iter_mut().chain(&mut s.target) {
            b.name.insert_str(0, &self.prefix);
        }
        for b in &mut s.moments {
            b.name.insert_str(2, &self.prefix);
        }
        s
    }

    /// Replaces the unit's state by `s`, named as [`Self::state`] names it.
    pub fn set_state(&mut self, s: &UnitState) -> std::result::Result<(), String> {
        self.q.import(&s.of_prefix(&self.prefix))
    }
}

/// The learner: its unit(s) and counters.
#[derive(Debug)]
pub struct Learner {
    /// The run's config.
    pub cfg: TrainConfig,
    device: Device,
    /// Layout of the network's vector input (per UAV).
    pub input: VectorInput,
    /// The learners: one, or one per UAV (INDI).
    pub units: Vec<Unit>,
    /// Frames (environment steps) played.
    pub frames: u64,
    /// Gradient steps taken (per learner: INDI's learners step together).
    pub grad_steps: u64,
    /// Fractional gradient steps owed (replay ratio accumulator).
    pub credit: f64,
    /// The run's threads beyond the calling one (`train.threads` > 1): the replay sampling's
    /// tasks and the native networks' passes run on them; `None`: one thread, the calling one.
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    /// Distillation's teacher (`[distill]`); `None`: SPEC §6's loss alone.
    teacher: Option<Teacher>,
}

impl Learner {
    /// A fresh learner for a validated `cfg`, its networks on the backend that `dqn.backend`
    /// gives for `device`, initialised from the run seed.
    pub fn new(cfg: &TrainConfig, device: Device) -> Result<Self> {
        let env = &cfg.env;
        let parts = cfg.method.parts();
        let pool = (cfg.train.threads > 1).then(|| backend::native::thread_pool(cfg.train.threads));
        let teacher = Teacher::load(cfg)?;
        if teacher.is_some() && cfg.backend_on(device)? != crate::config::Backend::Native {
            return Err(crate::error::LearnError::config(
                "distill.teacher",
                "distillation runs on the native backend: set dqn.backend = \"native\" (on the CPU)",
            ));
        }
        let nets = backend::build(cfg, device, pool.as_ref())?;
        let n_units = nets.len();
        let units = nets
            .into_iter()
            .enumerate()
            .map(|(u, q)| {
                let replays = (cfg.team_sizes().into_iter())
                    .map(|n| {
                        let mut env = env.clone();
                        env.uav.agents = n;
                        let replay = ReplayMemory::new(&env, cfg.replay.capacity, cfg.replay.keyframe_every);
                        match parts.replays {
                            Replays::Team => replay,
                            Replays::PerUav => replay.with_view(u),
                            Replays::TeamWithState => {
                                replay.with_state(StateShape { agents: n, ..StateShape::of_run(cfg) })
                            }
                        }
                        .with_cache(cfg.replay.cache_mib.saturating_mul(1 << 20))
                    })
                    .collect();
                let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
                rng.set_stream(REPLAY_STREAM + u as u64);
                let prefix = crate::model::agent_prefix(u, n_units);
                let (vectors, next_vectors, actions, taught) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
                Unit { prefix, q, replays, rng, batch: Batch::default(), vectors, next_vectors, actions, taught }
            })
            .collect();
        Ok(Self {
            cfg: cfg.clone(),
            device,
            input: VectorInput::new(cfg),
            units,
            frames: 0,
            grad_steps: 0,
            credit: 0.0,
            pool,
            teacher,
        })
    }

    /// The run's pool of threads (`train.threads` > 1), on which sampling and the native
    /// networks' passes run; `None` at one thread.
    pub fn pool(&self) -> Option<std::sync::Arc<rayon::ThreadPool>> {
        self.pool.clone()
    }

    /// Distillation's teacher, by name (`[distill]`); `None` without one.
    pub fn teacher(&self) -> Option<&str> {
        self.teacher.as_ref().map(Teacher::name)
    }

    /// The device of the networks.
    pub fn device(&self) -> Device {
        self.device
    }

    /// ε now.
    pub fn epsilon(&self) -> f64 {
        schedule::epsilon(&self.cfg.exploration, self.frames)
    }

    /// Trainable scalars of the networks and the mixer.
    pub fn parameter_count(&self) -> i64 {
        self.units.iter().map(|u| u.q.parameter_count() as i64).sum()
    }

    /// Bytes of all replay memories per stored team step.
    pub fn replay_bytes_per_transition(&self) -> f64 {
        self.units.iter().flat_map(|u| &u.replays).map(|r| r.bytes_per_transition()).sum()
    }

    /// Bytes of all replay memories when full.
    pub fn replay_bytes(&self) -> usize {
        self.units.iter().flat_map(|u| &u.replays).map(|r| r.bytes()).sum()
    }

    /// Bytes of all replay memories' render caches when full (0 without one).
    pub fn replay_cache_bytes(&self) -> usize {
        self.units.iter().flat_map(|u| &u.replays).map(|r| r.cache_bytes()).sum()
    }

    /// Plays one training episode of `seed` in `env` (the training environment, with one of
    /// the run's team sizes), storing every transition in that size's replay memory and taking
    /// the gradient steps the replay ratio calls for.
    pub fn play_episode(&mut self, env: &mut Env, seed: u64, obs: &mut Observations) -> Result<EpisodeStats> {
        self.play(env, seed, obs, true)
    }

    /// Plays one episode of `seed` as [`Self::play_episode`] does (ε of the current frame count,
    /// demonstrations, exploration) and stores its transitions, but neither counts its frames
    /// nor takes a gradient step: how a run resumed from a light checkpoint refills its replay
    /// memories with the resumed policy ([`crate::train::checkpoint::load_light`]).
    pub fn refill_episode(&mut self, env: &mut Env, seed: u64, obs: &mut Observations) -> Result<EpisodeStats> {
        self.play(env, seed, obs, false)
    }

    /// Frames stored in each replay memory, learner by learner, size by size.
    pub fn replay_lens(&self) -> Vec<u64> {
        self.units.iter().flat_map(|u| &u.replays).map(|r| r.len() as u64).collect()
    }

    fn play(&mut self, env: &mut Env, seed: u64, obs: &mut Observations, learn: bool) -> Result<EpisodeStats> {
        let mut explore = seeds::stream(seed, EXPLORATION_STREAM);
        let n_actions = env.n_actions();
        let agents = env.agents();
        let memory = (self.cfg.team_sizes().iter().position(|&n| n == agents)).ok_or_else(|| {
            crate::error::LearnError::config(
                "train.team_sizes",
                format!("{agents} UAVs is not one of the run's team sizes"),
            )
        })?;
        let mut actions = vec![0usize; agents];
        let share = self.cfg.exploration.heuristic;
        let demo = self.cfg.demo.is_demonstration(agents, seed);
        // Stateless between steps (its front and targets are scratch), so a resumed run is exact.
        let mut guide = (share > 0.0 || demo).then(Heuristic::default);
        env.reset(seed);
        for u in &mut self.units {
            u.replays[memory].push_reset(env);
        }
        let (mut team_return, mut loss_sum, mut q_sum, mut steps) = (0.0, 0.0, 0.0, 0u64);
        while !env.is_over() {
            // ε-greedy: the greedy forward pass (and the render) only when not exploring.
            let eps = self.epsilon();
            if let (true, Some(h)) = (demo, guide.as_mut()) {
                h.act(env, None, &mut actions);
            } else if explore.random::<f64>() < eps {
                // Without a guide no extra draw: SPEC §6's stream, unchanged.
                match guide.as_mut() {
                    Some(h) if explore.random::<f64>() < share => h.act(env, None, &mut actions),
                    _ => actions.iter_mut().for_each(|a| *a = explore.random_range(0..n_actions)),
                }
            } else {
                env.observe(obs)?;
                self.greedy(env, obs, &mut actions);
            }
            let info = env.step(&actions)?;
            team_return += info.reward as f64;
            let reward = (info.reward as f64 * self.cfg.dqn.reward_scale) as f32;
            for u in &mut self.units {
                u.replays[memory].push_step(env, &actions, reward, demo);
            }
            if !learn {
                continue;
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
            demonstration: demo,
        })
    }

    /// The greedy actions of every UAV of `env` from their observations `obs` under the online
    /// network(s), as [`greedy_team`] computes them.
    pub fn greedy(&mut self, env: &Env, obs: &Observations, out: &mut [usize]) {
        let units = &mut self.units;
        greedy_team(self.cfg.method, self.cfg.act.spread, &self.input, env, obs, out, |k, images, vectors, rows| {
            units[k].q.q_values(images, vectors, rows)
        });
    }

    /// The online networks as a deployed model ([`NativeModel`]), whose
    /// [`crate::native_policy::NativePolicy`] acts as [`Self::greedy`] does, bit for bit, from
    /// any number of threads at once (the validation episodes in parallel), with the run's
    /// threads; `None` unless every unit is on the native backend, or with one thread.
    pub fn greedy_copies(&self) -> Option<(std::sync::Arc<rayon::ThreadPool>, std::sync::Arc<NativeModel>)> {
        let pool = self.pool.clone()?;
        let nets = self.units.iter().map(|u| u.q.native_online()).collect::<Option<Vec<_>>>()?;
        let model = NativeModel::of_networks(&self.cfg, nets).ok()?;
        Some((pool, std::sync::Arc::new(model)))
    }

    /// One gradient step of every learner on a sampled batch each; returns the (Huber loss,
    /// mean mixed Q(s, a)) averaged over the learners, or `None` while the memories hold fewer
    /// than a batch of transitions. With several team sizes, step `k` samples memory
    /// `k mod sizes`, or the next one in turn that holds a batch.
    pub fn train_step(&mut self) -> Option<(f64, f64)> {
        let (bsz, n_step, gamma) = (self.cfg.dqn.batch_size, self.cfg.dqn.n_step, self.cfg.dqn.gamma);
        let mut used = Vec::with_capacity(self.units.len());
        let pool = self.pool.as_deref();
        for u in &mut self.units {
            let n = u.replays.len();
            let first = (self.grad_steps % n as u64) as usize;
            let k = (0..n).map(|i| (first + i) % n).find(|&k| {
                let r = &mut u.replays[k];
                r.len() > bsz && r.sample_on(pool, bsz, n_step, gamma, &mut u.rng, &mut u.batch)
            })?;
            used.push(k);
        }
        let mut step = StepConfig::of(&self.cfg);
        step.distill_weight = self.cfg.distill.weight_at(self.grad_steps);
        if self.cfg.dqn.warmup_steps > 0 {
            step.lr *= ((self.grad_steps + 1) as f64 / self.cfg.dqn.warmup_steps as f64).min(1.0);
        }
        let joint = self.cfg.method.parts().agents == Agents::Joint;
        let n_actions = self.cfg.env.uav.kind.n_actions();
        let (mut loss_sum, mut q_sum) = (0.0, 0.0);
        for (u, k) in self.units.iter_mut().zip(used) {
            let b = &u.batch;
            let (bs, n) = (b.size, b.agents);
            let rows = bs * n;
            let replay = &u.replays[k];
            let vl = replay.observation_shape().vector_len;
            let il = replay.observation_shape().image_len();
            let sl = replay.state_len();
            // Under restricted communication only the teammates each UAV reached are present.
            u.vectors.clear();
            self.input.fill(&b.vectors[..rows * vl], vl, &b.poses[..rows], present(&b.reach), &mut u.vectors);
            u.next_vectors.clear();
            let next = present(&b.next_reach);
            self.input.fill(&b.next_vectors[..rows * vl], vl, &b.next_poses[..rows], next, &mut u.next_vectors);
            u.actions.clear();
            output_actions(joint, &b.actions, bs, n, n_actions, &mut u.actions);
            let images = &b.images[..rows * il];
            let teacher = match &mut self.teacher {
                Some(t) if step.distill_weight > 0.0 => t.q_values(self.pool.as_ref(), images, &u.vectors, rows),
                _ => Vec::new(),
            };
            u.taught.clear();
            if self.cfg.distill.linked_only && !teacher.is_empty() && !b.reach.is_empty() {
                // A row is taught where its UAV's teammate flags are all set.
                let taught =
                    b.reach[..rows * replay.reach_len()].chunks(replay.reach_len()).map(|f| f.iter().all(|&f| f));
                u.taught.extend(taught.map(|t| f32::from(u8::from(t))));
            }
            let batch = StepBatch {
                per_transition: if joint { 1 } else { n },
                images,
                vectors: &u.vectors,
                next_images: &b.next_images[..rows * il],
                next_vectors: &u.next_vectors,
                actions: &u.actions,
                rewards: &b.rewards[..bs],
                terminal: &b.terminal[..bs],
                discounts: &b.discounts[..bs],
                states: &b.states[..bs * sl],
                next_states: &b.next_states[..bs * sl],
                demo: &b.demo[..bs],
                present: &b.present,
                next_present: &b.next_present,
                teacher: &teacher,
                taught: &u.taught,
            };
            let s = u.q.step(&batch, &step);
            loss_sum += s.loss;
            q_sum += s.q_mean;
        }
        self.grad_steps += 1;
        if self.grad_steps.is_multiple_of(self.cfg.dqn.target_update_every) {
            for u in &mut self.units {
                u.q.sync_target();
            }
        }
        let n = self.units.len() as f64;
        Some((loss_sum / n, q_sum / n))
    }

    /// Every unit's state under its file names (INDI's networks prefixed `agent{i}.`, QMIX's
    /// mixer `mixer.`), in unit order.
    pub fn states(&self) -> Vec<UnitState> {
        self.units.iter().map(Unit::state).collect()
    }

    /// The online agent network variables, as a model directory holds them (the mixer is only
    /// for training).
    pub fn model_variables(&self) -> Vec<Buffer> {
        self.states().into_iter().flat_map(|s| s.online).filter(|b| !b.name.starts_with("mixer.")).collect()
    }

    /// The online agent network(s) as libtorch networks on the CPU, as a deployed team uses them.
    pub fn networks(&self) -> Vec<crate::net::torch::QNetwork> {
        (0..self.units.len()).map(|k| self.network_of(k, false)).collect()
    }

    /// Unit `k`'s online (or target) agent network as a libtorch network on the CPU.
    pub fn network_of(&self, k: usize, target: bool) -> crate::net::torch::QNetwork {
        let net = crate::net::torch::QNetwork::of(&self.cfg.arch().expect("a validated config"), Device::Cpu);
        let s = self.units[k].q.export();
        crate::backend::torch::load_network(&net, if target { &s.target } else { &s.online }).expect("its own network");
        net
    }
}

/// A batch's teammate flags as [`VectorInput::fill`] takes them: `None` (every block present)
/// when the batch has none (perfect communication).
fn present(flags: &[bool]) -> Option<&[bool]> {
    (!flags.is_empty()).then_some(flags)
}

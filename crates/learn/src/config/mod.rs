//! The training configuration: one TOML file describes a whole run.
//!
//! `Default` is the **paper preset** (SPEC §6, paper Table 4) for MSTA with the fixed-wing:
//! the paper's Q-network on the 2 × 100 × 100 observation, replay of 800 000 transitions,
//! batch 128, γ = 0.9, Adam at 3·10⁻⁴, target update every 1000 gradient steps and the ε schedule
//! 1 → 0.1 → 0 over 80 000 / 800 000 / 3 200 000 frames. Every field's doc comment below is its
//! reference documentation; unknown keys are rejected by the parser and out-of-range values by
//! [`TrainConfig::validate`], both naming the key. The `[env]` table is the simulator's
//! [`EnvConfig`] with its sub-tables (`[env.fire]`, `[env.uav]`, `[env.observation]`, …).
//!
//! This file is the schema; `validate.rs` checks a config across its fields, `derived.rs` derives
//! what a config implies (the network's architecture, the parameter count); the network
//! sections live beside the network (`net/config.rs`) and are re-exported here.

use std::path::Path;

use firefront_sim::{EnvConfig, UavKind};
use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};
use crate::method::Method;
pub use crate::net::config::{MixerConfig, NetworkConfig, Teammates};
pub use derived::MAX_PARAMETERS;

mod derived;
mod validate;

/// Double deep Q-learning (SPEC §6, paper §IV).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DqnConfig {
    /// Discount factor γ in `[0, 1)` (paper: 0.9).
    pub gamma: f64,
    /// Steps `n` of the n-step return in the target, `r_t + γ r_{t+1} + … + γ^{n−1} r_{t+n−1} +
    /// γ^n max Q(s_{t+n})`, cut short at the episode's end (ours; paper: 1, one-step targets).
    /// Rewards reach decisions `n` times faster; the price is a bias from the exploratory
    /// actions inside the window.
    pub n_step: usize,
    /// Adam learning rate (paper: 3·10⁻⁴).
    pub learning_rate: f64,
    /// Adam β₁.
    pub adam_beta1: f64,
    /// Adam β₂.
    pub adam_beta2: f64,
    /// Adam ε (numerical stabiliser of the update's denominator).
    pub adam_eps: f64,
    /// Transitions per gradient step (paper: 128).
    pub batch_size: usize,
    /// Gradient steps between hard copies of the online network into the target network
    /// (paper: 1000).
    pub target_update_every: u64,
    /// Replay ratio: gradient steps per environment step (frame); fractions spread evenly, e.g.
    /// 0.25 is one gradient step every 4 frames (ours; the paper does not say, 1.0 is the
    /// common DQN-library default of one update per step).
    pub replay_ratio: f64,
    /// Frames played before the first gradient step (ours).
    pub learning_starts: u64,
    /// Learning-rate warm-up (ours): gradient step `k` (from 1) uses
    /// `learning_rate · min(1, k / warmup_steps)`. For fine-tuning (`train.init_from`): Adam's
    /// moments start at zero, so its first steps are full-size whatever the gradient, and they
    /// undo a trained network before the moments settle (docs/learning.md). 0: none.
    #[serde(skip_serializing_if = "is_zero")]
    pub warmup_steps: u64,
    /// Threshold δ of the Huber loss on the TD error.
    pub huber_delta: f64,
    /// Rewards are multiplied by this before learning (1.0: the raw count of newly detected
    /// burning cells).
    pub reward_scale: f64,
    /// Clip the gradient's global L2 norm to this value; 0 disables clipping (paper: none).
    pub grad_clip_norm: f64,
    /// What computes the learner's networks ([`crate::backend`]): `"auto"` (the default: the
    /// native CPU network on the CPU, libtorch on a CUDA device), `"tch"` (libtorch, any device)
    /// or `"native"` (ours: [`crate::net::native`], the same maths in Rust on the CPU, for every
    /// method; refused on a CUDA device and with `train.freeze_batch_norm`, with no silent
    /// fallback). The backends agree to fp32 rounding, not bit for bit: a shipped config names
    /// the backend its model was trained with, so that it reproduces exactly. Checkpoints and
    /// model files are the same on both, so a run may resume on the other backend.
    pub backend: Backend,
}

/// Which implementation computes the learner's networks (`dqn.backend`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Native on the CPU, libtorch on CUDA.
    #[default]
    Auto,
    /// libtorch through tch.
    Tch,
    /// The native CPU network of [`crate::net::native`].
    Native,
}

impl Default for DqnConfig {
    fn default() -> Self {
        Self {
            gamma: 0.9,
            n_step: 1,
            learning_rate: 3e-4,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            batch_size: 128,
            target_update_every: 1000,
            replay_ratio: 1.0,
            learning_starts: 10_000,
            warmup_steps: 0,
            huber_delta: 1.0,
            reward_scale: 1.0,
            grad_clip_norm: 0.0,
            backend: Backend::Auto,
        }
    }
}

/// The ε-greedy exploration schedule (SPEC §6): ε = `start` for the first `hold_frames`
/// frames, linear to `mid` at `mid_frames`, linear to `end` at `end_frames`, then `end`.
/// A frame is one environment step of the training environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExplorationConfig {
    /// Initial ε (paper: 1).
    pub start: f64,
    /// Frames during which ε stays at `start` (paper: 80 000).
    pub hold_frames: u64,
    /// ε reached at `mid_frames` (paper: 0.1).
    pub mid: f64,
    /// Frame at which ε reaches `mid` (paper: 800 000).
    pub mid_frames: u64,
    /// Final ε (paper: 0).
    pub end: f64,
    /// Frame at which ε reaches `end` (paper: 3 200 000).
    pub end_frames: u64,
    /// Ours: the share of exploring steps on which the team takes the front-following
    /// heuristic's actions (`--policy heuristic`) instead of uniformly random ones, so that the
    /// replay memory holds transitions of a team spread along the front (issue 18). In [0, 1];
    /// 0 is SPEC §6's uniform exploration.
    pub heuristic: f64,
}

impl Default for ExplorationConfig {
    fn default() -> Self {
        Self {
            start: 1.0,
            hold_frames: 80_000,
            mid: 0.1,
            mid_frames: 800_000,
            end: 0.0,
            end_frames: 3_200_000,
            heuristic: 0.0,
        }
    }
}

/// The replay memory (see [`crate::replay`] for its compact storage).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    /// Transitions kept; the oldest are overwritten (paper: 800 000).
    pub capacity: usize,
    /// A full belief/coverage snapshot is stored every this many steps of an episode; the
    /// frames in between store only what their sensors measured. Larger is smaller and slower
    /// to sample.
    pub keyframe_every: usize,
    /// Ours: memory (MiB) for keeping each frame's rendered observation once it has been
    /// sampled, so that later samplings copy it instead of rebuilding and rendering the frame
    /// again (bit-identical; a frame is sampled `2 · batch_size · replay_ratio` times on average
    /// while it is held, 16 in the CPU configs). Used only where the whole capacity fits: `capacity ×
    /// sampled UAVs × image floats × 4` bytes, plus QMIX's global state; the CPU presets' 16 × 16
    /// images need 4 KiB per UAV and frame, the paper's 2 × 100 × 100 80 KiB (never fits). 0 turns
    /// it off. Pages are taken as frames are first sampled, and the cache is not checkpointed.
    pub cache_mib: usize,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self { capacity: 800_000, keyframe_every: 32, cache_mib: 4096 }
    }
}

/// Length of the run, validation, logging and checkpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Training episodes (paper: ≈ 9 000 for one UAV; 10 000 × 320 frames = the 3.2 M frames of
    /// the ε schedule).
    pub episodes: u64,
    /// Greedy validation every this many episodes (0: never), on the first `eval_episodes`
    /// seeds of the validation range (never the test seeds).
    pub eval_every: u64,
    /// Validation episodes per evaluation.
    pub eval_episodes: usize,
    /// UAVs deployed in validation (MSTA: copies of the one trained network).
    pub eval_agents: usize,
    /// Validation team sizes (SPEC §9, ours): each validation plays its `eval_episodes` with
    /// every one of these team sizes, the best model is chosen on the mean of their All, and
    /// `train.csv`'s validation columns are the means over the sizes. Empty: `eval_agents` alone.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub eval_sizes: Vec<usize>,
    /// Team-size curriculum (SPEC §9, ours; paper §VIII: cooperation learned "for an increasing
    /// number of agents"): besides `env.uav.agents`, the team sizes a training episode may have.
    /// Each episode's size is drawn uniformly from `env.uav.agents` and these, by a generator of
    /// the episode's own seed (so a resumed run draws the same); each size keeps a replay memory
    /// of `replay.capacity` team transitions, and the gradient steps sample them in turn. Empty:
    /// every episode has `env.uav.agents` UAVs. VDN, or QMIX with `mixer.per_agent`, with
    /// `network.teammates = "deep-sets"` or `"attention"` only (one network and a mixer that
    /// serve any team size). Cannot change on `--resume`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub team_sizes: Vec<usize>,
    /// Training over a distribution of worlds (SPEC §10, ours): scenario files
    /// (`scenarios/`, [`firefront_sim::scenario`]) with weights, e.g.
    /// `scenarios = [{ file = "scenarios/nominal.toml", weight = 1 }, { file = "scenarios/train/links.toml", weight = 2 }]`.
    /// Each training episode draws one world by the weights from the episode seed's own
    /// stream, then the world's ranges from the same seed ([`crate::train::worlds`]); each
    /// applies over `env`, whose UAV type, team, grid, footprint, observation and episode it may
    /// not change. Validation then plays its seeds in the same mixture (each validation seed
    /// draws its world as a training seed does) and in `env` itself, and the model is chosen on
    /// the mean of both. The files are kept in `OUT/worlds/`; cannot change on `--resume`, nor
    /// be combined with `firefront train --scenario`. A relative path is taken from the working
    /// directory. Empty: every episode in `env`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub scenarios: Vec<ScenarioShare>,
    /// Widening domain randomisation over `train.scenarios` (issue 34, ours; curriculum DR): the
    /// first file's world is where the run starts, and every other world's weight grows in
    /// proportion to the episode's index `e` (from 0) up to its full weight at `e =
    /// widen_episodes`: weight × min(1, e / widen_episodes), the first world's weight fixed. So
    /// episode 0 plays the first world only, and from episode `widen_episodes` on each episode
    /// draws its world exactly as without the schedule (the same draw from the same stream).
    /// Validation always plays the whole mixture. Needs at least two worlds; cannot change on
    /// `--resume`. 0: every world at its full weight from the first episode (uniform DR).
    #[serde(skip_serializing_if = "is_zero")]
    pub widen_episodes: u64,
    /// A checkpoint (and `model/`) is written every this many episodes and at the end; a
    /// resumed run loses at most this many episodes.
    pub checkpoint_every: u64,
    /// Threads of the learner (`--threads` overrides): libtorch's intra-op threads; on both
    /// backends the threads that the replay sampling rebuilds and renders a batch's frames on
    /// (in tasks of batch positions fixed by the batch size, [`crate::replay`]); and on the
    /// native backend those that the network's forward and backward passes run their tasks on
    /// (images and columns, split by the shapes only, never by this count,
    /// [`crate::net::native::net`]), so that a run gives the same models, logs and checkpoints,
    /// bit for bit, at any thread count; libtorch's results may depend on it. On the native
    /// backend the validation episodes also run on them, in tasks of two seeds each, on copies
    /// of the networks that act as the learner does. The training episodes' environment steps
    /// and acting stay on one thread.
    pub threads: usize,
    /// Curriculum (paper §VIII, ours): start the agent network(s) of a team method from this
    /// trained MSTA model directory (same network and observation config, same UAV kind),
    /// instead of a random initialisation. Inputs the MSTA network lacks (the other UAVs' part
    /// of the vector) start with zero weights, so the first Q-values are the MSTA network's.
    /// Or fine-tuning: a VDN or QMIX run from a VDN or QMIX model of the same network config
    /// (e.g. a team trained under perfect communication, trained on under restriction; or a VDN
    /// team trained on with QMIX's mixer), every agent variable copied. A relative path is taken from the working directory. Ignored when resuming.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub init_from: Option<std::path::PathBuf>,
    /// With `init_from`: multiplies the loaded network's output layer (weights and bias), so
    /// every Q-value, by this factor; greedy actions are unchanged. An MSTA network estimates
    /// one UAV's return, and VDN's `Σ_i Q_i` of N copies over-estimates the team's
    /// (docs/learning.md): a factor below 1 starts the sum nearer the team value. 1: unchanged.
    #[serde(skip_serializing_if = "is_one")]
    pub init_scale: f64,
    /// Batch norm normalises with its running statistics in the training pass too and never
    /// updates them (as when deployed): for fine-tuning (`init_from`), where the running
    /// statistics of the solo MSTA data would drift towards the team's (docs/learning.md). No
    /// effect without `network.batch_norm`; libtorch only (`dqn.backend = "tch"`).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub freeze_batch_norm: bool,
}

/// One world of `train.scenarios`: a scenario file and its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioShare {
    /// The scenario file (TOML, SPEC §10).
    pub file: std::path::PathBuf,
    /// Its weight (> 0): the share of episodes it gets is its weight over the sum of weights.
    pub weight: f64,
}

fn is_zero(x: &u64) -> bool {
    *x == 0
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            episodes: 10_000,
            eval_every: 100,
            eval_episodes: 20,
            eval_agents: 3,
            eval_sizes: Vec::new(),
            team_sizes: Vec::new(),
            scenarios: Vec::new(),
            widen_episodes: 0,
            checkpoint_every: 50,
            threads: 1,
            init_from: None,
            init_scale: 1.0,
            freeze_batch_norm: false,
        }
    }
}

/// Demonstrations (ours, issue 18; DQfD, Hester et al. 2018): some training episodes are played
/// by the front-following heuristic (`--policy heuristic`) and their transitions marked in the
/// replay memory; on those the gradient step adds a large-margin loss that pushes each UAV's
/// Q-value of the heuristic's action above its others. The TD loss is unchanged and applies to
/// them too. Unset (`share = 0`, the default): SPEC §6's double DQN, no extra draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DemoConfig {
    /// The share of training episodes (of the sizes in `sizes`) that the heuristic plays, drawn
    /// from each episode seed's own stream (so a resumed run draws the same). In [0, 1].
    pub share: f64,
    /// The team sizes whose episodes may be demonstrations (each one of the run's team sizes);
    /// empty: every size.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sizes: Vec<usize>,
    /// The margin `l` of the loss `max_a [Q(s, a) + l · (a ≠ a_E)] − Q(s, a_E)` on each UAV's
    /// Q-values of a demonstration (DQfD: 0.8), in the Q-values' units (rewards times
    /// `dqn.reward_scale`).
    pub margin: f64,
    /// The weight `λ` of the margin loss, averaged over all the batch's UAV rows (those of
    /// demonstrations count, the others are 0), added to the mean Huber loss (DQfD: 1).
    pub weight: f64,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self { share: 0.0, sizes: Vec::new(), margin: 0.8, weight: 1.0 }
    }
}

/// Stream of an episode's demonstration draw ([`DemoConfig::is_demonstration`]): one the
/// simulator does not use.
const DEMO_STREAM: u64 = 0xde30;

impl DemoConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether the training episode of `seed` with `agents` UAVs is a demonstration that the
    /// heuristic plays (`share`, of the sizes in `sizes`): from the episode seed's own stream; no
    /// draw with `share = 0`.
    pub fn is_demonstration(&self, agents: usize, seed: u64) -> bool {
        use rand::RngExt;
        self.share > 0.0
            && (self.sizes.is_empty() || self.sizes.contains(&agents))
            && firefront_sim::seeds::stream(seed, DEMO_STREAM).random::<f64>() < self.share
    }
}

/// Distillation (ours, issue 34; policy distillation, Rusu et al. 2016, kept beside the TD loss
/// as in kickstarting, Schmitt et al. 2018): a trained team, the teacher, gives its Q-values on
/// every sampled state, and the gradient step adds to the TD loss `λ` times the mean over the
/// batch's present UAV rows and the actions of the Huber loss (`dqn.huber_delta`) of
/// `Q_online(o, a) − Q_teacher(o, a)`. It is how one network learns what an ensemble knows (the
/// teacher may be one: its members' mean) in the worlds the run trains in, while the TD loss
/// goes on improving it. Unset (the default): SPEC §6's double DQN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistillConfig {
    /// The teacher: a model directory (`models/NAME`, or its `model.safetensors`) of one shared
    /// agent network or an ensemble of them, on the native network, trained on the run's
    /// observation and vector input (its config's `[env.observation]` and the network's inputs
    /// must be the run's). Unset: no distillation.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub teacher: Option<std::path::PathBuf>,
    /// The weight `λ` of the distillation loss at the first gradient step, in the units of the
    /// Huber TD loss (a UAV row's TD gradient is at most `1 / transitions`, its distillation
    /// gradient summed over the actions at most `λ / rows`).
    pub weight: f64,
    /// Gradient steps over which `λ` falls linearly to 0, counted from the run's first step
    /// (a fine-tuning run's own); 0: `λ` stays `weight`.
    pub decay_steps: u64,
    /// Teach only the rows whose UAV sees every teammate at the state (each reached and
    /// present: SPEC §8 and §10), the states of a teacher trained with perfect links and whole
    /// teams; the other rows learn from the TD loss alone. `false` (the default): every present
    /// row. Nothing changes in a run whose worlds all have perfect links and whole teams.
    /// Refused without a `teacher`.
    pub linked_only: bool,
}

impl Default for DistillConfig {
    fn default() -> Self {
        Self { teacher: None, weight: 1.0, decay_steps: 0, linked_only: false }
    }
}

impl DistillConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// `λ` at gradient step `step` (from 0): `weight`, falling linearly to 0 over
    /// `decay_steps`; 0 without a teacher.
    pub fn weight_at(&self, step: u64) -> f64 {
        match (&self.teacher, self.decay_steps) {
            (None, _) => 0.0,
            (Some(_), 0) => self.weight,
            (Some(_), n) => self.weight * (1.0 - step as f64 / n as f64).max(0.0),
        }
    }
}

/// How a team acts (ours): how it turns its Q-values into actions (issue 18), in training's
/// greedy steps, in validation and wherever the model is deployed; and the belief rule it flies
/// with (issue 34), where it is deployed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActConfig {
    /// Ours: spreading ([`crate::method::spread`]), a separation in cells. Unset (the default,
    /// the paper's): each UAV takes its argmax. `R`: the UAVs choose in index order, each its best
    /// action whose next cell is more than `R` cells (Chebyshev) from the next cells of the
    /// earlier UAVs it reaches, else its best into a cell none of them chose, else its argmax.
    /// Without it a shared network moves two multi-copters that meet in one cell alike for the
    /// rest of the episode. Not for JOINT, whose joint argmax is one decision.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spread: Option<u32>,
    /// Ours (issue 34): the team's belief rule where the model is deployed, `"last"` or
    /// `"bayes"` (SPEC §10: a property of the team, not of the world), in place of the world's
    /// `sensor.belief`. Unset (the default): the world's. **Deployment only**: training and
    /// validation episodes play their worlds' own rule (the replay memory keeps belief bits, not
    /// log-odds, so training cannot use `"bayes"`), and the key changes no trained bit. With
    /// exact sensing (Pd = 1, Pfa = 0) the two rules give the same maps, so `"bayes"` changes
    /// only what a noisy sensor's team believes (docs/learning.md, "The belief rule").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub belief: Option<firefront_sim::belief::BeliefRule>,
}

impl ActConfig {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// A whole training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Multi-agent method: `msta`, `indi`, `joint`, `vdn` (paper Table 3) or `qmix` (its §VIII);
    /// see [`crate::method`].
    pub method: Method,
    /// Seed of the run: network initialisation, replay sampling and the training episode seeds
    /// (drawn from the simulator's training range only).
    pub seed: u64,
    /// The training environment; for MSTA `env.uav.agents` must be 1 (one UAV trained alone),
    /// for the team methods it is the team trained together (at least 2).
    pub env: EnvConfig,
    /// The Q-network.
    pub network: NetworkConfig,
    /// QMIX's mixing network.
    pub mixer: MixerConfig,
    /// Double DQN hyper-parameters.
    pub dqn: DqnConfig,
    /// ε-greedy schedule.
    pub exploration: ExplorationConfig,
    /// Replay memory.
    pub replay: ReplayConfig,
    /// Run length, validation and checkpoints.
    pub train: RunConfig,
    /// How the team acts on its Q-values (ours; absent: the paper's per-UAV argmax).
    #[serde(skip_serializing_if = "ActConfig::is_default")]
    pub act: ActConfig,
    /// Demonstrations by the heuristic and DQfD's margin loss on them (ours; absent: none).
    #[serde(skip_serializing_if = "DemoConfig::is_default")]
    pub demo: DemoConfig,
    /// Distillation of a trained team's Q-values (ours; absent: none).
    #[serde(skip_serializing_if = "DistillConfig::is_default")]
    pub distill: DistillConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        let mut env = EnvConfig::paper(UavKind::FixedWing, 1);
        env.uav.agents = 1;
        Self {
            method: Method::Msta,
            seed: 0,
            env,
            network: NetworkConfig::default(),
            mixer: MixerConfig::default(),
            dqn: DqnConfig::default(),
            exploration: ExplorationConfig::default(),
            replay: ReplayConfig::default(),
            train: RunConfig::default(),
            act: ActConfig::default(),
            demo: DemoConfig::default(),
            distill: DistillConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Parses a TOML document and validates it. `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self> {
        let cfg: TrainConfig = toml::from_str(text)
            .map_err(|e| LearnError::ConfigParse { path: origin.to_path_buf(), why: e.to_string() })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads, parses and validates a TOML config file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(LearnError::io(path))?;
        Self::from_toml_str(&text, path)
    }

    /// The team sizes of the training episodes: `env.uav.agents`, then the other sizes of
    /// `train.team_sizes` in their order (each once). Replay memory `i` holds size `i`'s.
    pub fn team_sizes(&self) -> Vec<usize> {
        let mut sizes = vec![self.env.uav.agents];
        for &n in &self.train.team_sizes {
            if !sizes.contains(&n) {
                sizes.push(n);
            }
        }
        sizes
    }

    /// The validation team sizes: `train.eval_sizes`, or `train.eval_agents` alone.
    pub fn eval_sizes(&self) -> Vec<usize> {
        if self.train.eval_sizes.is_empty() { vec![self.train.eval_agents] } else { self.train.eval_sizes.clone() }
    }

    /// The config as TOML (what model directories and checkpoints carry).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a TrainConfig always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demonstrations_are_drawn_per_episode_seed_of_the_named_sizes() {
        let demo = |share, sizes: &[usize]| DemoConfig { share, sizes: sizes.to_vec(), ..DemoConfig::default() };
        let count = |d: &DemoConfig, agents| (0..2000u64).filter(|&s| d.is_demonstration(agents, s)).count();
        assert_eq!(count(&demo(0.0, &[]), 3), 0);
        assert_eq!(count(&demo(1.0, &[]), 3), 2000);
        assert_eq!(count(&demo(1.0, &[9]), 3), 0);
        assert_eq!(count(&demo(1.0, &[9]), 9), 2000);
        let quarter = count(&demo(0.25, &[]), 9);
        assert!((400..600).contains(&quarter), "{quarter} of 2000 at share 0.25");
        // The draw is the seed's alone: the same episodes whatever the team size.
        let half = demo(0.5, &[]);
        assert!((0..100).all(|s| half.is_demonstration(5, s) == half.is_demonstration(9, s)));
    }

    #[test]
    fn default_is_valid_and_round_trips() {
        let c = TrainConfig::default();
        c.validate().unwrap();
        let back = TrainConfig::from_toml_str(&c.to_toml(), Path::new("x.toml")).unwrap();
        assert_eq!(back, c);
        // The paper's argmax writes no [act] table (configs before it read the same); spreading
        // round-trips.
        assert!(!c.to_toml().contains("[act]"));
        let s = TrainConfig { act: ActConfig { spread: Some(3), belief: None }, ..c };
        assert_eq!(TrainConfig::from_toml_str(&s.to_toml(), Path::new("x.toml")).unwrap(), s);
    }

    #[test]
    fn a_world_that_loses_uavs_in_some_episodes_is_refused_to_msta() {
        let mut cfg = TrainConfig::default();
        cfg.env.draws = firefront_sim::config::Draws(vec![firefront_sim::config::Draw {
            key: "uav.loss_rate".into(),
            lo: 0.0,
            hi: 0.01,
            integer: false,
        }]);
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("env.uav.loss_rate") && e.contains("msta"), "{e}");
        let vdn = TrainConfig { method: Method::Vdn, ..cfg.clone() };
        let vdn = TrainConfig {
            env: EnvConfig {
                uav: firefront_sim::config::UavConfig { agents: 3, ..vdn.env.uav.clone() },
                ..vdn.env.clone()
            },
            train: RunConfig { eval_agents: 3, ..vdn.train.clone() },
            ..vdn
        };
        vdn.validate().unwrap();
        // A range that never loses a UAV is the paper's world.
        cfg.env.draws.0[0].hi = 0.0;
        cfg.validate().unwrap();
    }

    #[test]
    fn unknown_key_is_named() {
        let e = TrainConfig::from_toml_str("[dqn]\ngama = 0.9\n", Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("gama"), "{e}");
    }

    #[test]
    fn out_of_range_is_named() {
        let e = TrainConfig::from_toml_str("[dqn]\ngamma = 1.5\n", Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("dqn.gamma"), "{e}");
        let e = TrainConfig::from_toml_str("[env.fire]\nkappa = -1.0\n", Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("env.fire.kappa"), "{e}");
        let e = TrainConfig::from_toml_str("[env.uav]\nagents = 3\n", Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("env.uav.agents"), "{e}");
        let e = TrainConfig::from_toml_str("[exploration]\nheuristic = 1.5\n", Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("exploration.heuristic"), "{e}");
        for (bad, key) in [("share = 1.5", "demo.share"), ("margin = -1", "demo.margin"), ("sizes = [9]", "demo.sizes")]
        {
            let e = TrainConfig::from_toml_str(&format!("[demo]\n{bad}\n"), Path::new("x.toml")).unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
        }
        // Unset, the section is not written: every earlier config and model directory reads the same.
        let cfg = TrainConfig::from_toml_str("[demo]\nshare = 0.5\n", Path::new("x.toml")).unwrap();
        assert!(cfg.to_toml().contains("[demo]") && !TrainConfig::default().to_toml().contains("[demo]"));
        let e = TrainConfig::from_toml_str(
            "method = \"joint\"\n[env.uav]\nagents = 3\n[act]\nspread = 2\n",
            Path::new("x.toml"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("act.spread"), "{e}");
    }

    #[test]
    fn networks_too_large_to_allocate_are_refused() {
        // The paper's network: about 0.34 M parameters (tests/native.rs checks every preset's
        // count against libtorch's).
        let paper = TrainConfig::default().parameter_count().unwrap();
        assert!((300_000..400_000).contains(&paper), "{paper}");
        let huge = "[env.uav]\nagents = 1\n[env.observation]\nsize = 1024\n[network]\nconv_channels = [1024]\nkernel = 15\npool = 1\nhead_layers = [8192]\n";
        let e = TrainConfig::from_toml_str(huge, Path::new("x.toml")).unwrap_err();
        assert!(e.to_string().contains("`network`") && e.to_string().contains("parameters"), "{e}");
    }

    #[test]
    fn team_methods_need_a_team_and_fitting_evaluation() {
        for m in ["indi", "joint", "vdn", "qmix"] {
            let e = TrainConfig::from_toml_str(&format!("method = \"{m}\"\n"), Path::new("x.toml")).unwrap_err();
            assert!(e.to_string().contains("at least 2"), "{e}");
            let ok = format!("method = \"{m}\"\n[env.uav]\nagents = 3\n");
            TrainConfig::from_toml_str(&ok, Path::new("x.toml")).unwrap();
        }
        let e = TrainConfig::from_toml_str(
            "method = \"indi\"\n[env.uav]\nagents = 3\n[train]\neval_agents = 2\n",
            Path::new("x.toml"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("train.eval_agents"), "{e}");
        let e = TrainConfig::from_toml_str(
            "method = \"joint\"\n[env.uav]\nagents = 3\n[train]\ninit_from = \"m\"\n",
            Path::new("x.toml"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("train.init_from"), "{e}");
        let e = TrainConfig::from_toml_str(
            "method = \"joint\"\n[env.uav]\nagents = 7\nkind = \"multi-copter\"\n",
            Path::new("x.toml"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("16384"), "{e}");
    }
}

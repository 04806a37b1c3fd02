//! The training configuration: one TOML file describes a whole run.
//!
//! `Default` is the **paper preset** (SPEC §6, paper Table 4) for MSTA with the fixed-wing:
//! the paper's Q-network on the 2 × 100 × 100 observation, replay of 800 000 transitions,
//! batch 128, γ = 0.9, Adam at 3·10⁻⁴, target update every 1000 gradient steps and the ε schedule
//! 1 → 0.1 → 0 over 80 000 / 800 000 / 3 200 000 frames. Every field's doc comment below is its
//! reference documentation; unknown keys are rejected by the parser and out-of-range values by
//! [`TrainConfig::validate`], both naming the key. The `[env]` table is the simulator's
//! [`EnvConfig`] with its sub-tables (`[env.fire]`, `[env.uav]`, `[env.observation]`, …).

use std::path::Path;

use firefront_sim::{EnvConfig, UavKind};
use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};
use crate::method::Method;

/// The Q-network (SPEC §6). Presets differ only in these values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkConfig {
    /// Batch-normalise both inputs (image per channel, vector per component), as the paper does.
    pub batch_norm: bool,
    /// Widths of the dense ReLU layers on the vector input (paper: `[50, 50, 50]`).
    pub vector_layers: Vec<usize>,
    /// Output channels of each image block "conv k × k (stride 1, same padding) → ReLU →
    /// max-pool", in order (paper: four blocks of 32).
    pub conv_channels: Vec<usize>,
    /// Side `k` of the square convolution kernels (paper: 3; odd).
    pub kernel: usize,
    /// Side of the square max-pooling window and stride after each convolution (paper: 2).
    pub pool: usize,
    /// Widths of the dense ReLU layers after concatenating both branches (paper: `[256]`);
    /// a linear layer with one output per action follows.
    pub head_layers: Vec<usize>,
    /// Append the UAV's own normalised position and heading (`x/H − ½, y/W − ½, cos ψ, sin ψ`)
    /// to the vector input (ours, not in the paper: see [`crate::net::features`]). Paper: false.
    pub pose_input: bool,
    /// Append the forest centre's distance and bearing in the UAV's own frame
    /// (`d / max(H, W), cos Δβ, sin Δβ`) to the vector input (ours, not in the paper: see
    /// [`crate::net::features`]). Paper: false.
    pub centre_input: bool,
    /// How a team network reads its teammates' blocks of the vector observation (SPEC §9):
    /// `"nearest"` (the first team networks): the trained team's `N − 1` nearest blocks,
    /// concatenated into the vector branch, cut off beyond and zero-padded below; `"deep-sets"`
    /// (ours): every teammate's block through one shared embedding (`network.team_layers`),
    /// mean- and max-pooled over the teammates present, so the Q-values ignore the teammates'
    /// order and count and one network serves every team size ([`crate::net::features`]);
    /// `"attention"` (ours): as `"deep-sets"`, with the mean replaced by one attention layer whose
    /// query is the UAV's own vector input ([`crate::net::arch::TeamEncoder`]).
    #[serde(skip_serializing_if = "Teammates::is_nearest")]
    pub teammates: Teammates,
    /// Widths of the dense ReLU layers of the shared teammate embedding (`teammates =
    /// "deep-sets"` or `"attention"`); the head reads twice the last width (the mean or the
    /// attention pool, and the max pool).
    #[serde(skip_serializing_if = "is_default_team_layers")]
    pub team_layers: Vec<usize>,
}

/// How a team network reads its teammates ([`NetworkConfig::teammates`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Teammates {
    /// The trained team's nearest blocks, concatenated (a fixed team size).
    #[default]
    Nearest,
    /// A shared embedding per teammate, mean- and max-pooled (any team size).
    DeepSets,
    /// A shared embedding per teammate, attention- and max-pooled, the attention's query from
    /// the UAV's own input (any team size).
    Attention,
}

impl Teammates {
    fn is_nearest(&self) -> bool {
        *self == Teammates::Nearest
    }

    /// Whether every teammate goes through the shared embedding (any team size), not the
    /// nearest blocks into the vector branch.
    pub fn embeds(&self) -> bool {
        !self.is_nearest()
    }

    /// The name in a config file.
    pub fn name(&self) -> &'static str {
        match self {
            Teammates::Nearest => "nearest",
            Teammates::DeepSets => "deep-sets",
            Teammates::Attention => "attention",
        }
    }
}

/// Default [`NetworkConfig::team_layers`].
pub const TEAM_LAYERS: [usize; 2] = [32, 32];

fn is_default_team_layers(v: &[usize]) -> bool {
    v == TEAM_LAYERS
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            batch_norm: true,
            vector_layers: vec![50, 50, 50],
            conv_channels: vec![32, 32, 32, 32],
            kernel: 3,
            pool: 2,
            head_layers: vec![256],
            pose_input: false,
            centre_input: false,
            teammates: Teammates::Nearest,
            team_layers: TEAM_LAYERS.to_vec(),
        }
    }
}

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

/// QMIX's mixing network ([`crate::net::torch::mixer`]); ignored by the other methods.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MixerConfig {
    /// Width `E` of the mixing network's hidden (ELU) layer (PyMARL's default: 32).
    pub embed: usize,
    /// Hidden width of the hypernetworks that generate the mixing weights (PyMARL: 64).
    pub hyper_hidden: usize,
    /// Cells per side of one pixel of the global state's belief and coverage maps: 4 gives
    /// 2 × 25 × 25 for the 100 × 100 forest ([`crate::method::state`]).
    pub state_pool: usize,
    /// Ours: QMIX starts as VDN. The hypernetworks' output layers start with zero weights and
    /// with biases that make `|W₁| = |w₂| = 1/√E`, `b₁ = 0` and `V = 0` in every state, so the
    /// first mixed value is `Σ_i Q_i` wherever the hidden pre-activations are positive (ELU is
    /// the identity there; the agents' values of an MSTA start are). A random mixer (false,
    /// PyMARL's) puts the first team values far from the started agents' and its TD errors
    /// undo the MSTA start (docs/learning.md).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub start_as_sum: bool,
    /// Ours (SPEC §9): one mixer for every team size. Each UAV's mixing weight `W₁ⁱ [E]` comes
    /// from a hypernetwork of its own state block (pose) and the state's pooled global part
    /// (the maps and the mean of the poses); `b₁`, `w₂` and `V` from the pooled global part
    /// alone. No weight depends on the team size, so one mixer serves 1 … 16 UAVs (and the
    /// team-size curriculum, `train.team_sizes`); the absolute values keep it monotone. False:
    /// QMIX's hypernetworks of the whole state, whose `W₁ [N, E]` fixes the team size.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub per_agent: bool,
}

impl Default for MixerConfig {
    fn default() -> Self {
        Self { embed: 32, hyper_hidden: 64, state_pool: 4, start_as_sum: false, per_agent: false }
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
    /// A checkpoint (and `model/`) is written every this many episodes and at the end; a
    /// resumed run loses at most this many episodes.
    pub checkpoint_every: u64,
    /// Threads of the learner (`--threads` overrides): libtorch's intra-op threads, and on the
    /// native backend the threads that the network's forward and backward passes run their
    /// tasks on (images and output channels, split by the shapes only, never by this count,
    /// [`crate::net::native::net`]), so that a run gives the same models, logs and checkpoints,
    /// bit for bit, at any thread count; libtorch's results may depend on it. The environment
    /// steps and the replay sampling stay on one thread.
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

/// How a team turns its Q-values into actions (ours, issue 18): in training's greedy steps,
/// in validation and wherever the model is deployed.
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
        }
    }
}

fn check(ok: bool, key: &str, why: impl Into<String>) -> Result<()> {
    if ok { Ok(()) } else { Err(LearnError::config(key, why)) }
}

fn unit(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && (0.0..=1.0).contains(&v), key, format!("must be in [0, 1], got {v}"))
}

/// `v` in `[lo, hi]` (a count or a size).
fn within(v: usize, lo: usize, hi: usize, key: &str) -> Result<()> {
    check((lo..=hi).contains(&v), key, format!("must be in [{lo}, {hi}], got {v}"))
}

/// `v` in `[0, 1)` (a discount, an Adam β).
fn below_one(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && (0.0..1.0).contains(&v), key, format!("must be in [0, 1), got {v}"))
}

/// `v` finite and at least 0 (a margin, a weight).
fn non_negative(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && v >= 0.0, key, format!("must be ≥ 0, got {v}"))
}

/// `v` finite and above 0 (a step size, a scale).
fn positive(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && v > 0.0, key, format!("must be > 0, got {v}"))
}

/// Most parameters a network may have (2²⁷, 512 MiB of f32 per copy; the paper's has 0.34 M).
pub const MAX_PARAMETERS: u128 = 1 << 27;

impl TrainConfig {
    /// The layer description of this run's agent network ([`crate::net::arch::Arch`]: layers,
    /// shapes, parameter offsets and counts), or why the network cannot be built.
    pub fn arch(&self) -> Result<crate::net::arch::Arch> {
        let shape = crate::net::arch::NetShape::of_run(self, &crate::net::features::VectorInput::new(self));
        crate::net::arch::Arch::new(&self.network, shape)
    }

    /// The exact number of trainable scalars of this run: every agent network (INDI: one per
    /// UAV) and QMIX's mixer.
    pub fn parameter_count(&self) -> Result<u128> {
        let nets = self.method.networks(self.env.uav.agents) as u128;
        let mixer = match self.method.parts().mixer {
            crate::method::Mixer::Qmix => {
                let state = crate::method::state::StateShape::of_run(self).len();
                crate::net::native::MixerArch::new(&self.mixer, self.env.uav.agents, state).n_params as u128
            }
            _ => 0,
        };
        Ok(nets * self.arch()?.n_params as u128 + mixer)
    }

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

    /// Checks every value; the error names the offending key.
    pub fn validate(&self) -> Result<()> {
        self.env.validate().map_err(|e| match e {
            firefront_sim::ConfigError::Invalid { key, why } => LearnError::config(format!("env.{key}"), why),
            firefront_sim::ConfigError::Scenario { file, why } => {
                LearnError::config("env", format!("scenario {file}: {why}"))
            }
        })?;
        self.method.check_env(&self.env)?;
        check_learnable_world(&self.env, self.method)?;

        let n = &self.network;
        check(n.conv_channels.iter().all(|&c| c <= 1024), "network.conv_channels", "each at most 1024")?;
        check(n.vector_layers.iter().all(|&c| c <= 4096), "network.vector_layers", "each at most 4096")?;
        check(n.head_layers.iter().all(|&c| c <= 8192), "network.head_layers", "each at most 8192")?;
        check(n.kernel <= 15, "network.kernel", format!("at most 15, got {}", n.kernel))?;
        check(n.pool <= 8, "network.pool", format!("at most 8, got {}", n.pool))?;
        check(n.team_layers.iter().all(|&c| c <= 1024), "network.team_layers", "each at most 1024")?;
        if n.teammates.embeds() {
            let parts = self.method.parts();
            check(
                !parts.trains_alone && parts.agents != crate::method::Agents::Joint,
                "network.teammates",
                format!(
                    "\"{}\" embeds each teammate in a per-UAV network (VDN, QMIX, INDI); {} has none \
                     (MSTA trains alone, JOINT reads the joint observation)",
                    n.teammates.name(),
                    self.method.name()
                ),
            )?;
        }
        // Before the parameter count, which lays out QMIX's mixer (found by the fuzzer: an
        // unchecked mixer.embed overflowed it).
        let m = &self.mixer;
        within(m.embed, 1, 1024, "mixer.embed")?;
        within(m.hyper_hidden, 1, 4096, "mixer.hyper_hidden")?;
        within(m.state_pool, 1, 64, "mixer.state_pool")?;
        // Found by tests/fuzz_loaders.rs: a model's config.toml asking for a network of 10¹³
        // parameters made libtorch's allocation fail inside QNetwork::new, a panic. The
        // structural checks (odd kernel, blocks that leave a feature map, …) are the
        // description's ([`crate::net::arch::Arch::new`]).
        let params = self.parameter_count()?;
        check(
            params <= MAX_PARAMETERS,
            "network",
            format!(
                "the network would have {params} parameters, more than {MAX_PARAMETERS}: use fewer or narrower layers, more pooling or a smaller env.observation.size"
            ),
        )?;

        let d = &self.dqn;
        below_one(d.gamma, "dqn.gamma")?;
        within(d.n_step, 1, 320, "dqn.n_step")?;
        check(
            d.learning_rate.is_finite() && d.learning_rate > 0.0 && d.learning_rate < 1.0,
            "dqn.learning_rate",
            format!("must be in (0, 1), got {}", d.learning_rate),
        )?;
        below_one(d.adam_beta1, "dqn.adam_beta1")?;
        below_one(d.adam_beta2, "dqn.adam_beta2")?;
        positive(d.adam_eps, "dqn.adam_eps")?;
        within(d.batch_size, 2, 65_536, "dqn.batch_size")?;
        check(d.target_update_every >= 1, "dqn.target_update_every", "must be ≥ 1")?;
        check(
            d.replay_ratio.is_finite() && d.replay_ratio > 0.0 && d.replay_ratio <= 64.0,
            "dqn.replay_ratio",
            format!("must be in (0, 64], got {}", d.replay_ratio),
        )?;
        check(d.warmup_steps <= 100_000_000, "dqn.warmup_steps", "at most 100 000 000")?;
        positive(d.huber_delta, "dqn.huber_delta")?;
        positive(d.reward_scale, "dqn.reward_scale")?;
        check(
            d.grad_clip_norm.is_finite() && d.grad_clip_norm >= 0.0,
            "dqn.grad_clip_norm",
            "must be ≥ 0 (0 disables)",
        )?;

        let x = &self.exploration;
        unit(x.start, "exploration.start")?;
        unit(x.mid, "exploration.mid")?;
        unit(x.end, "exploration.end")?;
        unit(x.heuristic, "exploration.heuristic")?;
        check(x.hold_frames <= x.mid_frames, "exploration.hold_frames", "must be ≤ exploration.mid_frames")?;
        check(x.mid_frames <= x.end_frames, "exploration.mid_frames", "must be ≤ exploration.end_frames")?;

        if let Some(r) = self.act.spread {
            check(self.method != Method::Joint, "act.spread", "JOINT's joint argmax is one decision: leave it unset")?;
            check(r <= 1000, "act.spread", format!("at most 1000 cells, got {r}"))?;
        }

        let demo = &self.demo;
        unit(demo.share, "demo.share")?;
        non_negative(demo.margin, "demo.margin")?;
        non_negative(demo.weight, "demo.weight")?;
        let sizes = self.team_sizes();
        check(
            demo.sizes.iter().all(|n| sizes.contains(n)),
            "demo.sizes",
            format!("each must be one of the run's team sizes {sizes:?}, got {:?}", demo.sizes),
        )?;

        let r = &self.replay;
        check(
            r.capacity >= d.batch_size,
            "replay.capacity",
            format!("must hold at least one batch ({})", d.batch_size),
        )?;
        check(r.capacity <= 100_000_000, "replay.capacity", "at most 100 000 000")?;
        within(r.keyframe_every, 1, 1024, "replay.keyframe_every")?;

        let t = &self.train;
        check(t.episodes >= 1, "train.episodes", "at least one episode")?;
        check(
            t.eval_every == 0 || t.eval_episodes >= 1,
            "train.eval_episodes",
            "at least one episode when validating",
        )?;
        within(t.eval_agents, 1, 64, "train.eval_agents")?;
        check(
            t.eval_sizes.iter().all(|n| (1..=64).contains(n)),
            "train.eval_sizes",
            format!("each must be in [1, 64], got {:?}", t.eval_sizes),
        )?;
        check(
            t.team_sizes.iter().all(|n| (1..=16).contains(n)),
            "train.team_sizes",
            format!("each must be in [1, 16], got {:?}", t.team_sizes),
        )?;
        if !t.team_sizes.is_empty() {
            check(
                (self.method == Method::Vdn || (self.method == Method::Qmix && self.mixer.per_agent))
                    && self.network.teammates.embeds(),
                "train.team_sizes",
                format!(
                    "a team-size curriculum needs one network and one mixer for every team size: method = \"vdn\" \
                     (or \"qmix\" with mixer.per_agent) with network.teammates = \"deep-sets\" or \"attention\" (got {} with \"{}\")",
                    self.method.name(),
                    self.network.teammates.name()
                ),
            )?;
        }
        check(t.scenarios.len() <= 64, "train.scenarios", format!("at most 64 worlds, got {}", t.scenarios.len()))?;
        for (k, share) in t.scenarios.iter().enumerate() {
            check(
                share.weight.is_finite() && share.weight > 0.0 && share.weight <= 1e6,
                "train.scenarios",
                format!("[{k}] ({}): weight must be in (0, 1e6], got {}", share.file.display(), share.weight),
            )?;
        }
        check(t.checkpoint_every >= 1, "train.checkpoint_every", "must be ≥ 1")?;
        check(t.threads <= 256, "train.threads", "at most 256")?;
        if !self.method.parts().any_team_size {
            check(
                t.eval_sizes.iter().all(|&n| n == self.env.uav.agents),
                "train.eval_sizes",
                format!(
                    "a {} model serves only the team it is trained with: each must equal env.uav.agents = {}",
                    self.method.name(),
                    self.env.uav.agents
                ),
            )?;
            check(
                t.eval_agents == self.env.uav.agents,
                "train.eval_agents",
                format!(
                    "a {} model serves only the team it is trained with: must equal env.uav.agents = {}, got {}",
                    self.method.name(),
                    self.env.uav.agents,
                    t.eval_agents
                ),
            )?;
        }
        if t.init_from.is_some() {
            check(
                !self.method.parts().trains_alone && self.method != Method::Joint,
                "train.init_from",
                format!(
                    "starts the per-UAV network(s) of vdn, qmix or indi from an MSTA model; {} has {}",
                    self.method.name(),
                    if self.method == Method::Joint {
                        "one network over the joint observation"
                    } else {
                        "nothing to start from"
                    }
                ),
            )?;
        }
        check(
            t.init_scale.is_finite() && t.init_scale > 0.0 && t.init_scale <= 1e3,
            "train.init_scale",
            format!("must be in (0, 1000], got {}", t.init_scale),
        )?;
        check(
            t.init_scale == 1.0 || t.init_from.is_some(),
            "train.init_scale",
            "scales the network loaded by train.init_from; set train.init_from too (or leave init_scale out)",
        )?;
        check(
            !(d.backend == Backend::Native && t.freeze_batch_norm),
            "dqn.backend",
            "\"native\" trains batch norm in training mode only; train.freeze_batch_norm needs backend = \"tch\"",
        )?;
        Ok(())
    }

    /// The backend that computes this run's networks on `device`: `dqn.backend`, with `"auto"`
    /// resolved (native on the CPU unless `train.freeze_batch_norm` asks for libtorch, libtorch
    /// on CUDA); `Err` for `"native"` on a CUDA device.
    #[cfg(feature = "torch")]
    pub fn backend_on(&self, device: tch::Device) -> Result<Backend> {
        let cpu = device == tch::Device::Cpu;
        match self.dqn.backend {
            Backend::Native if !cpu => Err(LearnError::config(
                "dqn.backend",
                format!(
                    "\"native\" computes on the CPU; training on {device:?} needs backend = \"tch\" (or --device cpu)"
                ),
            )),
            Backend::Auto if cpu && !self.train.freeze_batch_norm => Ok(Backend::Native),
            Backend::Auto => Ok(Backend::Tch),
            b => Ok(b),
        }
    }
}

/// The sources of SPEC §10 that training cannot use yet: the replay memory stores belief bits,
/// not the `bayes` rule's log-odds; and where UAVs come and go (launches, losses) only the
/// methods that mix a team's values can leave the absent ones out (VDN, QMIX), not a UAV
/// trained alone (MSTA) nor INDI's per-UAV learners (JOINT refuses such a world anyway).
/// Training in such a world is refused naming the key; deployment and evaluation there work.
fn check_learnable_world(env: &firefront_sim::EnvConfig, method: Method) -> Result<()> {
    let refuse = |key: &str, why: &str| {
        Err(LearnError::config(format!("env.{key}"), format!("training here is not supported yet: {why}")))
    };
    if !env.sensor.belief.is_last() {
        return refuse("sensor.belief", "the replay memory stores belief bits, not the bayes rule's log-odds");
    }
    if let Some(key) = firefront_sim::roster::Roster::changing_key(&env.start, env.uav.loss_rate, env.uav.agents)
        && !matches!(method, Method::Vdn | Method::Qmix)
    {
        return refuse(
            key,
            &format!(
                "UAVs come and go here, which only VDN and QMIX can train with (their mix leaves the absent out); not {}",
                method.name()
            ),
        );
    }
    Ok(())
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
        let s = TrainConfig { act: ActConfig { spread: Some(3) }, ..c };
        assert_eq!(TrainConfig::from_toml_str(&s.to_toml(), Path::new("x.toml")).unwrap(), s);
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

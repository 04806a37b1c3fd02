//! The network sections of the training config, beside the network that reads them:
//! `[network]` (the agent Q-network, SPEC §6, and our teammate embedding) and `[mixer]`
//! (QMIX's mixing network). [`crate::config`] re-exports both with the other sections.

use serde::{Deserialize, Serialize};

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
    /// Append the number of teammates the UAV reaches now, over 8 (the teammates of a 9-UAV
    /// team), to the vector input (ours, issue 34; see [`crate::net::features`]): the teammate
    /// pools (mean and max) hide how many teammates are present, so without it a deep-sets
    /// network cannot tell a team of 3 from one of 9, or full links from cut ones. A VDN or
    /// QMIX model without it fine-tunes into a network with it (the new input's weights start
    /// at zero). Paper: false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub link_count_input: bool,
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
            link_count_input: false,
            teammates: Teammates::Nearest,
            team_layers: TEAM_LAYERS.to_vec(),
        }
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

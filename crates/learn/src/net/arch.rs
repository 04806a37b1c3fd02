//! The one description of the Q-network (SPEC §6): the layer list that a [`NetworkConfig`] and a
//! [`NetShape`] give, with every structural check of a network config, the shapes, the exact
//! parameter count, and where each variable lives in two flat buffers — the trainable parameters (what Adam updates) and the
//! batch-norm running statistics. Variables carry `QNetwork`'s names and shapes (`img_bn.weight`,
//! `conv0.weight [C_out, C_in, k, k]`, `vec1.bias`, `head0.weight`, `out.weight`, …) and sit in
//! the buffers in sorted-name order, the order of `QNetwork::named_parameters`. Config
//! validation counts parameters with it, [`crate::net::torch::QNetwork::new`] builds libtorch's
//! layers from it and the native network runs on it.

use crate::config::{NetworkConfig, Teammates};
use crate::error::{LearnError, Result};
use firefront_sim::UavKind;

/// Side of the feature map after `blocks` blocks of same-padded convolution and `pool × pool`
/// max-pooling (floor) on a `size`-pixel image.
pub fn feature_side(size: usize, pool: usize, blocks: usize) -> usize {
    (0..blocks).fold(size, |s, _| s / pool.max(1))
}

/// Input and output sizes of a Q-network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NetShape {
    /// Image channels.
    pub channels: usize,
    /// Image side in pixels.
    pub size: usize,
    /// Vector input length.
    pub vector_len: usize,
    /// Outputs: one Q-value per action.
    pub n_actions: usize,
    /// Floats per teammate block of the deep-sets team part that follows the vector in each
    /// row ([`crate::net::features`]); 0: no team encoder.
    pub team_block: usize,
}

impl NetShape {
    /// The shape for one UAV of `kind` whose network sees a vector of `vector_len` and the
    /// image of `obs`.
    pub fn new(obs: &firefront_sim::ObservationConfig, vector_len: usize, kind: UavKind) -> Self {
        Self { channels: obs.channels(), size: obs.size, vector_len, n_actions: kind.n_actions(), team_block: 0 }
    }

    /// The shape of a run's agent network(s): one UAV's observation, or for JOINT the team's
    /// stacked (`N · C` channels, `N · V` vector, `|A|^N` outputs).
    pub fn of_run(cfg: &crate::config::TrainConfig, input: &crate::net::features::VectorInput) -> Self {
        let (env, kind) = (&cfg.env, cfg.env.uav.kind);
        let (channels, vector_len, n_actions) =
            cfg.method.network_io(kind, env.uav.agents, env.observation.channels(), input.len());
        Self { channels, size: env.observation.size, vector_len, n_actions, team_block: input.team_block() }
    }
}

/// One variable: its `QNetwork` name and shape, and its offset in its buffer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Var {
    /// Name, as in `QNetwork::named_variables`.
    pub name: String,
    /// Shape, as libtorch's.
    pub shape: Vec<usize>,
    /// Offset in the parameter buffer (trainable) or in the statistics buffer.
    pub offset: usize,
    /// Trainable (a parameter) or a running statistic.
    pub trainable: bool,
}

impl Var {
    /// Number of scalars.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    /// Whether the variable has no scalars (never, for a valid network).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A batch norm over `n` features: offsets of its weight and bias (parameters) and of its
/// running mean and variance (statistics).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BatchNorm {
    /// Features (channels).
    pub n: usize,
    /// Offset of γ in the parameters.
    pub weight: usize,
    /// Offset of β in the parameters.
    pub bias: usize,
    /// Offset of the running mean in the statistics.
    pub mean: usize,
    /// Offset of the running variance in the statistics.
    pub var: usize,
}

/// A block "conv k × k (stride 1, same padding) → ReLU → max-pool p × p" on a square image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvBlock {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Side of the input (and of the convolution's output).
    pub side: usize,
    /// Side after pooling (`side / p`, floor).
    pub out_side: usize,
    /// Offset of the weight `[c_out, c_in, k, k]`.
    pub weight: usize,
    /// Offset of the bias `[c_out]`.
    pub bias: usize,
}

/// A dense layer `y = x Wᵀ + b`, with or without a ReLU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dense {
    /// Inputs.
    pub n_in: usize,
    /// Outputs.
    pub n_out: usize,
    /// Offset of the weight `[n_out, n_in]`.
    pub weight: usize,
    /// Offset of the bias `[n_out]`.
    pub bias: usize,
    /// Followed by a ReLU (every layer but the output).
    pub relu: bool,
}

/// The shared teammate embedding of SPEC §9 (DeepSets): dense ReLU layers `team0`, `team1`, …
/// applied to each teammate block's features (the block less its presence flag), then the mean
/// and the maximum over the teammates present, `2 E` features for the head (zeros without one).
/// The ReLU makes every embedding non-negative, so an empty slot's zero never wins the maximum
/// over a present teammate and the maximum over no teammate is 0.
///
/// With attention ([`Teammates::Attention`], UPDeT / TransfQMix style) the mean becomes one
/// attention layer: the UAV's own vector input `v` (the row's first `V` floats, as observed)
/// gives the query `q = A v + c` (the dense layer `team_query`, no ReLU), each present teammate's
/// embedding `e_j` is its key and its value, and the pool is `Σ_j α_j e_j` with
/// `α = softmax_j(q · e_j / √E)` over the teammates present (zeros without one). A separate key
/// projection `W_k` would add nothing: `q · W_k e_j = (W_kᵀ q) · e_j` is again linear in `v`.
/// `team_query` starts at zero, where every `α_j` is `1 / #present` and the pool is the mean: a
/// fresh attention network is a deep-sets one, and one fine-tuned from a deep-sets model starts
/// with its Q-values ([`crate::train::curriculum`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TeamEncoder {
    /// Floats per block (features and the presence flag).
    pub block: usize,
    /// The embedding's layers (all with ReLU).
    pub layers: Vec<Dense>,
    /// The attention's query layer `[E, V]` (`team_query`); `None`: the mean (DeepSets).
    pub query: Option<Dense>,
}

/// Name of the attention's query layer ([`TeamEncoder::query`]).
pub const QUERY: &str = "team_query";

/// The layers' names, as model files and libtorch's `QNetwork` name their variables
/// (`<name>.weight`, `<name>.bias`, a batch norm's `running_mean` and `running_var`), numbered
/// from 0 where a layer is one of several (`conv0`, `vec1`, …).
pub mod names {
    /// The image input's batch norm.
    pub const IMG_BN: &str = "img_bn";
    /// The vector input's batch norm.
    pub const VEC_BN: &str = "vec_bn";
    /// Convolution blocks `conv0`, `conv1`, ….
    pub const CONV: &str = "conv";
    /// The vector branch's dense layers.
    pub const VEC: &str = "vec";
    /// The teammate embedding's dense layers.
    pub const TEAM: &str = "team";
    /// The head's dense layers.
    pub const HEAD: &str = "head";
    /// The output layer.
    pub const OUT: &str = "out";
}

impl TeamEncoder {
    /// Features per block that the embedding reads.
    pub fn features(&self) -> usize {
        self.block - 1
    }

    /// Width `E` of the embedding.
    pub fn embed(&self) -> usize {
        self.layers.last().expect("at least one layer").n_out
    }
}

/// A native Q-network's architecture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Arch {
    /// Input and output sizes.
    pub shape: NetShape,
    /// Convolution kernel side (odd).
    pub kernel: usize,
    /// Max-pooling window and stride (1: none).
    pub pool: usize,
    /// The image's batch norm.
    pub img_bn: Option<BatchNorm>,
    /// The vector's batch norm.
    pub vec_bn: Option<BatchNorm>,
    /// The image blocks.
    pub convs: Vec<ConvBlock>,
    /// The vector branch's dense layers.
    pub vec: Vec<Dense>,
    /// The shared teammate embedding, if the network has one.
    pub team: Option<TeamEncoder>,
    /// The head's dense layers, the output layer last.
    pub head: Vec<Dense>,
    /// Every variable, sorted by name.
    pub vars: Vec<Var>,
    /// Trainable scalars.
    pub n_params: usize,
    /// Running-statistic scalars.
    pub n_stats: usize,
}

/// The variables of a network as [`Arch::new`] walks its layers: listed in layer order, each
/// layer holding its variables' indices in the list until [`VarList::laid_out`] gives the
/// offsets (sorted-name order, parameters and statistics in their own buffers).
#[derive(Default)]
struct VarList {
    specs: Vec<(String, Vec<usize>, bool)>,
}

impl VarList {
    /// Lists a variable; its index in the list.
    fn var(&mut self, name: String, shape: Vec<usize>, trainable: bool) -> usize {
        self.specs.push((name, shape, trainable));
        self.specs.len() - 1
    }

    /// A batch norm `name` over `n` features.
    fn batch_norm(&mut self, name: &str, n: usize) -> BatchNorm {
        let mut v = |part: &str, trainable| self.var(format!("{name}.{part}"), vec![n], trainable);
        BatchNorm {
            n,
            weight: v("weight", true),
            bias: v("bias", true),
            mean: v("running_mean", false),
            var: v("running_var", false),
        }
    }

    /// Dense ReLU layers `<prefix>0`, `<prefix>1`, … of `widths` after `n_in` inputs.
    fn dense(&mut self, prefix: &str, widths: &[usize], mut n_in: usize) -> Vec<Dense> {
        let mut layers = Vec::with_capacity(widths.len());
        for (i, &w) in widths.iter().enumerate() {
            let weight = self.var(format!("{prefix}{i}.weight"), vec![w, n_in], true);
            let bias = self.var(format!("{prefix}{i}.bias"), vec![w], true);
            layers.push(Dense { n_in, n_out: w, weight, bias, relu: true });
            n_in = w;
        }
        layers
    }

    /// The variables sorted by name with their offsets, the offset of each listed variable (by
    /// its index in the list), and the parameter and statistic counts.
    fn laid_out(self) -> (Vec<Var>, Vec<usize>, usize, usize) {
        let mut order: Vec<usize> = (0..self.specs.len()).collect();
        order.sort_by(|&a, &b| self.specs[a].0.cmp(&self.specs[b].0));
        let (mut n_params, mut n_stats) = (0, 0);
        let mut offsets = vec![0; self.specs.len()];
        let mut specs: Vec<Option<(String, Vec<usize>, bool)>> = self.specs.into_iter().map(Some).collect();
        let vars = order
            .into_iter()
            .map(|i| {
                let (name, shape, trainable) = specs[i].take().expect("each variable once");
                let counter = if trainable { &mut n_params } else { &mut n_stats };
                offsets[i] = *counter;
                *counter += shape.iter().product::<usize>();
                Var { name, shape, offset: offsets[i], trainable }
            })
            .collect();
        (vars, offsets, n_params, n_stats)
    }
}

impl Arch {
    /// The network that `cfg` describes for inputs and outputs `shape`, or why there is none
    /// (the error names the config key): the structural checks of a network config live here.
    pub fn new(cfg: &NetworkConfig, shape: NetShape) -> Result<Self> {
        let bad = |key: &str, why: String| Err(LearnError::config(key, why));
        if cfg.kernel.is_multiple_of(2) {
            return bad("network.kernel", format!("must be odd (same padding), got {}", cfg.kernel));
        }
        if cfg.pool == 0 {
            return bad("network.pool", "must be at least 1 (1: no pooling)".into());
        }
        if cfg.conv_channels.is_empty() {
            return bad("network.conv_channels", "at least one convolution block".into());
        }
        if [&cfg.conv_channels, &cfg.vector_layers, &cfg.head_layers, &cfg.team_layers].iter().any(|w| w.contains(&0)) {
            return bad("network", "a layer of width 0".into());
        }
        if shape.team_block > 0 && (cfg.team_layers.is_empty() || shape.team_block < 2) {
            return bad("network.team_layers", "the teammate embedding needs at least one layer".into());
        }
        if shape.channels == 0 || shape.vector_len == 0 || shape.n_actions == 0 {
            return bad("network", format!("empty input or output ({shape:?})"));
        }
        if feature_side(shape.size, cfg.pool, cfg.conv_channels.len()) == 0 {
            return bad(
                "network.conv_channels",
                format!(
                    "{} blocks of {}×{} max-pooling shrink a {}-pixel image to nothing: use fewer blocks or a larger env.observation.size",
                    cfg.conv_channels.len(),
                    cfg.pool,
                    cfg.pool,
                    shape.size
                ),
            );
        }
        // One walk over the layers: each layer with its variables listed (offsets hold the
        // variables' indices in the list), then offsets in sorted-name order patched in.
        let k = cfg.kernel;
        let mut list = VarList::default();
        let (mut img_bn, mut vec_bn) = if cfg.batch_norm {
            (
                Some(list.batch_norm(names::IMG_BN, shape.channels)),
                Some(list.batch_norm(names::VEC_BN, shape.vector_len)),
            )
        } else {
            (None, None)
        };
        let (mut convs, mut c_in, mut s) = (Vec::new(), shape.channels, shape.size);
        for (i, &c) in cfg.conv_channels.iter().enumerate() {
            let out_side = s / cfg.pool;
            let weight = list.var(format!("{}{i}.weight", names::CONV), vec![c, c_in, k, k], true);
            let bias = list.var(format!("{}{i}.bias", names::CONV), vec![c], true);
            convs.push(ConvBlock { c_in, c_out: c, side: s, out_side, weight, bias });
            (c_in, s) = (c, out_side);
        }
        let side = feature_side(shape.size, cfg.pool, cfg.conv_channels.len());
        let mut vec = list.dense(names::VEC, &cfg.vector_layers, shape.vector_len);
        let v_out = vec.last().map_or(shape.vector_len, |d| d.n_out);
        let mut team = (shape.team_block > 0).then(|| {
            let layers = list.dense(names::TEAM, &cfg.team_layers, shape.team_block - 1);
            // E (`Arch::new` refuses an empty embedding).
            let e = layers.last().map_or(shape.team_block - 1, |d| d.n_out);
            let query = (cfg.teammates == Teammates::Attention).then(|| {
                let weight = list.var(format!("{QUERY}.weight"), vec![e, shape.vector_len], true);
                let bias = list.var(format!("{QUERY}.bias"), vec![e], true);
                Dense { n_in: shape.vector_len, n_out: e, weight, bias, relu: false }
            });
            TeamEncoder { block: shape.team_block, layers, query }
        });
        let t_out = team.as_ref().map_or(0, |t| 2 * t.layers.last().map_or(t.block - 1, |d| d.n_out));
        let mut head = list.dense(names::HEAD, &cfg.head_layers, c_in * side * side + v_out + t_out);
        let h_out = head.last().map_or(c_in * side * side + v_out + t_out, |d| d.n_out);
        let weight = list.var(format!("{}.weight", names::OUT), vec![shape.n_actions, h_out], true);
        let bias = list.var(format!("{}.bias", names::OUT), vec![shape.n_actions], true);
        head.push(Dense { n_in: h_out, n_out: shape.n_actions, weight, bias, relu: false });
        let (vars, offsets, n_params, n_stats) = list.laid_out();
        let at = |i: &mut usize| *i = offsets[*i];
        for bn in img_bn.iter_mut().chain(vec_bn.iter_mut()) {
            [&mut bn.weight, &mut bn.bias, &mut bn.mean, &mut bn.var].into_iter().for_each(at);
        }
        for c in &mut convs {
            [&mut c.weight, &mut c.bias].into_iter().for_each(at);
        }
        let team_dense = team.iter_mut().flat_map(|t| t.layers.iter_mut().chain(t.query.iter_mut()));
        for d in vec.iter_mut().chain(team_dense).chain(head.iter_mut()) {
            [&mut d.weight, &mut d.bias].into_iter().for_each(at);
        }
        Ok(Self { shape, kernel: k, pool: cfg.pool, img_bn, vec_bn, convs, vec, team, head, vars, n_params, n_stats })
    }

    /// Image features entering the head (the last block's `C · side²`).
    pub fn img_features(&self) -> usize {
        let last = self.convs.last().expect("at least one block");
        last.c_out * last.out_side * last.out_side
    }

    /// Vector features entering the head.
    pub fn vec_features(&self) -> usize {
        self.vec.last().map_or(self.shape.vector_len, |d| d.n_out)
    }

    /// Pooled teammate features entering the head (`2 E`, or 0 without an encoder).
    pub fn team_features(&self) -> usize {
        self.team.as_ref().map_or(0, |t| 2 * t.embed())
    }

    /// Teammate blocks per row of `rows` vector rows of `len` floats in all, or why they do not
    /// fit (0 without an encoder, whose rows are exactly `vector_len`).
    pub fn teammates_in(&self, len: usize, rows: usize) -> std::result::Result<usize, String> {
        let vl = self.shape.vector_len;
        let fits = rows > 0 && len.is_multiple_of(rows) && len / rows >= vl;
        match (&self.team, fits) {
            (None, true) if len / rows == vl => Ok(0),
            (Some(t), true) if (len / rows - vl).is_multiple_of(t.block) => Ok((len / rows - vl) / t.block),
            (None, _) => Err(format!("{rows} rows need {} vector floats, got {len}", rows * vl)),
            (Some(t), _) => Err(format!(
                "{rows} rows of {vl} vector floats and teammate blocks of {} floats do not make {len} floats",
                t.block
            )),
        }
    }

    /// Floats of one image input `[C, S, S]`.
    pub fn image_len(&self) -> usize {
        self.shape.channels * self.shape.size * self.shape.size
    }

    /// Multiply-adds of one forward pass per input row (convolutions and dense layers) whose
    /// vector holds `teammates` teammate blocks: the teammate embedding runs once per block, and
    /// the attention's query once per row and its scores once per block (none without an
    /// embedding, where `teammates` is ignored).
    pub fn macs_per_row(&self, teammates: usize) -> usize {
        let conv: usize =
            self.convs.iter().map(|c| c.side * c.side * c.c_out * c.c_in * self.kernel * self.kernel).sum();
        let dense: usize = self.vec.iter().chain(&self.head).map(|d| d.n_in * d.n_out).sum();
        let team = self.team.as_ref().map_or(0, |t| {
            let per_block: usize = t.layers.iter().map(|d| d.n_in * d.n_out).sum();
            let e = t.layers.last().map_or(0, |d| d.n_out);
            let query = t.query.map_or(0, |q| q.n_in * q.n_out + 2 * teammates * e);
            teammates * per_block + query
        });
        conv + dense + team
    }
}

//! The Q-network of SPEC §6 (paper §V-D, Fig. 4), built from a [`NetworkConfig`].
//!
//! ```text
//! vector [B, V] ─ batch-norm ─ dense 50 ─ ReLU ─ dense 50 ─ ReLU ─ dense 50 ─ ReLU ──┐
//! image [B, C, S, S] ─ batch-norm ─ 4 × (conv 3×3×32, same padding ─ ReLU ─ max-pool 2×2) ─ flatten ─┤
//!                                                     concat ─ dense 256 ─ ReLU ─ dense |A| ─ Q
//! ```
//!
//! The paper preset is [`NetworkConfig::default`] on the 2 × 100 × 100 observation; cheaper
//! presets change only config values (fewer/narrower blocks, a smaller observation). The batch
//! norms use batch statistics while training (`train = true`) and their running averages when
//! acting and when computing targets (`train = false`). Variables are named by position
//! (`img_bn`, `conv0`, `vec1`, `head0`, `out`, …) so that two networks of one config exchange
//! weights by name (target copies, safetensors files).

use firefront_sim::UavKind;
use tch::nn::{self, ModuleT};
use tch::{Device, Tensor};

use crate::config::NetworkConfig;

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
}

impl NetShape {
    /// The shape for one UAV of `kind` whose network sees a vector of `vector_len` and the
    /// image of `obs`.
    pub fn new(obs: &firefront_sim::ObservationConfig, vector_len: usize, kind: UavKind) -> Self {
        Self { channels: obs.channels(), size: obs.size, vector_len, n_actions: kind.n_actions() }
    }

    /// The shape of a run's agent network(s): one UAV's observation, or for JOINT the team's
    /// stacked (`N · C` channels, `N · V` vector, `|A|^N` outputs).
    pub fn of_run(cfg: &crate::config::TrainConfig, input: &crate::features::VectorInput) -> Self {
        let (env, kind) = (&cfg.env, cfg.env.uav.kind);
        let (channels, vector_len, n_actions) =
            cfg.method.network_io(kind, env.uav.agents, env.observation.channels(), input.len());
        Self { channels, size: env.observation.size, vector_len, n_actions }
    }
}

/// A Q-network and the variables it owns.
#[derive(Debug)]
pub struct QNetwork {
    vs: nn::VarStore,
    shape: NetShape,
    pool: i64,
    img_bn: Option<nn::BatchNorm>,
    vec_bn: Option<nn::BatchNorm>,
    convs: Vec<nn::Conv2D>,
    vec_layers: Vec<nn::Linear>,
    head: Vec<nn::Linear>,
    out: nn::Linear,
}

impl QNetwork {
    /// A freshly initialised network (libtorch's default initialisation, from its global seed).
    pub fn new(cfg: &NetworkConfig, shape: NetShape, device: Device) -> Self {
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let bn = nn::BatchNormConfig::default();
        let img_bn = cfg.batch_norm.then(|| nn::batch_norm2d(&root / "img_bn", shape.channels as i64, bn));
        let vec_bn = cfg.batch_norm.then(|| nn::batch_norm1d(&root / "vec_bn", shape.vector_len as i64, bn));
        let conv_cfg = nn::ConvConfig { padding: (cfg.kernel / 2) as i64, ..Default::default() };
        let mut convs = Vec::new();
        let mut c_in = shape.channels as i64;
        for (k, &c) in cfg.conv_channels.iter().enumerate() {
            convs.push(nn::conv2d(&root / format!("conv{k}"), c_in, c as i64, cfg.kernel as i64, conv_cfg));
            c_in = c as i64;
        }
        let side = feature_side(shape.size, cfg.pool, cfg.conv_channels.len()) as i64;
        let img_features = c_in * side * side;
        let mut vec_layers = Vec::new();
        let mut v_in = shape.vector_len as i64;
        for (k, &w) in cfg.vector_layers.iter().enumerate() {
            vec_layers.push(nn::linear(&root / format!("vec{k}"), v_in, w as i64, Default::default()));
            v_in = w as i64;
        }
        let mut head = Vec::new();
        let mut h_in = img_features + v_in;
        for (k, &w) in cfg.head_layers.iter().enumerate() {
            head.push(nn::linear(&root / format!("head{k}"), h_in, w as i64, Default::default()));
            h_in = w as i64;
        }
        let out = nn::linear(&root / "out", h_in, shape.n_actions as i64, Default::default());
        Self { vs, shape, pool: cfg.pool as i64, img_bn, vec_bn, convs, vec_layers, head, out }
    }

    /// Q-values `[B, n_actions]` of images `[B, C, S, S]` and vectors `[B, V]`. `train` selects
    /// batch statistics (and updates the running averages) in the batch norms.
    pub fn forward(&self, images: &Tensor, vectors: &Tensor, train: bool) -> Tensor {
        // Channels-last strides (NHWC in memory, NCHW in shape): libtorch's CPU convolution and
        // max-pool kernels are much faster on it for these small images (1.3–1.8× per gradient
        // step, see docs/performance.md), and every later op keeps the layout.
        let images = images.permute([0, 2, 3, 1]).contiguous().permute([0, 3, 1, 2]);
        let mut x = match &self.img_bn {
            Some(bn) => bn.forward_t(&images, train),
            None => images,
        };
        for conv in &self.convs {
            x = x.apply(conv).relu();
            if self.pool > 1 {
                x = x.max_pool2d_default(self.pool);
            }
        }
        let x = x.flatten(1, -1);
        let mut v = match &self.vec_bn {
            Some(bn) => bn.forward_t(vectors, train),
            None => vectors.shallow_clone(),
        };
        for l in &self.vec_layers {
            v = v.apply(l).relu();
        }
        let mut h = Tensor::cat(&[x, v], 1);
        for l in &self.head {
            h = h.apply(l).relu();
        }
        h.apply(&self.out)
    }

    /// Input and output sizes.
    pub fn shape(&self) -> NetShape {
        self.shape
    }

    /// The variables (weights and batch-norm running statistics).
    pub fn var_store(&self) -> &nn::VarStore {
        &self.vs
    }

    /// Mutable variables, e.g. to load weights.
    pub fn var_store_mut(&mut self) -> &mut nn::VarStore {
        &mut self.vs
    }

    /// Device of the variables.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Copies every variable of `src` (same config) into this network.
    pub fn copy_from(&mut self, src: &QNetwork) -> Result<(), tch::TchError> {
        self.vs.copy(&src.vs)
    }

    /// Every variable by name, sorted (a stable order for files and optimisers).
    pub fn named_variables(&self) -> Vec<(String, Tensor)> {
        let mut v: Vec<(String, Tensor)> = self.vs.variables().into_iter().collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// The trainable parameters by name, sorted.
    pub fn named_parameters(&self) -> Vec<(String, Tensor)> {
        self.named_variables().into_iter().filter(|(_, t)| t.requires_grad()).collect()
    }

    /// Number of trainable scalars.
    pub fn parameter_count(&self) -> i64 {
        self.named_parameters().iter().map(|(_, t)| t.numel() as i64).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use firefront_sim::ObservationConfig;
    use tch::Kind;

    fn check_shape(cfg: &NetworkConfig, obs: &ObservationConfig, kind: UavKind, vlen: usize) {
        let shape = NetShape::new(obs, vlen, kind);
        let net = QNetwork::new(cfg, shape, Device::Cpu);
        let b = 3;
        let img =
            Tensor::rand([b, obs.channels() as i64, obs.size as i64, obs.size as i64], (Kind::Float, Device::Cpu));
        let vec = Tensor::rand([b, vlen as i64], (Kind::Float, Device::Cpu));
        for train in [true, false] {
            let q = tch::no_grad(|| net.forward(&img, &vec, train));
            assert_eq!(q.size(), vec![b, kind.n_actions() as i64]);
        }
    }

    #[test]
    fn paper_preset_output_shape() {
        // The paper network on the 2 × 100 × 100 observation.
        check_shape(&NetworkConfig::default(), &ObservationConfig::default(), UavKind::FixedWing, 1);
        check_shape(&NetworkConfig::default(), &ObservationConfig::default(), UavKind::MultiCopter, 2);
    }

    #[test]
    fn cpu_preset_output_shape() {
        let net = crate::presets::cpu_network();
        let obs = crate::presets::cpu_observation();
        check_shape(&net, &obs, UavKind::FixedWing, 1);
        check_shape(&net, &obs, UavKind::MultiCopter, 2);
    }

    #[test]
    fn tiny_preset_output_shape() {
        let net = crate::presets::tiny_network();
        let obs = ObservationConfig { size: 8, scales: vec![4] };
        check_shape(&net, &obs, UavKind::FixedWing, 1);
        check_shape(&net, &obs, UavKind::MultiCopter, 2);
    }

    #[test]
    fn feature_side_floors() {
        assert_eq!(feature_side(100, 2, 4), 6);
        assert_eq!(feature_side(32, 2, 4), 2);
        assert_eq!(feature_side(8, 2, 4), 0);
    }
}

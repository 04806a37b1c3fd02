//! The Q-network of SPEC §6 (paper §V-D, Fig. 4) on libtorch, built from its description
//! ([`crate::net::arch::Arch`]); QMIX's mixing network is in [`mixer`].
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

use tch::nn::{self, ModuleT};
use tch::{Device, Tensor};

pub mod mixer;

use crate::config::NetworkConfig;
use crate::net::arch::{Arch, Dense, QUERY, names};

pub use crate::net::arch::{NetShape, feature_side};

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
    team: Vec<nn::Linear>,
    /// The attention's query layer ([`crate::net::arch::TeamEncoder::query`]).
    query: Option<nn::Linear>,
    head: Vec<nn::Linear>,
    out: nn::Linear,
}

impl QNetwork {
    /// A freshly initialised network of `cfg` for `shape` (libtorch's default initialisation,
    /// from its global seed); the config must be valid ([`crate::config::TrainConfig::validate`]).
    pub fn new(cfg: &NetworkConfig, shape: NetShape, device: Device) -> Self {
        Self::of(&Arch::new(cfg, shape).expect("a validated network config"), device)
    }

    /// A freshly initialised network of the description `arch`: its layers in order (batch
    /// norms, blocks, vector branch, teammate embedding, head, output), which is the order of
    /// libtorch's draws.
    pub fn of(arch: &Arch, device: Device) -> Self {
        let vs = nn::VarStore::new(device);
        let root = vs.root();
        let bn = nn::BatchNormConfig::default();
        let img_bn = arch.img_bn.map(|b| nn::batch_norm2d(&root / names::IMG_BN, b.n as i64, bn));
        let vec_bn = arch.vec_bn.map(|b| nn::batch_norm1d(&root / names::VEC_BN, b.n as i64, bn));
        let k = arch.kernel as i64;
        let conv_cfg = nn::ConvConfig { padding: k / 2, ..Default::default() };
        let convs = (arch.convs.iter().enumerate())
            .map(|(i, b)| nn::conv2d(&root / format!("{}{i}", names::CONV), b.c_in as i64, b.c_out as i64, k, conv_cfg))
            .collect();
        let linear =
            |name: String, d: &Dense| nn::linear(&root / name, d.n_in as i64, d.n_out as i64, Default::default());
        let vec_layers = arch.vec.iter().enumerate().map(|(i, d)| linear(format!("{}{i}", names::VEC), d)).collect();
        let team = (arch.team.iter().flat_map(|t| t.layers.iter().enumerate()))
            .map(|(i, d)| linear(format!("{}{i}", names::TEAM), d))
            .collect();
        // Zero, drawing nothing: a fresh attention pool is the mean.
        let zero = nn::LinearConfig { ws_init: nn::Init::Const(0.0), bs_init: Some(nn::Init::Const(0.0)), bias: true };
        let query = (arch.team.iter().flat_map(|t| &t.query))
            .map(|d| nn::linear(&root / QUERY, d.n_in as i64, d.n_out as i64, zero))
            .next();
        let (out, head) = arch.head.split_last().expect("the output layer");
        let head = head.iter().enumerate().map(|(i, d)| linear(format!("{}{i}", names::HEAD), d)).collect();
        let out = linear(names::OUT.into(), out);
        Self {
            vs,
            shape: arch.shape,
            pool: arch.pool as i64,
            img_bn,
            vec_bn,
            convs,
            vec_layers,
            team,
            query,
            head,
            out,
        }
    }

    /// Q-values `[B, n_actions]` of images `[B, C, S, S]` and vectors `[B, V]` (with a teammate
    /// embedding `[B, V + M · block]`, `M` teammate blocks per row). `train` selects batch
    /// statistics (and updates the running averages) in the batch norms.
    pub fn forward(&self, images: &Tensor, vectors: &Tensor, train: bool) -> Tensor {
        // Channels-last strides (NHWC in memory, NCHW in shape): libtorch's CPU convolution and
        // max-pool kernels are much faster on it for these small images (docs/performance.md),
        // and every later op keeps the layout.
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
        let own = vectors.narrow(1, 0, self.shape.vector_len as i64);
        let mut v = match &self.vec_bn {
            Some(bn) => bn.forward_t(&own, train),
            None => own,
        };
        for l in &self.vec_layers {
            v = v.apply(l).relu();
        }
        let mut h = match self.team_features(vectors) {
            Some(t) => Tensor::cat(&[x, v, t], 1),
            None => Tensor::cat(&[x, v], 1),
        };
        for l in &self.head {
            h = h.apply(l).relu();
        }
        h.apply(&self.out)
    }

    /// The teammate embedding's mean (or attention) and max pool `[B, 2 E]` over each row's
    /// teammate blocks present ([`crate::net::arch::TeamEncoder`]), or `None` without one.
    fn team_features(&self, vectors: &Tensor) -> Option<Tensor> {
        let last = self.team.last()?;
        let (b, w) = (vectors.size()[0], vectors.size()[1]);
        let (vl, tb) = (self.shape.vector_len as i64, self.shape.team_block as i64);
        let m = (w - vl) / tb;
        let e = last.ws.size()[0];
        if m == 0 {
            return Some(Tensor::zeros([b, 2 * e], (vectors.kind(), vectors.device())));
        }
        let blocks = vectors.narrow(1, vl, m * tb).view([b, m, tb]);
        let mask = blocks.narrow(2, tb - 1, 1);
        let mut x = blocks.narrow(2, 0, tb - 1);
        for l in &self.team {
            x = x.apply(l).relu();
        }
        let x = x * &mask;
        let pool = match &self.query {
            // Absent teammates' scores far below any other, so that their weight is 0 (and, with
            // nobody present, the weights are finite and the pool the zero of their embeddings).
            Some(query) => {
                let q = vectors.narrow(1, 0, vl).apply(query).unsqueeze(2);
                let scores = x.matmul(&q) * (1.0 / (e as f64).sqrt()) + (&mask - 1.0) * 1e30;
                (scores.softmax(1, tch::Kind::Float) * &x).sum_dim_intlist(1, false, tch::Kind::Float)
            }
            None => {
                let count = mask.sum_dim_intlist(1, false, tch::Kind::Float).clamp_min(1.0);
                x.sum_dim_intlist(1, false, tch::Kind::Float) / count
            }
        };
        let (max, _) = x.max_dim(1, false);
        Some(Tensor::cat(&[pool, max], 1))
    }

    /// Images `[rows, C, S, S]` and vectors `[rows, V]` (row-major floats, at least `rows`
    /// rows each; with a teammate embedding, exactly `rows` rows of `V + M · block`) as tensors
    /// on the network's device.
    pub fn input_tensors(&self, images: &[f32], vectors: &[f32], rows: usize) -> (Tensor, Tensor) {
        let s = self.shape;
        let il = s.channels * s.size * s.size;
        let dims = [rows as i64, s.channels as i64, s.size as i64, s.size as i64];
        let images = Tensor::from_slice(&images[..rows * il]).view(dims).to_device(self.device());
        let width = if s.team_block > 0 { vectors.len() / rows.max(1) } else { s.vector_len };
        let vectors = Tensor::from_slice(&vectors[..rows * width]).view([rows as i64, width as i64]);
        (images, vectors.to_device(self.device()))
    }

    /// Each row's Q-values `[rows, n_actions]` (row-major) in evaluation mode.
    pub fn q_values(&self, images: &[f32], vectors: &[f32], rows: usize) -> Vec<f32> {
        let (x, v) = self.input_tensors(images, vectors, rows);
        let q = tch::no_grad(|| self.forward(&x, &v, false)).to_device(Device::Cpu).flatten(0, -1);
        Vec::try_from(q).expect("Q-values are f32")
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
    use firefront_sim::UavKind;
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
